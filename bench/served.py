"""What the benches that score the served path share: their flags and the segmenter they load."""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

import torch

from model.card import ModelCard
from model.data.realdata import DEFAULT_ROOT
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


def served_segmenter(weights: Path, memo: bool = False) -> tuple[Segmenter, dict]:
    """The segmenter the service builds from ``weights`` (on two threads, as the service's
    default), and the card as written; ``memo``: its forward passes answered by ``MemoForward``."""
    torch.set_num_threads(2)
    network, card = load_torchscript(weights)
    return Segmenter(network, ModelCard.parse(card), MemoForward(network) if memo else None), card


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
