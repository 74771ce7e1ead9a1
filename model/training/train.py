"""The training command: config file in, checkpoints, CSV log and learning curves out.

    graspseg-train configs/partseg_dgcnn_mesh_weighted.toml [--resume] [--out runs]

Budget is planned in phases (points, epochs, batch) so most epochs run at fewer points and
the last ones fine-tune at the served 2,048; the learning-rate schedule spans all phases.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from model.allocator import keep_freed_memory
from model.classes import class_names
from model.data.cache import cached_resampled, cached_subsets, take_subsets
from model.data.dataset import load_split
from model.evaluation.predict import predict_graspable, score
from model.metrics import SegmentationScores
from model.network.build import build_network
from model.network.dgcnn import class_part_scores
from model.training.config import ConfigError, check_config, load_config
from model.training.data import batches, epoch_order
from model.training.loss import class_loss_weights, weighted_part_loss
from model.weights import card_path, load_torchscript

VAL_SEED = 777  # the validation protocol clouds are drawn once, the same for every run
# What an epoch snapshot keeps: enough to export, average or fine-tune from, not to resume.
SNAPSHOT_KEYS = ("model", "epoch", "best", "elapsed", "config", "loss_weights")


def lr_at(config: dict, epoch: float, total: int) -> float:
    if config.get("schedule", "cosine") != "cosine":
        return config["lr"]
    return config["min_lr"] + 0.5 * (config["lr"] - config["min_lr"]) * (1 + math.cos(math.pi * epoch / total))


def phase_of(config: dict, epoch: int) -> dict:
    """The phase an epoch (0-based) belongs to."""
    start = 0
    for phase in config["phases"]:
        if epoch < start + phase["epochs"]:
            return phase
        start += phase["epochs"]
    return config["phases"][-1]


def plot_curves(log_path: Path, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(log_path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return
    epochs = [int(r["epoch"]) for r in rows]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    a.plot(epochs, [float(r["train_loss"]) for r in rows], marker="o")
    a.set_xlabel("epoch")
    a.set_ylabel("training loss")
    a.set_title("training loss")
    b.plot(epochs, [float(r["val_gmiou"]) for r in rows], marker="o", label="gmIoU")
    for name in class_names():
        b.plot(epochs, [float(r[f"val_{name}"]) for r in rows], alpha=0.5, label=name)
    b.set_xlabel("epoch")
    b.set_ylabel("validation IoU (%)")
    b.set_title("validation mIoU")
    b.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def append_log(path: Path, fields: list[str], row: dict) -> None:
    """Add one epoch's row to the CSV log. A run resumed by a newer version of this code may log
    more columns than its file has; the file is then rewritten under the new header (old rows
    leave the new columns empty) instead of appending rows that no longer line up."""
    rows: list[dict] = []
    rewrite = not path.exists()
    if not rewrite:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            if reader.fieldnames != fields:
                rows, rewrite = list(reader), True
    with open(path, "w" if rewrite else "a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields, restval="", extrasaction="ignore")
        if rewrite:
            writer.writeheader()
        writer.writerows([*rows, row])


@dataclass(frozen=True)
class ValidationSet:
    """One set of validation clouds with their neighbourhoods computed once."""

    name: str
    class_ids: np.ndarray
    points: np.ndarray
    labels: np.ndarray
    neighbours: np.ndarray

    def score(self, model: torch.nn.Module) -> SegmentationScores:
        model.eval()
        return score(predict_graspable(model, self.points, self.class_ids, self.neighbours), self.labels, self.class_ids)


@dataclass(frozen=True)
class Validation:
    """The validation clouds a run is judged on each epoch: the clean split and, with
    ``val_kinds``, the same objects as clients send them (``model.data.protocols``). An epoch's
    score is the mean gmIoU over the sets, so the kept epoch is the one that serves real clients
    best, not only clean clouds. Training and epoch averaging both score through it."""

    sets: tuple[ValidationSet, ...]

    @classmethod
    def load(cls, config: dict, data_dir: Path) -> Validation:
        split = load_split(data_dir / "val.npz")
        points = int(config.get("val_points", split.points.shape[1]))
        k, method, graph = config["k"], config["neighbourhood"], config.get("graph", "delaunay")
        cache = cached_subsets(split, "val", points, 1, k, method, data_dir / "cache", graph=graph)
        pts, labels = take_subsets(split, cache)
        sets = [ValidationSet("clean", split.class_ids, pts, labels, cache.neighbours[:, 0])]
        for kind in config.get("val_kinds", []):
            clouds = cached_resampled(split, "val", [kind], k, method, data_dir / "cache", seed=VAL_SEED, graph=graph)
            sets.append(ValidationSet(kind, split.class_ids, clouds.points[:, 0], clouds.labels[:, 0], clouds.neighbours[:, 0]))
        return cls(tuple(sets))

    def score(self, model: torch.nn.Module) -> SegmentationScores:
        return self.score_each(model)[0]

    def score_each(self, model: torch.nn.Module) -> tuple[SegmentationScores, dict[str, float]]:
        """The mean over the sets of each class's mIoU (so its gmIoU is the mean of the sets'
        gmIoU), and each set's gmIoU by name."""
        every = [s.score(model) for s in self.sets]
        each = {s.name: e.gmiou for s, e in zip(self.sets, every, strict=True)}
        if len(every) == 1:
            return every[0], each
        per_class = {name: float(np.mean([e.per_class[name] for e in every])) for name in every[0].per_class}
        return SegmentationScores(per_class, float(np.mean(list(per_class.values()))), every[0].per_object, every[0].class_ids), each


