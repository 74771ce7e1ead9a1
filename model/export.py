"""Export a checkpoint to TorchScript (served) and torch.export (.pt2), with its card.

    graspseg-export runs/partseg_dgcnn_mesh_weighted/best.pt --out weights/graspseg_dgcnn.pt

TorchScript is what the service loads today; torch 2.13 marks it deprecated, so the same
network is also exported with ``torch.export``, the format that replaces it, and both are
checked against the eager network before the card is written.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import torch

from model.classes import CLASSES
from model.data.dataset import TRAINING_UPSAMPLE, graspable_share_table, load_split
from model.geometry.cap_step import CapStep
from model.geometry.end_check import EndCheck
from model.geometry.end_segment import EndSegment
from model.geometry.guard_step import GuardStep
from model.geometry.neighbourhood import GRAPHS, MAX_RINGS, SPACING_NEIGHBOURS
from model.geometry.pose import (
    LIKELIHOOD_WEIGHT,
    SHARE_SLACK,
    BodyAxisRule,
    LieFlatRule,
    check_share_slack,
    parse_class_weights,
    up_rank_counts,
)
from model.geometry.resample import MAX_FILLS, UPSAMPLE_METHODS, Fills
from model.geometry.smoothing import SERVED_SMOOTHING, MeshSmoothing
from model.geometry.width_step import WidthStep
from model.network.build import build_network
from model.threshold import LogitShift
from model.weights import card_path, load_torchscript, sha256_of

MODEL_NAME = "graspseg-enhanced-dgcnn"
EXPORT_TOLERANCE = 1e-5


def example_inputs(points: int, k: int, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    pts = torch.randn(1, 3, points, generator=g)
    pts = pts / pts.norm(dim=1, keepdim=True).amax()
    return pts, torch.tensor([4]), torch.randint(0, points, (1, points, k), generator=g)


def script_module(model: torch.nn.Module) -> torch.jit.ScriptModule:
    """Scripted, not frozen: freezing measured no faster (65 ms either way for one 2,048-point
    cloud) and moved scores by 1.1e-5 from the eager network, over the export tolerance."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return torch.jit.script(model.eval())


def export_program(model: torch.nn.Module, points: int, k: int):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return torch.export.export(model.eval(), example_inputs(points, k))


def max_difference(a: torch.nn.Module, b, inputs) -> float:
    with torch.inference_mode():
        return float((a(*inputs) - b(*inputs)).abs().max())


