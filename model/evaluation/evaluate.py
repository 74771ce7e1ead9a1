"""The evaluation command: served scores on the test split, its variants and client protocols.

    graspseg-evaluate [--weights weights/graspseg_dgcnn.pt] [--data data] [--protocols all]

Every object is segmented by ``model.inference.Segmenter.segment``, the path the service runs,
so the table is what a client gets. The sets are the paper's Table 1 layout (the clean test split
and its perturbed copies); ``--protocols`` adds the clouds as clients send them
(``model.evaluation.protocols``), on the synthetic split and, when the folder exists, on the real
objects of ``../shared/realdata`` (read in place, never copied).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from model.allocator import keep_freed_memory
from model.classes import class_names
from model.data.dataset import VARIANTS, Split, load_split
from model.data.protocols import PROTOCOLS
from model.geometry.views import MAX_VIEWS
from model.inference import Segmenter
from model.metrics import SegmentationScores, object_ious, summarize

EVAL_SETS = ("test", *[f"test_{v}" for v in VARIANTS])
# the SO(3) set again, with the pose taken as unknown and found (the service's orientation=any)
POSE_FOUND = "test_so3_orientation_any"


def served_probabilities(segmenter: Segmenter, split: Split, orientation: str = "up", views: int = 1, desc: str = "") -> np.ndarray:
    """(S, N) graspable probability of every object of ``split``, as the service answers it."""
    return np.stack(
        [
            segmenter.segment(points, int(c), orientation, views).probability
            for points, c in tqdm(
                zip(split.points, split.class_ids, strict=True), total=len(split), desc=desc, disable=not desc, unit="object"
            )
        ]
    )


def served_scores(
    segmenter: Segmenter, split: Split, name: str, cache_dir: Path | None, orientation: str = "up", views: int = 1, use_cache: bool = True
) -> tuple[SegmentationScores, bool]:
    """Scores of one set as served, kept under ``cache_dir`` by the weights' sha256, the set's
    fingerprint and the recipe (orientation, views, smoothing), so a rerun, or the report after
    ``graspseg-evaluate``, scores only what it has not seen. Returns the scores and whether they
    came from the cache. The cache cannot see a change in the code: ``use_cache=False`` refreshes it."""
    rule = segmenter.smoothing.tag() if segmenter.smoothing else "none"
    graph = segmenter.graph if segmenter.method == "mesh" else segmenter.method
    key = f"scores_{segmenter.card.sha256[:16]}_{name}_{split.fingerprint()}_{orientation}_v{views}_s{rule}_n{graph}"
    path = None if cache_dir is None else cache_dir / f"{key}.npz"
    if use_cache and path is not None and path.exists():
        with np.load(path) as z:
            return summarize(z["per_object"], z["class_ids"]), True
    probs = served_probabilities(segmenter, split, orientation, views, desc=name)
    per_object = object_ious(probs > 0.5, split.labels)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, per_object=per_object, class_ids=split.class_ids)
    return summarize(per_object, split.class_ids), False


def evaluate_sets(
    segmenter: Segmenter, data_dir: Path, sets: tuple[str, ...] = EVAL_SETS, views: int = 1, use_cache: bool = True
) -> dict[str, SegmentationScores]:
    """Served scores on each named split file under ``data_dir``; the SO(3) set is scored a
    second time with the pose found (``POSE_FOUND``, the service's ``orientation=any``)."""
    out = {}
    for name in sets:
        path = data_dir / f"{name}.npz"
        if path.exists():
            split = load_split(path)
            out[name] = served_scores(segmenter, split, name, data_dir / "cache", "up", views, use_cache)[0]
            if name == "test_so3" and segmenter.card.pose is not None:
                out[POSE_FOUND] = served_scores(segmenter, split, name, data_dir / "cache", "any", views, use_cache)[0]
    return out


def scores_table(rows: list[tuple[str, SegmentationScores, str]], *, first_column: str = "method", extra_header: str = "") -> list[str]:
    """Markdown lines in the paper's Table 1 layout: a label, gmIoU, each class's mIoU (percent,
    – for a class the set lacks) and an optional extra column."""
    names = class_names()
    head = f"| {first_column} | gmIoU | " + " | ".join(names) + " |" + (f" {extra_header} |" if extra_header else "")
    lines = [head, "|---" * (len(names) + 2 + bool(extra_header)) + "|"]
    for label, s, extra in rows:
        cells = " | ".join(f"{s.per_class[n]:.2f}" if n in s.per_class else "–" for n in names)
        lines.append(f"| {label} | {s.gmiou:.2f} | {cells} |" + (f" {extra} |" if extra_header else ""))
    return lines


def table(results: dict[str, SegmentationScores]) -> str:
    """Markdown: one row per evaluation set."""
    return "\n".join(scores_table([(name, s, "") for name, s in results.items()], first_column="test set"))


def as_metrics(results: dict[str, SegmentationScores]) -> dict:
    """JSON-ready metrics for the weights card."""
    return {
        name: {"gmiou": round(s.gmiou, 2), "class_miou": {k: round(v, 2) for k, v in s.per_class.items()}} for name, s in results.items()
    }


def results_table(metrics: dict) -> str:
    """The README's results table, written from a card's ``metrics``: served gmIoU and class mIoU
    on the clean test split, each perturbed set and each client protocol, synthetic and real. A
    test compares the README with this, so the two cannot drift."""
    names = class_names()
    lines = ["| cloud | gmIoU | " + " | ".join(names) + " |", "|---" * (len(names) + 2) + "|"]

    def row(label: str, m: dict) -> str:
        cells = " | ".join(f"{m['class_miou'][n]:.2f}" if n in m["class_miou"] else "–" for n in names)
        return f"| {label} | {m['gmiou']:.2f} | {cells} |"

    for name, m in metrics.get("test_sets", {}).items():
        lines.append(row(f"synthetic `{name}`", m))
    for group, protocols in metrics.get("protocols", {}).items():
        for protocol, m in protocols.items():
            if protocol != "frame_invariance":
                lines.append(row(f"{group.split(' ')[0]} `{protocol}`", m))
    return "\n".join(lines)


def results_page(card: dict) -> str:
    """``docs/results.md``: every table the card's metrics hold, end accuracy included."""
    metrics = card["metrics"]
    names = class_names()
    lines = [
        "# Results",
        "",
        f"Written by `{metrics['command']} --write-card --results docs/results.md` from the card of "
        f"`weights/{card['file']}` (sha256 `{card['sha256']}`), as served: a knife on its edge laid flat (the card's "
        "`pose.lie_flat`), the network, then the card's rules (logit shift, smoothing, end segment, end check, width "
        "step, guard step, cap step), on each of the fills the card gives a small upload's "
        "class, averaged. IoU in percent: per object the mean of the graspable and non-graspable part IoUs; class "
        "mIoU the mean over objects; gmIoU the mean over classes present. `realdata` is `../shared/realdata` (mugs and "
        "knives only), read in place.",
        "",
        "## mIoU",
        "",
        results_table(metrics),
    ]
    for group, protocols in metrics.get("protocols", {}).items():
        present = [n for n in names if any(n in m.get("end_accuracy", {}) for m in protocols.values() if isinstance(m, dict))]
        lines += ["", f"## End accuracy, {group} (% of objects with the graspable part on the right end or side)", ""]
        lines += ["| protocol | " + " | ".join(present) + " |", "|---" * (len(present) + 1) + "|"]
        for protocol, m in protocols.items():
            if protocol == "frame_invariance":
                continue
            lines.append(f"| `{protocol}` | " + " | ".join(f"{m['end_accuracy'][n]:.1f}" for n in present) + " |")
        if "frame_invariance" in protocols:
            inv = protocols["frame_invariance"]
            lines += [
                "",
                f"Frame invariance: {inv['identical']} of {inv['sent']} clouds sent in millimetres, translated by up to a metre and "
                f"turned to a random yaw got the same label on every point as in metres at rest (worst {100 * inv['worst_share']:.2f} %).",
            ]
    return "\n".join(lines) + "\n"


def segmenter_for(weights: Path, network_only: bool = False) -> Segmenter:
    """The served segmenter for ``weights``; ``network_only`` drops the card's smoothing."""
    segmenter = Segmenter.from_file(weights)
    if network_only and segmenter.card.postprocess is not None:
        card = segmenter.card.model_copy(update={"postprocess": None})
        segmenter = Segmenter(segmenter.network, card)
    return segmenter


def main(argv: list[str] | None = None) -> None:
    from model.data.realdata import DEFAULT_ROOT
    from model.evaluation import protocols as client
    from model.weights import DEFAULT_WEIGHTS, card_path

    parser = argparse.ArgumentParser(description="Evaluate exported weights as served: test sets and client protocols.")
    parser.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    parser.add_argument("--data", type=Path, default=Path("data"))
    parser.add_argument("--json", action="store_true", help="print metrics as JSON as well")
    parser.add_argument("--write-card", action="store_true", help="record the metrics in the weights card")
    parser.add_argument("--results", type=Path, help="with --write-card: write this results page from the card (docs/results.md)")
    parser.add_argument("--sets", nargs="*", default=list(EVAL_SETS), choices=EVAL_SETS, help="which test sets (default: all; none: skip)")
    parser.add_argument(
        "--protocols", nargs="*", default=[], choices=[*PROTOCOLS, "all"], help="client protocols to score (model.data.protocols)"
    )
    parser.add_argument("--split", default="test", choices=("val", "test"), help="the synthetic split the protocols use (tune on val)")
    parser.add_argument("--realdata", type=Path, default=DEFAULT_ROOT, help="real objects for the protocols, when the folder exists")
    parser.add_argument("--per-class", type=int, default=None, help="only the first objects of each class (quick looks)")
    parser.add_argument(
        "--views", type=int, default=1, choices=range(1, MAX_VIEWS + 1), help="test-time views averaged, as a request's views (default 1)"
    )
    parser.add_argument("--no-cache", action="store_true", help="score every set again instead of reusing scores kept by sha256")
    parser.add_argument(
        "--network-only", action="store_true", help="leave out the smoothing the card names (postprocess.smoothing): the network alone"
    )
    args = parser.parse_args(argv)
    keep_freed_memory(True)
    if args.write_card and (args.views != 1 or args.network_only or args.per_class or args.split != "test"):
        parser.error("the card records what a plain request is served on the whole test split: --write-card needs the defaults")
    if not (args.data / f"{args.split}.npz").exists():
        raise SystemExit(f"no {args.split} split under {args.data}: run `graspseg-dataset --out {args.data}` first")
    segmenter = segmenter_for(args.weights, args.network_only)
    viewed = f", {args.views} test-time views averaged" if args.views > 1 else ""
    smoothing = segmenter.smoothing
    served = f", smoothed along the mesh {smoothing.tag()}" if smoothing else ", the network alone (no smoothing)"
    print(f"weights {args.weights} sha256 {segmenter.card.sha256}{viewed}{served}")
    metrics: dict = {}
    if args.sets:
        results = evaluate_sets(segmenter, args.data, tuple(args.sets), views=args.views, use_cache=not args.no_cache)
        print(table(results))
        metrics["test_sets"] = as_metrics(results)
    protocols = list(PROTOCOLS) if "all" in args.protocols else args.protocols
    if protocols:
        from model.evaluation.report import first_per_class

        split = first_per_class(load_split(args.data / f"{args.split}.npz"), args.per_class)
        groups = {f"synthetic {args.split}": list(client.synthetic_objects(split))}
        real = client.real_objects(args.realdata)
        if real:
            groups["real (shared/realdata)"] = real if args.per_class is None else client.first_objects(real, args.per_class)
        else:
            print(f"(no real objects at {args.realdata}: synthetic protocols only)")
        metrics["protocols"] = {}
        for group, objects in groups.items():
            scored = client.score_protocols(segmenter, objects, protocols)
            print(f"\n{group}, {len(objects)} objects, as clients send them:\n")
            print(client.protocol_tables(scored))
            metrics["protocols"][group] = client.as_metrics(scored)
            if "tabletop" in protocols:
                same, total, worst = client.frame_invariance(segmenter, client.first_objects(objects, 10))
                print(
                    f"\nframe invariance: {same} of {total} clouds sent in mm, moved up to 1 m and turned got the same label on every point"
                )
                print(f"as in metres at rest (worst: {100 * worst:.2f} % of points the same)")
                metrics["protocols"][group]["frame_invariance"] = {"identical": same, "sent": total, "worst_share": round(worst, 6)}
    if args.json:
        print(json.dumps(metrics))
    if args.write_card:
        path = card_path(args.weights)
        card = json.loads(path.read_text())
        card["metrics"] = {
            **card.get("metrics", {}),
            **metrics,
            "points": segmenter.points,
            "smoothing": smoothing.as_card() if smoothing else None,
            "command": " ".join(
                ["graspseg-evaluate", "--weights", str(args.weights), "--data", str(args.data)]
                + (["--sets", *args.sets] if args.sets else [])
                + (["--protocols", *args.protocols] if args.protocols else [])
            ),
        }
        path.write_text(json.dumps(card, indent=2) + "\n")
        print(f"wrote the metrics into {path}")
        if args.results:
            args.results.write_text(results_page(card))
            print(f"wrote {args.results}; the README's results table is:\n{results_table(card['metrics'])}")


if __name__ == "__main__":
    main()
