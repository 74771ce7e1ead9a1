"""Average the weights of a run's last epochs (``graspseg-average``).

A fine-tune at a low rate ends with epochs whose validation score swings by a few tenths from
one to the next while the weights barely move; their average often sits nearer the middle of
the basin than any one of them. Whether it does here is measured, not assumed: the command
scores the average on the same validation clouds as training does, and a run ships the average
only where that score beats its best single epoch.

Batch-norm running statistics are averaged with the weights. That is sound only while the
epochs are close in weight space (one low-rate run), not across separate runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from model.training.train import SNAPSHOT_KEYS, score_state


class AverageError(ValueError):
    """Snapshots that cannot be averaged into one network."""


def average_weights(states: list[dict[str, torch.Tensor]]) -> dict[str, torch.Tensor]:
    """The element-wise mean of same-shaped state dicts; integer counters come from the last."""
    if not states:
        raise AverageError("no snapshots given: pass two or more runs/<name>/epochs/epoch_NN.pt files")
    keys = list(states[-1])
    for state in states:
        if list(state) != keys or any(state[key].shape != states[-1][key].shape for key in keys):
            raise AverageError("snapshots hold different networks: average epochs of one run only")
    return {
        key: torch.stack([state[key] for state in states]).mean(0) if states[-1][key].is_floating_point() else states[-1][key].clone()
        for key in keys
    }


def average_snapshots(paths: list[Path]) -> dict:
    """One checkpoint (the snapshot format, loadable by export and fine-tunes) from several."""
    snapshots = [torch.load(path, weights_only=False, map_location="cpu") for path in paths]
    configs = {repr({k: v for k, v in snap["config"].items() if k != "config_file"}) for snap in snapshots}
    if len(configs) > 1:
        raise AverageError("snapshots come from runs with different configs: average epochs of one run only")
    last = max(snapshots, key=lambda snap: snap["epoch"])
    state = {key: last[key] for key in SNAPSHOT_KEYS}
    state["model"] = average_weights([snap["model"] for snap in snapshots])
    state["averaged_epochs"] = sorted(snap["epoch"] + 1 for snap in snapshots)
    return state


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Average a run's epoch snapshots and score the average on validation.")
    parser.add_argument("snapshots", type=Path, nargs="+", help="runs/<name>/epochs/epoch_NN.pt files of one run")
    parser.add_argument("--out", type=Path, required=True, help="where to write the averaged checkpoint")
    parser.add_argument("--data", type=Path, default=Path("data"))
    args = parser.parse_args(argv)
    state = average_snapshots(args.snapshots)
    scores = score_state(state["config"], args.data, state["model"])[0]
    # The card's best_val_gmiou then reads the average's own validation score.
    state["best"] = scores.gmiou
    args.out.parent.mkdir(parents=True, exist_ok=True)
    torch.save(state, args.out)
    per_class = ", ".join(f"{name} {value:.2f}" for name, value in scores.per_class.items())
    print(f"epochs {state['averaged_epochs']}: validation gmIoU {scores.gmiou:.2f} ({per_class})")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