def initial_weights(path: Path) -> dict:
    """The state dict a fine-tune starts from: exported weights (a TorchScript file with its card,
    verified by sha256, so the shipped model can be fine-tuned without its checkpoint) or a
    training checkpoint."""
    if card_path(path).exists():
        return load_torchscript(path)[0].state_dict()
    return torch.load(path, weights_only=False, map_location="cpu")["model"]


def train(config: dict, out_root: Path, data_dir: Path, resume: bool = False, max_steps: int | None = None) -> Path:
    """Train per ``config``; returns the run folder holding best.pt, last.pt, log.csv, curves.png.

    Each epoch's weights are also kept, without optimiser state, as ``epochs/epoch_NN.pt``, so that
    the last epochs of a low-rate run can be averaged afterwards (``graspseg-average``).
    """
    check_config(config, config.get("config_file", "the config"))  # callers may edit a loaded config
    torch.set_num_threads(int(config.get("threads", 2)))
    torch.manual_seed(config["seed"])
    run = out_root / config["name"]
    run.mkdir(parents=True, exist_ok=True)
    cache_dir = data_dir / "cache"
    train_split = load_split(data_dir / "train.npz")
    k, method, graph = config["k"], config["neighbourhood"], config.get("graph", "delaunay")
    weights_np = class_loss_weights(train_split.labels, train_split.class_ids)
    weights = torch.tensor(weights_np, dtype=torch.float32) if config["weighted_loss"] else None
    total_epochs = sum(p["epochs"] for p in config["phases"])

    model = build_network(config)
    optimizer = torch.optim.Adam(model.parameters(), lr=config["lr"], weight_decay=config.get("weight_decay", 0.0))
    start_epoch, best, elapsed = 0, -1.0, 0.0
    rng = np.random.default_rng(config["seed"])
    log_path = run / "log.csv"
    if resume and (run / "last.pt").exists():
        state = torch.load(run / "last.pt", weights_only=False)
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        start_epoch, best, elapsed = state["epoch"] + 1, state["best"], state["elapsed"]
        rng.bit_generator.state = state["rng"]
        torch.set_rng_state(state["torch_rng"])
        print(f"resumed after epoch {state['epoch'] + 1} of {total_epochs} (best val gmIoU {best:.2f})")
    else:
        if log_path.exists():
            log_path.unlink()
        if config.get("init_from"):
            # A fine-tune starts from another run's weights with its own optimiser and schedule.
            model.load_state_dict(initial_weights(Path(config["init_from"])))
            print(f"initialised from {config['init_from']}")

    validation = Validation.load(config, data_dir)
    kinds = list(config["augmentation"].get("resample", []))
    resampled = cached_resampled(train_split, "train", kinds, k, method, cache_dir, seed=config["seed"], graph=graph) if kinds else None
    set_fields = [f"val_{s.name}_gmiou" for s in validation.sets] if len(validation.sets) > 1 else []
    fields = ["epoch", "points", "visits", "lr", "train_loss", "train_acc", "val_gmiou", *[f"val_{n}" for n in class_names()], *set_fields]
    fields.append("seconds")
    for epoch in range(start_epoch, total_epochs):
        phase = phase_of(config, epoch)
        cache = cached_subsets(
            train_split, "train", phase["points"], phase["subsets"], k, method, cache_dir, seed=config["seed"], graph=graph
        )
        # Resampled clouds have the data set's full point count, so only full-size phases use them.
        extra = resampled if resampled is not None and resampled.points.shape[2] == phase["points"] else None
        model.train()
        started = time.perf_counter()
        order = epoch_order(train_split, rng, config.get("class_repeat"))
        steps = math.ceil(len(order) / phase["batch"])
        losses, correct, seen = [], 0, 0
        bar = tqdm(
            batches(train_split, cache, phase["batch"], rng, config["augmentation"], resampled=extra, order=order),
            total=steps,
            desc=f"epoch {epoch + 1}/{total_epochs}",
        )
        for step, (pts, cls, nbr, lab) in enumerate(bar):
            if max_steps is not None and step >= max_steps:
                break
            for group in optimizer.param_groups:
                group["lr"] = lr_at(config, epoch + step / steps, total_epochs)
            part_scores = class_part_scores(model(pts, cls, nbr), cls)
            loss = weighted_part_loss(part_scores, lab, cls, weights)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            losses.append(loss.item())
            correct += int((part_scores.argmax(1) == lab).sum())
            seen += lab.numel()
            bar.set_postfix(loss=f"{np.mean(losses[-20:]):.4f}", acc=f"{correct / seen:.3f}")
        scores, each = validation.score_each(model)
        each = each if len(validation.sets) > 1 else {}
        elapsed += time.perf_counter() - started
        row = {
            "epoch": epoch + 1,
            "points": phase["points"],
            "visits": len(order),
            "lr": f"{optimizer.param_groups[0]['lr']:.6f}",
            "train_loss": f"{np.mean(losses) if losses else float('nan'):.5f}",
            "train_acc": f"{correct / max(seen, 1):.4f}",
            "val_gmiou": f"{scores.gmiou:.2f}",
            **{f"val_{n}": f"{v:.2f}" for n, v in scores.per_class.items()},
            **{f"val_{name}_gmiou": f"{v:.2f}" for name, v in each.items()},
            "seconds": f"{elapsed:.0f}",
        }
        append_log(log_path, fields, row)
        print(json.dumps(row))
        state = {
            "model": model.state_dict(),
            "optimizer": optimizer.state_dict(),
            "epoch": epoch,
            "best": best,
            "elapsed": elapsed,
            "rng": rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            "config": config,
            "loss_weights": weights_np.tolist(),
        }
        if scores.gmiou > best:
            best = scores.gmiou
            state["best"] = best
            torch.save(state, run / "best.pt")
        torch.save(state, run / "last.pt")
        (run / "epochs").mkdir(exist_ok=True)
        torch.save({k: state[k] for k in SNAPSHOT_KEYS}, run / "epochs" / f"epoch_{epoch + 1:02d}.pt")
        plot_curves(log_path, run / "curves.png")
    return run


