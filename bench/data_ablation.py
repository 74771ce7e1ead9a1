"""The data ablation: what the generator's sub-types and the sensor augmentation each buy.

    python bench/data_ablation.py --old-data DIR [--data data] [--max-steps 60] [--out docs/data_ablation.md]

Five short fine-tunes of the shipped weights by the shipped fine-tune recipe
(``configs/graspseg_dgcnn_finetune.toml``), four for the cells of

- generator: ``--old-data`` (a data set made by the generator before eyeglasses, headphones and
  scissors had sub-types) or ``--data`` (the generator as it is);
- augmentation: scan-like clouds only (the stored sample, fresh samples, uneven density, partial
  views) or the recipe's mix, which adds single views with sensor noise, sparse and voxel clouds
  and single views of voxel maps and sparse samples;

and a fifth with the sub-types and the mix without those views of coarse objects.

Every cell has the same seed and budget: one epoch of at most ``--max-steps`` batches, each class
visited once per shape (no ``class_repeat``), a budget far below the recipe's, so only the
comparison between rows is the point. Each cell and the shipped weights are then scored on one
yardstick: the current generator's validation sets (clean, single views, voxel maps; the network
alone on the recipe's graph) and the real objects of ``../shared/realdata`` sent as ``tabletop``
and ``single_view`` through the served path. The old data set is made with the generator of an
earlier commit, e.g. ``git worktree add /tmp/oldgen 3d781ec`` and
``PYTHONPATH=/tmp/oldgen python -m model.data.dataset --out /tmp/data_old``
(run from that worktree, so its ``model`` package is the one imported).
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

import torch

from model.card import ModelCard
from model.classes import class_names
from model.data.realdata import DEFAULT_ROOT
from model.evaluation.protocols import real_objects, score_protocol
from model.inference import Segmenter
from model.network.build import build_network
from model.training.config import load_config
from model.training.train import initial_weights, score_state, train
from model.weights import DEFAULT_WEIGHTS

CONFIG = Path("configs/graspseg_dgcnn_finetune.toml")
SCAN_LIKE = ["resample", "uneven_density", "partial_view"]
REAL_PROTOCOLS = ("tabletop", "single_view")
COARSE_VIEWS = ("voxel_view", "sparse_view")


def served_with(state: dict, config: dict, card: ModelCard) -> Segmenter:
    """The served path (the card's resampling, graph and smoothing) around other weights."""
    network = build_network(config)
    network.load_state_dict(state)
    return Segmenter(network.eval(), card)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old-data", type=Path, required=True, help="a data set from the generator before the sub-types")
    parser.add_argument("--data", type=Path, default=Path("data"))
    parser.add_argument("--max-steps", type=int, default=60)
    parser.add_argument("--runs", type=Path, default=Path("runs/data_ablation"))
    parser.add_argument("--realdata", type=Path, default=DEFAULT_ROOT)
    parser.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS, help="the weights every cell starts from")
    parser.add_argument("--out", type=Path, default=Path("docs/data_ablation.md"))
    args = parser.parse_args(argv)
    base = load_config(CONFIG)
    real = real_objects(args.realdata) if args.realdata.is_dir() else []
    card = Segmenter.from_file(args.weights).card
    mix = base["augmentation"]["resample"]
    cells = [("shipped weights (no fine-tune)", None, None)]
    for generator, data in (("before sub-types", args.old_data), ("with sub-types", args.data)):
        for augmentation, kinds in (("scan-like", SCAN_LIKE), ("scan-like + sensors", mix)):
            cells.append((f"{generator}, {augmentation}", data, kinds))
    # what the views of coarse objects add to the sensor mix the shipped weights were tuned with
    cells.append(("with sub-types, sensors without coarse views", args.data, [k for k in mix if k not in COARSE_VIEWS]))
    names = class_names()
    rows = []
    for label, data, kinds in cells:
        started = time.perf_counter()
        if data is None:
            state = initial_weights(args.weights)
        else:
            config = copy.deepcopy(base)
            config["name"] = f"{label.replace(', ', '_').replace(' + ', '_').replace(' ', '_')}"
            config["init_from"] = str(args.weights)
            config["phases"] = [{"points": 2048, "subsets": 1, "epochs": 1, "batch": 8}]
            config["class_repeat"] = {}
            config["augmentation"]["resample"] = kinds
            run = train(config, args.runs, data, max_steps=args.max_steps)
            state = torch.load(run / "last.pt", weights_only=False, map_location="cpu")["model"]
        minutes = (time.perf_counter() - started) / 60
        scores, each = score_state(base, args.data, state)
        real_cells = []
        if real:
            segmenter = served_with(state, base, card)
            for protocol in REAL_PROTOCOLS:
                result = score_protocol(segmenter, real, protocol, progress=False).scores.per_class
                real_cells += [f"{result['mug']:.2f}", f"{result['knife']:.2f}"]
        row = (
            f"| {label} | {scores.gmiou:.2f} | "
            + " | ".join(f"{each[k]:.2f}" for k in each)
            + " | "
            + " | ".join(f"{scores.per_class[n]:.2f}" for n in names)
            + (" | " + " | ".join(real_cells) if real_cells else "")
            + f" | {minutes:.1f} |"
        )
        rows.append(row)
        print(row, flush=True)
    set_names = list(each)
    real_header = [f"real {c} {p}" for p in REAL_PROTOCOLS for c in ("mug", "knife")] if real else []
    header = ["cell", "validation mean", *set_names, *names, *real_header, "train minutes"]
    lines = [
        "# Ablation: the generator's sub-types and the sensor augmentation",
        "",
        f"Generated by `python bench/data_ablation.py --old-data DIR --max-steps {args.max_steps}` (see its docstring): "
        f"five fine-tunes of the shipped weights, one epoch of at most {args.max_steps} batches of 8 at 2,048 points each, "
        "same seed, scored on the current generator's validation (network alone; the per-class columns are the mean "
        "of the three sets) and on the real objects of `../shared/realdata` (served, mIoU). "
        "The budget is far below the recipe's: compare rows, not figures elsewhere.",
        "",
        "| " + " | ".join(header) + " |",
        "|---" * len(header) + "|",
        *rows,
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
