"""How the up axis is chosen for ``orientation=any``, and the weight that choice uses.

    python bench/pose.py [--weights weights/graspseg_dgcnn.pt] [--data data] [--out docs/pose.md]
                         [--realdata ../shared/realdata]

The validation split is put in random SO(3) poses (its own seed, not the test variant's); each
shape is labelled under its six up candidates (model.geometry.pose), and the candidate is picked
by the prior alone, by confidence alone, and by the prior plus confidence at a sweep of weights,
with and without passing over candidates whose graspable share is outside the class's range.
The one weight is chosen on validation; the test SO(3) set is shown beside it, never chosen on,
as is the oracle (the best candidate by true IoU), which bounds what any choice among these
candidates can reach.

Then a weight per class: each class's validation mIoU at every weight, and the weight each class
would keep (export's ``--pose-weights``). Then, when the folder is there, the real objects of
``../shared/realdata`` sent as the ``any_pose`` protocol through the served path, every class at
every weight: the real voxel knives, one or two cells thick, are where the one weight fails.
Then the share rule's slack (how far past the training range of graspable shares a candidate
still counts as inside; export's ``--share-slack``), on validation and the real objects. Last,
bottles and mugs (bodies of revolution) with the body axis in place of the principal axes,
at each neighbour count and largest ratio, on validation and the real objects (export's
``--body-axis``; docs/pose.md says what was chosen from which table).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from latency import segment_latency
from served import MemoForward

from model.card import ModelCard, NeighbourhoodCard
from model.classes import CLASSES, class_names
from model.data.cache import cached_subsets, take_subsets
from model.data.dataset import load_split, make_variant
from model.data.realdata import DEFAULT_ROOT
from model.evaluation.predict import candidate_probabilities
from model.evaluation.protocols import ProtocolScores, real_objects, score_protocol, sent_objects, synthetic_objects
from model.geometry.pose import BodyAxisRule, UpPrior, body_axis
from model.inference import Segmenter
from model.metrics import object_iou, object_ious, summarize
from model.weights import DEFAULT_WEIGHTS, load_torchscript

WEIGHTS = (0.0, 10.0, 30.0, 100.0, 300.0, 1000.0)
# the classes whose body is a surface of revolution, and the body-axis settings swept for them
BODY_CLASSES = ("bottle", "mug")
BODY_NEIGHBOURS = (20, 40)
BODY_RATIOS = (0.5, 0.6, 0.7, 0.75, 0.8, 0.9, 1.0)
SLACKS = (0.0, 0.1, 0.2, 0.3, 0.5)
VAL_SO3_SEED = 4321
# a class keeps the card's one weight unless its own beats it by this much on validation: with 30
# objects a class, one object more or less on the right axis moves a class mIoU by about 1-2
MARGIN = 1.0


def shown(path: Path) -> str:
    """A path as the command line in the repository root would give it."""
    try:
        return str(path.resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def per_candidate(network, card: dict, split, name: str, cache_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """(S, 6) IoU of each candidate's labels and (S, 6, N) their probabilities."""
    method, graph = card["neighbourhood"]["method"], NeighbourhoodCard.model_validate(card["neighbourhood"]).graph
    cache = cached_subsets(split, name, split.points.shape[1], 1, int(card["k"]), method, cache_dir, graph=graph)
    pts, labels = take_subsets(split, cache)
    _, probs = candidate_probabilities(network, pts, split.class_ids, cache.neighbours[:, 0])
    ious = np.stack([object_ious(probs[:, j] > 0.5, labels) for j in range(probs.shape[1])], axis=1)
    return ious, probs


def chosen_scores(ious: np.ndarray, probs: np.ndarray, class_ids: np.ndarray, prior: UpPrior, weight: float | None, share: bool):
    """gmIoU and class mIoUs of one rule; ``weight=None`` is confidence alone (a flat prior);
    ``share``: candidates outside the class's graspable-share range are passed over."""
    rows = np.arange(len(ious))
    used = prior if share else UpPrior(prior.rank_counts)
    if weight is None:
        used = replace(used, rank_counts=np.zeros_like(prior.rank_counts))
    pick = [used.choose(p, int(c), 1.0 if weight is None else weight) for p, c in zip(probs, class_ids, strict=True)]
    return summarize(ious[rows, pick], class_ids)


def served_scores(results: dict, prior: UpPrior) -> list:
    """Each set's scores with the candidate ``prior`` itself picks (its weights, share rule on)."""
    out = []
    for ious, probs, class_ids in results.values():
        pick = [prior.choose(p, int(c)) for p, c in zip(probs, class_ids, strict=True)]
        out.append(summarize(ious[np.arange(len(ious)), pick], class_ids))
    return out