def score_state(config: dict, data_dir: Path, state: dict) -> tuple[SegmentationScores, dict[str, float]]:
    """A state dict (another run's weights, an average of epochs) on a config's own validation
    sets and graph, so a run and the weights it should match are judged by one yardstick."""
    torch.set_num_threads(int(config.get("threads", 2)))
    model = build_network(config)
    model.load_state_dict(state)
    return Validation.load(config, data_dir).score_each(model)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Train a part-segmentation network (DGCNN or a baseline) from a config file.")
    parser.add_argument("config", type=Path)
    parser.add_argument("--out", type=Path, default=Path("runs"))
    parser.add_argument("--data", type=Path, default=Path("data"))
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--max-steps", type=int, default=None, help="cap steps per epoch (smoke runs)")
    parser.add_argument("--score", type=Path, help="train nothing: score these weights on the config's validation sets")
    args = parser.parse_args(argv)
    keep_freed_memory(True)
    try:
        config = load_config(args.config)
    except ConfigError as error:
        raise SystemExit(str(error)) from None
    if args.score:
        scores, each = score_state(config, args.data, initial_weights(args.score))
        sets = ", ".join(f"{name} {value:.2f}" for name, value in each.items())
        per_class = ", ".join(f"{name} {value:.2f}" for name, value in scores.per_class.items())
        print(f"{args.score}: validation gmIoU {scores.gmiou:.2f} ({sets}; {per_class})")
        return
    run = train(config, args.out, args.data, args.resume, args.max_steps)
    print(f"run folder: {run}")


if __name__ == "__main__":
    main()
