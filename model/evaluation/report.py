"""The benchmark report: every committed model on every test set, the paper's statistics, figures.

    graspseg-report [--config configs/report_benchmark.toml] [--data data] [--out reports]

Reads committed weights only (no training) and writes ``reports/benchmark.md`` and its
figures. Each number in the report comes from this command and names the sha256 of the
weights it came from. Scores are kept under ``data/cache`` by that sha256, so a rerun only
evaluates models it has not seen (``--no-cache`` evaluates all again). The real objects in
``../shared/realdata`` are scored when that folder exists and skipped with a note when not.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from model.allocator import keep_freed_memory
from model.classes import CLASSES
from model.data.dataset import Split, load_split
from model.data.realdata import DEFAULT_ROOT, UP_AXIS, realdata_split
from model.evaluation.evaluate import EVAL_SETS, scores_table, segmenter_for, served_scores
from model.evaluation.figures import box_plots, prediction_grid
from model.evaluation.statistics import dunnett_vs_control, f_test_variances, one_way_anova, unpaired_t_test
from model.inference import Segmenter
from model.metrics import SegmentationScores, object_ious, summarize

NOISY_SET = "test_noise_0.02"
REALDATA = "realdata"


@dataclass(frozen=True)
class Method:
    key: str
    label: str
    weights: Path
    paper_gmiou: float | None = None


def shipped_epochs(training: dict) -> str:
    """Which epochs the weights are: an averaged checkpoint is not any one epoch, and calling it
    the best epoch would misstate what was selected on validation."""
    averaged = training.get("averaged_epochs")
    if not averaged:
        return f"best at epoch {training.get('epochs', '?')}"
    if list(averaged) == list(range(averaged[0], averaged[-1] + 1)):
        return f"mean of epochs {averaged[0]}–{averaged[-1]}"
    return f"mean of epochs {', '.join(map(str, averaged))}"


def load_methods(path: Path) -> tuple[list[Method], str]:
    """The methods of a report config and the key of the control (the method the paper tests)."""
    with open(path, "rb") as f:
        config = tomllib.load(f)
    methods = [Method(m["key"], m["label"], Path(m["weights"]), m.get("paper_gmiou")) for m in config["methods"]]
    control = config["control"]
    if control not in {m.key for m in methods}:
        raise ValueError(f"control {control!r} in {path} is not one of the methods {[m.key for m in methods]}")
    return methods, control


def first_per_class(split: Split, per_class: int | None) -> Split:
    """The first ``per_class`` objects of each class (the whole split when None)."""
    if per_class is None:
        return split
    keep = np.concatenate([np.flatnonzero(split.class_ids == c.id)[:per_class] for c in CLASSES])
    keep.sort()
    return split.take(keep)


def floor_scores(split: Split) -> SegmentationScores:
    """What answering 'nothing is graspable' scores: the line every method must clear."""
    return summarize(object_ious(np.zeros_like(split.labels), split.labels), split.class_ids)


def predictions(segmenter: Segmenter, split: Split, per_class: int) -> tuple[Split, np.ndarray]:
    """0/1 predictions for the first objects of each class (figures): the objects and labels."""
    chosen = first_per_class(split, per_class)
    return chosen, np.stack([segmenter.segment(p, int(c)).labels for p, c in zip(chosen.points, chosen.class_ids, strict=True)])


def evaluated(seconds: float, reused: int, sets: int) -> str:
    if reused == sets:
        return "scores reused from the cache"
    return f"{seconds:.0f} s" + (f" ({reused} of {sets} sets from the cache)" if reused else "")


def _p(p: float) -> str:
    return f"{p:.2e}" if p < 1e-3 else f"{p:.4f}"


def statistics_section(methods: list[Method], control: str, test: dict[str, SegmentationScores]) -> list[str]:
    ctrl = next(m for m in methods if m.key == control)
    others = [m for m in methods if m.key != control]
    c = 100.0 * test[control].per_object
    lines = [
        f"Per-object IoU (%) on the test split, all classes pooled (n = {len(c)} objects per method); "
        f"control: **{ctrl.label}**. scipy.stats: `ttest_ind` (equal variances), F-test of variances on the "
        "F distribution, `f_oneway`, `dunnett`.",
        "",
        "### Unpaired t-tests and F-tests of variances (the paper's Tables 2 and 3)",
        "",
        "| control vs | mean difference (control − other) | 95% CI | t | df | p | F (variances) | DFn, DFd | p (F) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for m in others:
        o = 100.0 * test[m.key].per_object
        t, f = unpaired_t_test(c, o), f_test_variances(c, o)
        lines.append(
            f"| {m.label} | {t.mean_difference:.2f} | [{t.ci_low:.2f}, {t.ci_high:.2f}] | {t.t:.3f} | {t.df} | {_p(t.p)} "
            f"| {f.f:.3f} | {f.df_num}, {f.df_den} | {_p(f.p)} |"
        )
    a = one_way_anova([100.0 * test[m.key].per_object for m in methods])
    lines += [
        "",
        "### One-way ANOVA over all methods (the paper's Table 4)",
        "",
        "| F | DFn | DFd | p |",
        "|---|---|---|---|",
        f"| {a.f:.3f} | {a.df_between} | {a.df_within} | {_p(a.p)} |",
        "",
        "### Dunnett's multiple comparisons against the control (the paper's Table 5)",
        "",
        "| control vs | mean difference (control − other) | 95% CI | statistic | adjusted p |",
        "|---|---|---|---|---|",
    ]
    for m, row in zip(others, dunnett_vs_control(c, [100.0 * test[m.key].per_object for m in others])):
        lines.append(
            f"| {m.label} | {-row.mean_difference:.2f} | [{-row.ci_high:.2f}, {-row.ci_low:.2f}] | {-row.statistic:.3f} | {_p(row.p)} |"
        )
    return lines


def run_report(
    config: Path,
    data_dir: Path,
    out_dir: Path,
    realdata_root: Path | None = DEFAULT_ROOT,
    per_class: int | None = None,
    figure_objects: int = 2,
    use_cache: bool = True,
) -> Path:
    """Evaluate every method of ``config`` and write ``out_dir/benchmark.md`` with its figures."""
    started = time.perf_counter()
    methods, control = load_methods(config)
    # the networks alone, so the methods compare as networks (graspseg-evaluate gives served figures)
    loaded = {m.key: segmenter_for(m.weights, network_only=True) for m in methods}
    suffix = f"_first{per_class}" if per_class else ""
    sets: dict[str, Split] = {}
    for name in EVAL_SETS:
        path = data_dir / f"{name}.npz"
        if path.exists():
            sets[name] = first_per_class(load_split(path), per_class)
    if "test" not in sets:
        raise SystemExit(f"no test split under {data_dir}: run `graspseg-dataset --out {data_dir}` first")
    real = realdata_split(realdata_root) if realdata_root is not None else None
    if real is not None:
        sets[REALDATA] = first_per_class(real, per_class)
    results: dict[str, dict[str, SegmentationScores]] = {}
    seconds: dict[str, float] = {}
    reused: dict[str, int] = {}
    for m in methods:
        t0 = time.perf_counter()
        scored = {
            name: served_scores(loaded[m.key], split, name + suffix, data_dir / "cache", use_cache=use_cache)
            for name, split in sets.items()
        }
        results[m.key] = {name: s for name, (s, _) in scored.items()}
        reused[m.key] = sum(r for _, r in scored.values())
        seconds[m.key] = time.perf_counter() - t0
        print(f"{m.label}: {seconds[m.key]:.0f} s, test gmIoU {results[m.key]['test'].gmiou:.2f}", flush=True)

    figures = out_dir / "figures"
    test_by_label = {m.label: results[m.key]["test"] for m in methods}
    box = box_plots(test_by_label, figures)
    visual = []
    for set_name, file, caption in (("test", "visual_test.png", "clean"), (NOISY_SET, "visual_noise.png", "noise 0.02")):
        if set_name in sets:
            chosen, pred = predictions(loaded[control], sets[set_name], figure_objects)
            visual.append(prediction_grid(chosen.points, chosen.labels, pred, chosen.class_ids, figures / file, figure_objects, caption))

    command = f"graspseg-report --config {config} --data {data_dir} --out {out_dir}"
    if per_class:
        command += f" --per-class {per_class}"
    total = time.perf_counter() - started
    ctrl_label = next(m.label for m in methods if m.key == control)
    lines = [
        "# Benchmark: enhanced DGCNN against PointNet and PointNet++ on graspseg's synthetic objects",
        "",
        f"Generated by `{command}` (`make report`) from committed weights only, in {total:.0f} s on "
        f"{os.cpu_count()} CPU cores ({platform.machine()}, torch {torch.__version__}, {torch.get_num_threads()} threads), "
        f"{time.strftime('%Y-%m-%d', time.gmtime())}. Rerun it to regenerate every number and figure below.",
        "",
        "IoU per object = mean of the graspable and the non-graspable part IoU (`model/metrics.py`); class mIoU = mean "
        "over the class's objects; gmIoU = mean over classes. All in percent. The *floor* row is what answering "
        "'nothing is graspable' scores: read every IoU against it. Every row is the network alone: the smoothing "
        "along the mesh that the service applies after the network when a card names one (`postprocess.smoothing`) "
        "is left out, so the methods compare as networks; `graspseg-evaluate` gives the served figures.",
        "",
        "## Methods",
        "",
        "| method | weights | sha256 | architecture | transform neighbours | loss | training (wall time to that epoch) | evaluation time |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for m in methods:
        card = loaded[m.key].card.as_dict()
        tr = card.get("training", {})
        loss = "weighted CE (paper)" if card.get("loss", {}).get("weighted") else "plain CE"
        scheduled = sum(p["epochs"] for p in tr.get("config", {}).get("phases", [])) or "?"
        budget = f"{shipped_epochs(tr)} of {scheduled}, {tr.get('wall_time_s', '?')} s" if tr else "?"
        lines.append(
            f"| {m.label} | `{m.weights}` | `{card['sha256'][:16]}…` | {card.get('architecture', 'dgcnn')} "
            f"| {card['neighbourhood']['method']} | {loss} | {budget} | {evaluated(seconds[m.key], reused[m.key], len(sets))} |"
        )
    n_test = len(sets["test"])
    lines += [
        "",
        f"## Table 1: mIoU on the synthetic test split ({n_test} objects, {sets['test'].points.shape[1]} points each)",
        "",
    ]
    rows = [(m.label, results[m.key]["test"], f"{m.paper_gmiou:.2f}" if m.paper_gmiou else "–") for m in methods]
    rows.append(("floor: nothing graspable", floor_scores(sets["test"]), "–"))
    lines += scores_table(rows, extra_header="paper's gmIoU (their data, not ours)")
    lines += [
        "",
        "The paper's figures are its own, on its unpublished data set; they are beside ours for orientation, not comparison.",
        "",
        "## Robustness: Table 1 on each perturbed test split",
        "",
        "Built by `graspseg-dataset` from the same test objects: Gaussian noise (σ 0.01, 0.02 of the unit sphere), "
        "uneven density, a partial (one-sided) view, and an arbitrary SO(3) pose (the service expects z-up clouds, so "
        "this one is out of its stated scope and shown for completeness).",
    ]
    for name in sets:
        if name in ("test", REALDATA):
            continue
        lines += ["", f"### {name}", ""]
        rows = [(m.label, results[m.key][name], "") for m in methods] + [("floor: nothing graspable", floor_scores(sets[name]), "")]
        lines += scores_table(rows)
    lines += ["", "## Real objects", ""]
    if REALDATA in sets:
        lines += [
            f"{len(sets[REALDATA])} real objects from `../shared/realdata` (research-only, read in place, never copied): "
            f"voxel grids of mugs and knives with grasp labels, grid axis {UP_AXIS} taken as up, resampled to 2,048 points "
            "and scored on those points. Classes absent from the real set show –.",
            "",
        ]
        rows = [(m.label, results[m.key][REALDATA], "") for m in methods] + [("floor: nothing graspable", floor_scores(sets[REALDATA]), "")]
        lines += scores_table(rows)
    else:
        lines.append("Skipped: `../shared/realdata` does not exist (the real objects are not part of the repository).")
    lines += ["", "## Statistics", ""]
    lines += statistics_section(methods, control, {m.key: results[m.key]["test"] for m in methods})
    lines += ["", "## Figures", ""]
    lines += [f"![{p.stem}](figures/{p.name})" for p in box]
    lines += [
        "",
        f"Prediction of the control ({ctrl_label}) beside ground truth, graspable red and non-graspable yellow "
        "(the class table's colours), on the first test objects of each class (the paper's Fig. 4) and on the same "
        "objects with noise σ 0.02 (Fig. 5):",
        "",
    ]
    lines += [f"![{p.stem}](figures/{p.name})" for p in visual]
    out_dir.mkdir(parents=True, exist_ok=True)
    report = out_dir / "benchmark.md"
    report.write_text("\n".join(lines) + "\n")
    print(f"wrote {report} in {total:.0f} s")
    return report


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Evaluate every committed model and write reports/benchmark.md with figures.")
    parser.add_argument("--config", type=Path, default=Path("configs/report_benchmark.toml"))
    parser.add_argument("--data", type=Path, default=Path("data"))
    parser.add_argument("--out", type=Path, default=Path("reports"))
    parser.add_argument("--realdata", type=Path, default=DEFAULT_ROOT, help="folder of the real objects (skipped when absent)")
    parser.add_argument("--per-class", type=int, default=None, help="only the first N objects per class (quick runs)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--no-cache", action="store_true", help="evaluate every model again instead of reusing scores by sha256")
    args = parser.parse_args(argv)
    keep_freed_memory(True)
    torch.set_num_threads(args.threads)
    run_report(args.config, args.data, args.out, args.realdata, args.per_class, use_cache=not args.no_cache)


if __name__ == "__main__":
    main()