def per_class_weights(ious: np.ndarray, probs: np.ndarray, class_ids: np.ndarray, prior: UpPrior) -> tuple[dict, dict[str, float]]:
    """Per class, its validation mIoU at each weight of ``WEIGHTS`` with the share rule, and the
    weight kept for it: its best, where that beats the card's one weight by ``MARGIN``."""
    by_weight = {w: chosen_scores(ious, probs, class_ids, prior, w, True).per_class for w in WEIGHTS}
    table = {name: {w: scores[name] for w, scores in by_weight.items()} for name in by_weight[WEIGHTS[0]]}
    chosen = {}
    for name, row in table.items():
        best = max(row, key=lambda w: (round(row[w], 6), -w))
        chosen[name] = best if row[best] >= row.get(prior.weight, -np.inf) + MARGIN else prior.weight
    return table, chosen


def spec(weights: dict[str, float]) -> str:
    """Per-class weights as export's ``--pose-weights`` reads them."""
    return ",".join(f"{name}={w:g}" for name, w in weights.items()) or "none"


def body_spec(prior: UpPrior) -> str:
    """What the card's body-axis rule does, in words."""
    rule = prior.body_axis
    if rule is None:
        return "no class takes its body axis as its up axis"
    return (
        f"the classes `{', '.join(sorted(rule.classes))}` take their body axis instead (where its ratio is at most "
        f"{rule.max_ratio:g}, normals of {rule.neighbours} neighbours: last table)"
    )


def per_class_section(results: dict, prior: UpPrior, names: list[str]) -> list[str]:
    """A weight for each class, chosen on validation: the classes' up axes differ in how sure
    their prior is (a knife rests on its flat side, a mug on its base or its side), so one weight
    for all of them trades one class against another."""
    table, chosen = per_class_weights(*next(iter(results.values())), prior)
    lines = [
        "## A weight per class",
        "",
        f"Validation class mIoU at each weight (share in range); a class keeps the card's one weight unless its best "
        f"weight beats it by {MARGIN:g} or more (a tie keeps the smaller weight).",
        "",
        "| class | " + " | ".join(f"{w:g}" for w in WEIGHTS) + " | kept |",
        "|---" * (len(WEIGHTS) + 2) + "|",
    ]
    for name in names:
        lines.append(f"| {name} | " + " | ".join(f"{table[name][w]:.2f}" for w in WEIGHTS) + f" | {chosen[name]:g} |")
    own = {name: w for name, w in chosen.items() if w != prior.weight}
    kept = served_scores(results, replace(prior, class_weights=own))
    card = served_scores(results, prior)
    one = served_scores(results, replace(prior, class_weights={}))
    compared = "; ".join(
        f"{label} {k.gmiou:.2f}, the card's {c.gmiou:.2f}, the one weight {o.gmiou:.2f}"
        for label, k, c, o in zip(results, kept, card, one, strict=True)
    )
    lines += [
        "",
        f"`--pose-weights {spec(own)}`, the card's `{spec(dict(prior.class_weights))}` and the one weight "
        f"{prior.weight:g} for every class: {compared}.",
    ]
    return lines


def section_head(title: str, text: str, columns: list[str]) -> list[str]:
    """A section's title, its paragraph and its table's header, as Markdown lines."""
    return [f"## {title}", "", text, "", "| " + " | ".join(columns) + " |", "|---" * len(columns) + "|"]


def served_any_pose(network, card: dict, objects: list, variants: dict[float, Callable[[UpPrior], UpPrior]]) -> dict[float, ProtocolScores]:
    """The objects sent as ``any_pose`` through the served path (logit shift, smoothing and end
    segment included) once per variant of the card's up-axis rule, each forward pass run once."""
    served = Segmenter(network, ModelCard.parse(card), MemoForward(network))
    base = served.up_prior
    out = {}
    for key, vary in variants.items():
        served.up_prior = vary(base)
        out[key] = score_protocol(served, objects, "any_pose", progress=False)
    return out


def end_cells(runs: dict[float, ProtocolScores], name: str) -> list[str]:
    """A class's mIoU and end accuracy in each run, as table cells."""
    return [f"{r.scores.per_class[name]:.2f} ({r.end_accuracy[name]:.1f} %)" for r in runs.values()]


def real_section(network, card: dict, root: Path) -> list[str]:
    """The real objects of ``../shared/realdata`` sent as ``any_pose`` through the served path
    (logit shift, smoothing and end segment included), each class at each weight: the voxel
    objects' up axes are not the generator's, and validation cannot see that."""
    objects = real_objects(root)
    if not objects:
        return [f"(no real objects at {root}: the real-object sweep is skipped)"]
    scores = served_any_pose(
        network, card, objects, {w: lambda p, w=w: replace(p, class_weights=dict.fromkeys(class_names(), w)) for w in WEIGHTS}
    )
    present = list(scores[WEIGHTS[0]].scores.per_class)
    lines = section_head(
        "Real objects",
        "`../shared/realdata` sent as the `any_pose` protocol sends them (`graspseg-evaluate --protocols any_pose`), "
        "served with the card's logit shift, smoothing and end segment, every class at each weight; mIoU, and the "
        "share of objects whose graspable part is on the right end or side.",
        ["class", *(f"{w:g}" for w in WEIGHTS)],
    )
    for name in present:
        lines.append(f"| {name} | " + " | ".join(end_cells(scores, name)) + " |")
    return lines