def export(
    model: torch.nn.Module, out: Path, card_fields: dict, points: int = 2048, version: str = "1.0.0", name: str = MODEL_NAME
) -> dict:
    """Write ``out`` (TorchScript), ``out.pt2`` and the card; return the card."""
    model.eval()
    out.parent.mkdir(parents=True, exist_ok=True)
    scripted = script_module(model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scripted.save(str(out))
    program = export_program(model, points, model.k)
    pt2 = out.with_suffix(".pt2")
    torch.export.save(program, str(pt2))
    inputs = example_inputs(points, model.k, seed=1)
    diff_ts = max_difference(model, scripted, inputs)
    diff_pt2 = max_difference(model, program.module(), inputs)
    if max(diff_ts, diff_pt2) > EXPORT_TOLERANCE:
        raise RuntimeError(f"exported outputs differ from eager: TorchScript {diff_ts}, torch.export {diff_pt2}")
    card = {
        "name": name,
        "version": version,
        "file": out.name,
        "classes": [{"id": c.id, "name": c.name, "graspable": c.graspable_part} for c in CLASSES],
        "points": points,
        "k": model.k,
        "inputs": {
            "points": "(B, 3, N) float32: centred, scaled into the unit sphere, then turned to the canonical yaw "
            "(model.geometry.normalize.to_network_frame)",
            "class_ids": "(B,) int64",
            "transform_neighbours": "(B, N, k) int64 indices from model.geometry.neighbourhood",
        },
        "outputs": "(B, 12, N) part scores; compare only 2c (non-graspable) and 2c+1 (graspable)",
        "torch_version": torch.__version__,
        "exported_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "export_check": {"torchscript_max_abs_diff": diff_ts, "torch_export_max_abs_diff": diff_pt2},
        "pt2_file": pt2.name,
        "pt2_sha256": sha256_of(pt2),
        **card_fields,
        "sha256": sha256_of(out),
    }
    card_path(out).write_text(json.dumps(card, indent=2) + "\n")
    return card


def pose_prior(data_dir: Path, dataset_seed: int, share_slack: float | None = None) -> dict:
    """The card's up-axis prior for ``orientation=any``, counted on the training split the
    network was trained on (model.geometry.pose.up_rank_counts), with the graspable-share slack
    (``SHARE_SLACK`` unless given)."""
    path = data_dir / "train.npz"
    if not path.exists():
        raise SystemExit(f"no training split at {path}: run `graspseg-dataset --out {data_dir}` first")
    seed = json.loads((data_dir / "summary.json").read_text()).get("seed")
    if seed != dataset_seed:
        raise SystemExit(f"{data_dir} holds data set seed {seed}, the checkpoint was trained on seed {dataset_seed}")
    split = load_split(path)
    counts = up_rank_counts(split.points, split.class_ids)
    shares = {name: [round(low, 4), round(high, 4)] for name, _, low, high in graspable_share_table(split)}
    return {
        "up_rank_counts": {c.name: [int(v) for v in counts[c.id]] for c in CLASSES},
        "graspable_share_range": shares,
        "likelihood_weight": LIKELIHOOD_WEIGHT,
        "graspable_share_slack": SHARE_SLACK if share_slack is None else share_slack,
        "source": f"principal axis nearest +z in the {len(split)} training clouds (model.geometry.pose)",
    }


def training_lineage(config: dict) -> list[dict]:
    """The runs a fine-tune was initialised from, nearest first, each with its config file,
    epochs and wall time, so the card accounts for the whole training, not only the last run.
    Exported weights (a TorchScript file with its card) are named with their sha256 and their own
    card's lineage follows; a checkpoint that is not on disk is named and ends the chain."""
    chain: list[dict] = []
    source = config.get("init_from")
    while source:
        if not Path(source).exists():
            chain.append({"checkpoint": source, "missing": "not on disk when these weights were exported"})
            break
        if card_path(Path(source)).exists():
            card = json.loads(card_path(Path(source)).read_text())
            training = card.get("training", {})
            entry = {"weights": source, "name": card.get("name"), "sha256": card.get("sha256"), "epochs": training.get("epochs")}
            chain.append(
                {**entry, "wall_time_s": training.get("wall_time_s"), "config_file": training.get("config", {}).get("config_file")}
            )
            chain += [_compact(stage) for stage in training.get("initialised_from", [])]
            break
        base = torch.load(source, weights_only=False, map_location="cpu")
        base_config = base.get("config", {})
        chain.append({"checkpoint": source, "config": base_config, "epochs": base["epoch"] + 1, "wall_time_s": round(base["elapsed"])})
        source = base_config.get("init_from")
    return chain


def _compact(stage: dict) -> dict:
    """An earlier stage of the lineage without its full config (docs/experiments.md has them)."""
    out = {k: v for k, v in stage.items() if k != "config"}
    if "config" in stage:
        out["config_file"] = stage["config"].get("config_file")
    return out


def _shift_card(shift: LogitShift) -> dict:
    return {"offsets": shift.as_card(), "source": "model.threshold; chosen with bench/postprocess.py (docs/model.md says on what)"}


# where each class rule's card section comes from (its module; the bench that chooses it)
_RULE_SOURCES = {
    EndSegment.CARD_KEY: "model.geometry.end_segment; chosen by bench/postprocess.py",
    EndCheck.CARD_KEY: "model.geometry.end_check; chosen by bench/end_rules.py",
    WidthStep.CARD_KEY: "model.geometry.width_step; chosen by bench/end_rules.py",
    GuardStep.CARD_KEY: "model.geometry.guard_step; chosen by bench/end_rules.py",
    CapStep.CARD_KEY: "model.geometry.cap_step; chosen by bench/cap_step.py",
}


def _with_rule(fields: dict, rule: EndSegment) -> dict:
    """The card's fields with one class rule's section (end segment, end check, width step, guard step, cap step) under
    ``postprocess`` replaced; a rule naming no class is recorded so, and served as none."""
    card = {**rule.as_card(), "source": _RULE_SOURCES[rule.CARD_KEY]}
    return {**fields, "postprocess": {**fields.get("postprocess", {}), rule.CARD_KEY: card}}


def _with_pose_weights(pose: dict, weights: dict[str, float]) -> dict:
    """The card's pose prior with its per-class up-axis weights replaced (removed when empty)."""
    out = {key: value for key, value in pose.items() if key != "class_likelihood_weight"}
    if weights:
        out["class_likelihood_weight"] = weights
    return out


def _with_body_axis(pose: dict, rule: BodyAxisRule) -> dict:
    """The card's pose prior with its body-axis classes replaced (removed when it names none)."""
    out = {key: value for key, value in pose.items() if key != "body_axis"}
    if rule.classes:
        out["body_axis"] = {**rule.as_card(), "source": "model.geometry.pose.body_axis; chosen by bench/pose.py"}
    return out


def _with_lie_flat(pose: dict, rule: LieFlatRule) -> dict:
    """The card's pose prior with its lie-flat classes replaced (removed when it names none)."""
    out = {key: value for key, value in pose.items() if key != "lie_flat"}
    if rule.classes:
        out["lie_flat"] = {**rule.as_card(), "source": "model.geometry.pose.LieFlatRule; chosen by bench/lie_flat.py"}
    return out


def _with_fills(fields: dict, rule: Fills) -> dict:
    """The card's fields with their per-class fills replaced (removed when the rule names none)."""
    out = {key: value for key, value in fields.items() if key != "fills"}
    if rule.counts:
        out["fills"] = {"counts": rule.as_card(), "source": "model.geometry.resample.Fills; chosen by bench/fills.py"}
    return out


# what export() measures or writes itself, and the metrics, which must be measured again
_MEASURED = {"name", "version", "file", "classes", "points", "k", "inputs", "outputs", "torch_version", "exported_at"}
_MEASURED |= {"export_check", "pt2_file", "pt2_sha256", "sha256", "metrics"}


def rescript(
    weights: Path,
    out: Path,
    version: str,
    shift: LogitShift | None = None,
    end_segment: EndSegment | None = None,
    upsample: str | None = None,
    pose_weights: dict[str, float] | None = None,
    body_axis: BodyAxisRule | None = None,
    share_slack: float | None = None,
    fills: Fills | None = None,
    cap_step: CapStep | None = None,
    end_check: EndCheck | None = None,
    width_step: WidthStep | None = None,
    lie_flat: LieFlatRule | None = None,
    guard_step: GuardStep | None = None,
) -> dict:
    """Exported weights exported again with the current network code: the same parameters, every
    recorded field of their card (training, pose prior, smoothing) kept, the metrics dropped, since
    what is served changed and must be evaluated again (``graspseg-evaluate --write-card``).
    For a change to how the network computes, or to the card's logit shift (``shift``), end
    segment classes (``end_segment``, none when empty), end-check classes (``end_check``, none
    when empty), width-step classes (``width_step``, none when empty), guard-step classes
    (``guard_step``, none when empty), cap-step classes
    (``cap_step``, none when empty), upsampling (``upsample``), per-class up-axis weights
    (``pose_weights``, none when empty), body-axis classes (``body_axis``), lie-flat classes
    (``lie_flat``, none when empty), graspable-share slack
    (``share_slack``) or per-class fills (``fills``, one for every class when empty), not to
    what it learnt. None keeps what the card holds."""
    network, old = load_torchscript(weights)
    model = build_network({"k": old["k"], "architecture": old.get("architecture", "dgcnn")})
    model.load_state_dict(network.state_dict())
    fields = {key: value for key, value in old.items() if key not in _MEASURED}
    fields["rescripted_from"] = {"version": old["version"], "sha256": old["sha256"]}
    if shift is not None:
        fields["postprocess"] = {**fields.get("postprocess", {}), "logit_shift": _shift_card(shift)}
    for rule in (end_segment, end_check, width_step, guard_step, cap_step):
        if rule is not None:
            fields = _with_rule(fields, rule)
    if upsample is not None:
        fields["upsample"] = upsample
    if fills is not None:
        fields = _with_fills(fields, fills)
    if (pose_weights, body_axis, share_slack, lie_flat) != (None, None, None, None):
        if "pose" not in fields:
            raise SystemExit(f"{weights}: the card has no pose prior to change; export the checkpoint with --data instead")
        pose = fields["pose"]
        if pose_weights is not None:
            pose = _with_pose_weights(pose, pose_weights)
        if body_axis is not None:
            pose = _with_body_axis(pose, body_axis)
        if lie_flat is not None:
            pose = _with_lie_flat(pose, lie_flat)
        if share_slack is not None:
            pose = {**pose, "graspable_share_slack": share_slack}
        fields["pose"] = pose
    card = export(model, out, fields, points=old["points"], version=version, name=old["name"])
    print(f"wrote {out} sha256 {card['sha256']}: the {old['version']} parameters on the current network code")
    print(f"next: graspseg-evaluate --weights {out} --write-card (the metrics were dropped)")
    return card


T = TypeVar("T")


def _option(parser: argparse.ArgumentParser, flag: str, value: str | None, parse: Callable[[str], T], hint: str) -> T | None:
    """A per-class rule from the command line: None when the flag is not given (keep the card's),
    the rule naming nothing for 'none', else ``parse(value)``; a bad value ends with a usage
    error that says what to give (``hint``)."""
    if value is None:
        return None
    try:
        return parse("" if value == "none" else value)
    except ValueError as exc:
        parser.error(f"{flag} {value!r}: {exc}; {hint}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Export a training checkpoint to weights/ with its card.")
    parser.add_argument(
        "checkpoint",
        type=Path,
        help="a run's checkpoint (runs/NAME/best.pt), or exported weights with their card, to export them again with "
        "the current network code (same parameters and card, metrics dropped)",
    )
    parser.add_argument("--out", type=Path, default=Path("weights/graspseg_dgcnn.pt"))
    parser.add_argument("--version", default="1.0.0")
    parser.add_argument("--name", default=MODEL_NAME, help="model name in the card (baselines: e.g. graspseg-pointnet)")
    parser.add_argument("--data", type=Path, default=Path("data"), help="where the training split is (for the up-axis prior)")
    parser.add_argument(
        "--graph",
        choices=GRAPHS,
        default=None,
        help="the surface graph served for mesh neighbourhoods (default: the one the checkpoint was trained on); the card "
        "records it beside the training config's",
    )
    parser.add_argument(
        "--smoothing",
        default=SERVED_SMOOTHING.spec(),
        help="the smoothing along the mesh served after the network, K,BLEND,ROUNDS (default: %(default)s, "
        "chosen on validation by bench/postprocess.py), or 'none' to serve the network alone",
    )
    parser.add_argument(
        "--logit-shift",
        default=None,
        help="per-class offsets added to the graspable logit before the smoothing, NAME=OFFSET,... such as mug=1,bottle=0.5 "
        "(chosen on validation by bench/postprocess.py); 'none' for no shift; default: none for a checkpoint, the card's "
        "for exported weights",
    )
    parser.add_argument(
        "--end-segment",
        default=None,
        help="classes whose graspable part is drawn as one end segment after the smoothing, NAME,... such as knife "
        "(chosen on validation by bench/postprocess.py); 'none' for no class; default: none for a checkpoint, the card's "
        "for exported weights",
    )
    parser.add_argument(
        "--end-check",
        default=None,
        help="classes whose end segment is drawn from the other end where the network is unsure of its end and the "
        "other end is blunter, after the end segment, NAME,... such as knife (chosen by bench/end_rules.py, with its "
        "margin and tail); 'none' for no class; default: none for a checkpoint, the card's for exported weights",
    )
    parser.add_argument(
        "--width-step",
        default=None,
        help="classes whose end segment's edge is moved to where the object narrows, after the end check, NAME,... such "
        "as knife (chosen by bench/end_rules.py, with its window and band); 'none' for no class; default: none for a "
        "checkpoint, the card's for exported weights",
    )
    parser.add_argument(
        "--guard-step",
        default=None,
        help="classes whose end segment is cut back to where a guard begins, after the width step, NAME,... "
        "such as knife (chosen by bench/end_rules.py, with its slice and factor); 'none' for no class; default: "
        "none for a checkpoint, the card's for exported weights",
    )
    parser.add_argument(
        "--cap-step",
        default=None,
        help="classes whose graspable part's edge is moved to where the radius steps out, after the end segment, NAME,... "
        "such as bottle (chosen on validation by bench/cap_step.py, with its window and band); 'none' for no class; "
        "default: none for a checkpoint, the card's for exported weights",
    )
    parser.add_argument(
        "--upsample",
        choices=UPSAMPLE_METHODS,
        default=None,
        help="what fills an upload of fewer points than the network's up to its count (model.geometry.resample); "
        f"default: {TRAINING_UPSAMPLE!r}, as the training data set does, for a checkpoint, the card's for exported weights",
    )
    parser.add_argument(
        "--pose-weights",
        default=None,
        help="per-class weights of the labels' confidence against the up-axis prior for orientation=any, NAME=WEIGHT,... "
        "such as knife=0 (0: the prior alone; chosen with bench/pose.py, docs/pose.md); 'none' for the card's one weight "
        "for every class; default: none for a checkpoint, the card's for exported weights",
    )
    parser.add_argument(
        "--body-axis",
        default=None,
        help="classes whose up axis, for orientation=any, is found as their body's axis of revolution, NAME,... such as "
        "mug (chosen with bench/pose.py, docs/pose.md); 'none' for no class; default: none for a checkpoint, the card's "
        "for exported weights",
    )
    parser.add_argument(
        "--lie-flat",
        default=None,
        help="classes that rest on their flat side, laid flat before the network when sent z-up standing on an edge, "
        "NAME,... such as knife (chosen with bench/lie_flat.py, docs/lie_flat.md); 'none' for no class; default: none "
        "for a checkpoint, the card's for exported weights",
    )
    parser.add_argument(
        "--share-slack",
        type=float,
        default=None,
        help="how far past the training split's graspable-share range an up candidate for orientation=any still counts "
        f"as inside, a share of each end in [0, 1) (chosen with bench/pose.py, docs/pose.md); default: {SHARE_SLACK:g} "
        "for a checkpoint, the card's for exported weights",
    )
    parser.add_argument(
        "--fills",
        default=None,
        help="per-class fills of an upload smaller than the network's count, each served and their probabilities "
        "averaged, NAME=COUNT,... such as mug=4 (chosen with bench/fills.py, docs/fills.md); 'none' for one fill for "
        "every class; default: none for a checkpoint, the card's for exported weights",
    )
    args = parser.parse_args(argv)
    if args.share_slack is not None:
        try:
            check_share_slack(args.share_slack)
        except ValueError as exc:
            parser.error(f"--share-slack {args.share_slack}: {exc}")
    body_axis = _option(parser, "--body-axis", args.body_axis, BodyAxisRule.parse, "give class names such as mug, or none")
    lie_flat = _option(parser, "--lie-flat", args.lie_flat, LieFlatRule.parse, "give class names such as knife, or none")
    pose_weights = _option(
        parser, "--pose-weights", args.pose_weights, parse_class_weights, "give NAME=WEIGHT pairs such as knife=0, or none"
    )
    try:
        smoothing = None if args.smoothing == "none" else MeshSmoothing.parse(args.smoothing)
    except ValueError as exc:
        parser.error(f"--smoothing {args.smoothing!r}: {exc}; give K,BLEND,ROUNDS such as 20,0.7,1, or none")
    shift = _option(parser, "--logit-shift", args.logit_shift, LogitShift.parse, "give NAME=OFFSET pairs such as mug=1,bottle=0.5, or none")
    end = _option(parser, "--end-segment", args.end_segment, EndSegment.parse, "give class names such as knife, or none")
    cap = _option(parser, "--cap-step", args.cap_step, CapStep.parse, "give class names such as bottle, or none")
    check = _option(parser, "--end-check", args.end_check, EndCheck.parse, "give class names such as knife, or none")
    width = _option(parser, "--width-step", args.width_step, WidthStep.parse, "give class names such as knife, or none")
    guard = _option(parser, "--guard-step", args.guard_step, GuardStep.parse, "give class names such as knife, or none")
    fills = _option(parser, "--fills", args.fills, Fills.parse, f"give NAME=COUNT pairs, counts 1 to {MAX_FILLS}, such as mug=4, or none")
    if card_path(args.checkpoint).exists():
        rescript(
            args.checkpoint,
            args.out,
            args.version,
            shift,
            end,
            args.upsample,
            pose_weights,
            body_axis,
            args.share_slack,
            fills,
            cap,
            check,
            width,
            lie_flat,
            guard,
        )
        return
    state = torch.load(args.checkpoint, weights_only=False, map_location="cpu")
    config = state["config"]
    model = build_network(config)
    model.load_state_dict(state["model"])
    model.eval()
    fields = {
        "architecture": config.get("architecture", "dgcnn"),
        "neighbourhood": {
            "method": config["neighbourhood"],
            "alpha": 2.0,
            "graph": args.graph or config.get("graph", "delaunay"),
            "spacing_neighbours": SPACING_NEIGHBOURS,
            "max_rings": MAX_RINGS,
        },
        "loss": {"weighted": config["weighted_loss"], "class_weights_non_graspable_graspable": state["loss_weights"]},
        "training": {
            "config": config,
            "epochs": state["epoch"] + 1,
            "wall_time_s": round(state["elapsed"]),
            "best_val_gmiou": round(state["best"], 2),
            "checkpoint": str(args.checkpoint),
        },
        "upsample": args.upsample or TRAINING_UPSAMPLE,
        "dataset_seed": config["dataset_seed"],
        "pose": _with_lie_flat(
            _with_body_axis(
                _with_pose_weights(pose_prior(args.data, config["dataset_seed"], args.share_slack), pose_weights or {}),
                body_axis or BodyAxisRule(frozenset()),
            ),
            lie_flat or LieFlatRule(frozenset()),
        ),
    }
    if smoothing is not None:
        fields["postprocess"] = {"smoothing": {**smoothing.as_card(), "source": "model.geometry.smoothing; chosen by bench/postprocess.py"}}
    if shift is not None and shift.offsets:
        fields.setdefault("postprocess", {})["logit_shift"] = _shift_card(shift)
    for rule in (end, check, width, guard, cap):
        if rule is not None and rule.classes:
            fields = _with_rule(fields, rule)
    if fills is not None:
        fields = _with_fills(fields, fills)
    if "averaged_epochs" in state:
        # graspseg-average: the weights are the mean of these epochs, best_val_gmiou the mean's own score.
        fields["training"]["averaged_epochs"] = state["averaged_epochs"]
    lineage = training_lineage(config)
    if lineage:
        fields["training"]["initialised_from"] = lineage
        fields["training"]["total_wall_time_s"] = round(state["elapsed"] + sum(stage.get("wall_time_s", 0) for stage in lineage))
    card = export(model, args.out, fields, version=args.version, name=args.name)
    print(f"wrote {args.out} sha256 {card['sha256']} and {card_path(args.out)}")
    print(f"next: graspseg-evaluate --weights {args.out} --write-card (adds the test metrics to the card)")


if __name__ == "__main__":
    main()
