"""What the benches that score the served path share: their flags and the segmenter they load."""

from __future__ import annotations

import argparse
import hashlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from model.card import ModelCard
from model.data.realdata import DEFAULT_ROOT
from model.evaluation.protocols import ProtocolScores
from model.geometry.neighbourhood import Neighbourhood
from model.inference import Segmenter
from model.weights import DEFAULT_WEIGHTS, load_torchscript


def served_arguments(description: str, out: Path, argv: list[str] | None = None) -> argparse.Namespace:
    """``--weights``, ``--data``, ``--real`` and ``--out`` (default ``out``), parsed from ``argv``."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    parser.add_argument("--data", type=Path, default=Path("data"))
    parser.add_argument("--real", type=Path, default=DEFAULT_ROOT, help="the real objects, read in place when present")
    parser.add_argument("--out", type=Path, default=out)
    return parser.parse_args(argv)


def time_section(setting: str, latency: dict[int, float], request: str = "request") -> list[str]:
    """The benches' "Time" table as Markdown lines: each value of ``setting`` and its median ms
    per ``request`` (``segment_latency``'s answer)."""
    lines = ["", "## Time", "", f"| {setting} | ms per {request}, median of 20, without HTTP |", "|---|---|"]
    return lines + [f"| {n} | {ms:.0f} |" for n, ms in latency.items()]


def write_page(out: Path, lines: list[str]) -> None:
    """Write a bench's Markdown page to ``out`` and print it."""
    text = "\n".join(lines) + "\n"
    out.write_text(text)
    print(text)


def protocol_mean(results: dict[str, ProtocolScores], name: str) -> float:
    """A class's mIoU, averaged over the protocols."""
    return float(np.mean([r.scores.per_class[name] for r in results.values()]))


def comparison(title: str, before: dict[str, ProtocolScores], after: dict[str, ProtocolScores], names: list[str]) -> list[str]:
    """Markdown: per protocol and class, mIoU and end accuracy without and with a rule."""
    lines = [f"## {title}", "", "mIoU without -> with (end accuracy % without -> with).", ""]
    lines += ["| protocol | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for p in before:
        cells = [
            f"{before[p].scores.per_class[n]:.2f} -> {after[p].scores.per_class[n]:.2f} "
            f"({before[p].end_accuracy[n]:.1f} -> {after[p].end_accuracy[n]:.1f})"
            for n in names
        ]
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    return lines


def served_segmenter(weights: Path, memo: bool = False) -> tuple[Segmenter, dict]:
    """The segmenter the service builds from ``weights`` (on two threads, as the service's
    default), and the card as written; ``memo``: its forward passes answered by ``MemoForward``
    and its mesh neighbourhoods by ``MemoNeighbourhood``."""
    torch.set_num_threads(2)
    network, card = load_torchscript(weights)
    segmenter = Segmenter(network, ModelCard.parse(card), MemoForward(network) if memo else None)
    if memo:
        segmenter._neighbourhood = MemoNeighbourhood(segmenter._neighbourhood)
    return segmenter, card


class MemoForward:
    """The network, answering a forward pass it has seen before from memory, for benches that
    serve the same clouds again under rules that differ only after the network (pose weights,
    post-processing)."""

    def __init__(self, network) -> None:
        self.network, self.seen = network, {}

    def __call__(self, points: torch.Tensor, class_ids: torch.Tensor, neighbours: torch.Tensor) -> torch.Tensor:
        key = hashlib.sha256(points.numpy().tobytes() + class_ids.numpy().tobytes() + neighbours.numpy().tobytes()).digest()
        if key not in self.seen:
            self.seen[key] = self.network(points, class_ids, neighbours)
        return self.seen[key]


class MemoNeighbourhood:
    """A segmenter's mesh neighbourhood, answered from memory for a frame it has seen before: the
    mesh costs more than the rules the benches compare, and it is the same for the same points."""

    def __init__(self, compute: Callable[[np.ndarray], Neighbourhood]) -> None:
        self.compute, self.seen = compute, {}

    def __call__(self, framed: np.ndarray) -> Neighbourhood:
        key = hashlib.sha256(np.ascontiguousarray(framed).tobytes()).digest()
        if key not in self.seen:
            self.seen[key] = self.compute(framed)
        return self.seen[key]