def slack_section(results: dict, prior: UpPrior, network, card: dict, real: list, names: list[str]) -> list[str]:
    """The share rule's slack: each class at each slack on validation (the network alone, the
    card's weights, the six principal axes) and, when there, the real objects sent as ``any_pose``
    through the served path; the test SO(3) gmIoU beside, only read."""
    scored = {m: served_scores(results, replace(prior, share_slack=m)) for m in SLACKS}
    lines = section_head(
        "The share rule's slack",
        "How far past the training split's graspable-share range a candidate still counts as inside "
        "(`graspable_share_slack`: the least share times 1 - slack, the greatest times 1 + slack). Validation class "
        "mIoU with the card's weights, the network alone among the six principal axes; the real objects served as "
        "`any_pose` (mIoU, and the end right); the test SO(3) gmIoU is only read.",
        ["objects", "class", *(f"{m:g}" for m in SLACKS)],
    )
    for name in names:
        lines.append(f"| validation, SO(3) | {name} | " + " | ".join(f"{scored[m][0].per_class[name]:.2f}" for m in SLACKS) + " |")
    lines.append("| validation, SO(3) | gmIoU | " + " | ".join(f"{scored[m][0].gmiou:.2f}" for m in SLACKS) + " |")
    lines.append("| test, SO(3) (read only) | gmIoU | " + " | ".join(f"{scored[m][-1].gmiou:.2f}" for m in SLACKS) + " |")
    if real:
        runs = served_any_pose(network, card, real, {m: lambda p, m=m: replace(p, share_slack=m) for m in SLACKS})
        for name in runs[SLACKS[0]].scores.per_class:
            lines.append(f"| real (shared/realdata) | {name} | " + " | ".join(end_cells(runs, name)) + " |")
    return lines


def body_axis_runs(network, card: dict, objects: list, name: str) -> dict[int | None, tuple[np.ndarray, np.ndarray]]:
    """A class's objects sent as ``any_pose`` through the served path, with the principal-axis
    candidates (key None) and with the body axis always used at each of ``BODY_NEIGHBOURS``:
    (per object IoU, per object body-axis ratio). A ratio threshold then picks, object by object,
    between the two runs: what serving with that ``max_ratio`` gives, at one run's cost."""
    served = Segmenter(network, ModelCard.parse(card), MemoForward(network))
    base = served.up_prior
    out: dict[int | None, tuple[np.ndarray, np.ndarray]] = {}
    for k in (None, *BODY_NEIGHBOURS):
        served.up_prior = replace(base, body_axis=None if k is None else BodyAxisRule(frozenset({name}), 1.0, k))
        ious, ratios = [], []
        for _, cloud, seg in sent_objects(served, objects, "any_pose", progress=False):
            ious.append(100.0 * object_iou(seg.labels, cloud.labels).mean)
            ratios.append(np.nan if k is None else body_axis(served.sample(cloud.points)[1], k)[1])
        out[k] = np.array(ious), np.array(ratios)
    return out


def body_axis_section(network, card: dict, object_sets: dict[str, list]) -> list[str]:
    """The classes with a body of revolution sent as ``any_pose``, served with the principal-axis
    candidates and with the body axis at each neighbour count and largest ratio: whether the body
    axis replaces the principal axes (export's ``--body-axis``) is chosen from this table."""
    lines = section_head(
        "The body axis",
        "Bottles and mugs sent as the `any_pose` protocol sends them, through the served path; class mIoU with the "
        "six principal-axis candidates, and with the two ways along the body axis (`model.geometry.pose.body_axis`) "
        "wherever its ratio is at most the column's (`max_ratio`; 1: always), normals fitted to `k` neighbours. "
        "The share of objects that take the body axis is in brackets.",
        ["objects", "class", "k", "principal axes", *(f"{r:g}" for r in BODY_RATIOS)],
    )
    for label, objects in object_sets.items():
        for c in CLASSES:
            if c.name not in BODY_CLASSES:
                continue
            mine = [o for o in objects if o.class_id == c.id]
            if not mine:
                continue
            runs = body_axis_runs(network, card, mine, c.name)
            off = runs[None][0]
            for k in BODY_NEIGHBOURS:
                on, ratios = runs[k]
                cells = [f"{np.where(ratios <= r, on, off).mean():.2f} ({100 * np.mean(ratios <= r):.0f} %)" for r in BODY_RATIOS]
                lines.append(f"| {label} | {c.name} | {k} | {off.mean():.2f} | " + " | ".join(cells) + " |")
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    parser.add_argument("--data", type=Path, default=Path("data"))
    parser.add_argument("--out", type=Path, default=Path("docs/pose.md"))
    parser.add_argument("--realdata", type=Path, default=DEFAULT_ROOT, help="real objects to sweep too, when the folder exists")
    args = parser.parse_args(argv)
    torch.set_num_threads(2)
    network, card = load_torchscript(args.weights)
    prior = UpPrior.from_card(card)
    cache_dir = args.data / "cache"
    t0 = time.perf_counter()
    val = make_variant("so3", load_split(args.data / "val.npz"), seed=VAL_SO3_SEED)
    sets = {"validation, SO(3)": (val, "val_so3"), "test, SO(3)": (load_split(args.data / "test_so3.npz"), "test_so3")}
    results = {label: (*per_candidate(network, card, split, name, cache_dir), split.class_ids) for label, (split, name) in sets.items()}
    rules = [("prior alone (weight 0)", 0.0, False), ("confidence alone", None, False)]
    rules += [(f"prior + {w:g} x confidence", w, False) for w in WEIGHTS[1:]]
    rules += [(f"prior + {w:g} x confidence, share in range", w, True) for w in WEIGHTS]
    names = class_names()
    lines = [
        "# Finding the up axis (`orientation=any`)",
        "",
        f"Made by `python bench/pose.py --weights {shown(args.weights)}` (weights sha256 {card['sha256'][:16]}…), "
        "{elapsed:.0f} s on two CPU cores. gmIoU in percent; the validation split is put in random "
        f"poses with seed {VAL_SO3_SEED}. The card serves weight {prior.weight:g} with the share rule (slack "
        f"{prior.share_slack:g}), and their own weights to "
        f"`{spec(dict(prior.class_weights))}` (model.geometry.pose, docs/model.md says why); {body_spec(prior)}. Rules are "
        "chosen on validation (and on the real objects, the last three tables); the test column is only read. Every row of the "
        "first two tables is the network alone (no logit shift or smoothing), choosing among the six principal axes.",
        "",
        "| rule | " + " | ".join(results) + " | test, SO(3): " + ", ".join(names) + " |",
        "|---" * (len(results) + 2) + "|",
    ]
    validation: dict[tuple[float | None, bool], tuple[str, float]] = {}  # (weight, share) -> label, gmIoU
    for label, weight, share in rules:
        scores = [chosen_scores(ious, probs, cids, prior, weight, share) for ious, probs, cids in results.values()]
        validation[weight, share] = label, scores[0].gmiou
        test = scores[-1]
        lines.append(
            f"| {label} | "
            + " | ".join(f"{s.gmiou:.2f}" for s in scores)
            + " | "
            + ", ".join(f"{test.per_class[n]:.1f}" for n in names)
            + " |"
        )
    oracle = [summarize(ious.max(axis=1), cids) for ious, _, cids in results.values()]
    lines.append(
        "| oracle: best candidate by true IoU | "
        + " | ".join(f"{s.gmiou:.2f}" for s in oracle)
        + " | "
        + ", ".join(f"{oracle[-1].per_class[n]:.1f}" for n in names)
        + " |"
    )
    best, best_score = max(validation.values(), key=lambda rule: rule[1])
    _, card_score = validation.get((prior.weight, True), ("", float("nan")))
    lines += ["", f"Best on validation: {best} ({best_score:.2f}); the card's one weight scores {card_score:.2f} there."]
    lines += ["", *per_class_section(results, prior, names)]
    lines += ["", *real_section(network, card, args.realdata)]
    real = real_objects(args.realdata)
    lines += ["", *slack_section(results, prior, network, card, real, names)]
    body_sets = {"synthetic val": list(synthetic_objects(load_split(args.data / "val.npz")))}
    if real:
        body_sets["real (shared/realdata)"] = real
    lines += ["", *body_axis_section(network, card, body_sets)]
    served = Segmenter(network, ModelCard.parse(card))
    latency = segment_latency(served, sets["test, SO(3)"][0], {o: {"orientation": o} for o in ("up", "any")})
    lines += [
        "",
        f"Cost on the request path (`Segmenter.segment`, the first 20 test clouds, median, {torch.get_num_threads()} threads): "
        f"orientation=up {latency['up']:.0f} ms, orientation=any {latency['any']:.0f} ms "
        "(the six candidates share one mesh and run a frame a forward pass; a mug with a clear body axis has two).",
    ]
    lines[2] = lines[2].replace("{elapsed:.0f}", f"{time.perf_counter() - t0:.0f}")  # the whole run's time
    text = "\n".join(lines) + "\n"
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
