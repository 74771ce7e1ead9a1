"""``graspseg-segment``: label point-cloud files offline, through the service's own path.

For batches that need no server (a folder of scans, re-labelling after a model update, a
Kubernetes Indexed Job where each pod takes one shard of a file list: ``deploy/k8s/batch``),
each file goes through ``model.pipeline.segment_upload``, the function ``/segment`` calls, so
the labels are the ones the service would answer. One JSON per input, shaped like ``/segment``'s
answer, and one summary per shard; a bad file is reported and skipped, and the exit status is 1
when any file failed.

    graspseg-segment --class mug scans/*.ply --out labels/
    graspseg-segment --list files.txt --shard-index 3 --shard-count 8 --out labels/

A list has one file per line, optionally followed by its class (``scan_017.pcd mug``); lines
starting with ``#`` are skipped. ``--shard-index`` defaults to ``$JOB_COMPLETION_INDEX``, the
index Kubernetes gives each pod of an Indexed Job.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from model.classes import UnknownClassError, resolve_class
from model.inference import ORIENTATIONS, Segmenter
from model.io.errors import PointCloudError
from model.pipeline import segment_upload
from model.weights import DEFAULT_WEIGHTS


@dataclass(frozen=True)
class Job:
    """One file to label and its class name."""

    path: Path
    class_name: str


class JobListError(ValueError):
    """A file list that cannot be read: says which line and how to fix it."""


def read_jobs(files: list[Path], list_file: Path | None, default_class: str | None) -> list[Job]:
    """Positional files and the list's lines, in order; every one must end up with a class."""
    entries: list[tuple[str, str | None, str]] = [(str(f), None, f"argument {f}") for f in files]
    if list_file is not None:
        for number, line in enumerate(list_file.read_text().splitlines(), 1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            parts = line.split()
            if len(parts) > 2:
                raise JobListError(f"{list_file}:{number}: expected 'PATH [CLASS]', got {line!r}; paths with spaces are not supported")
            entries.append((parts[0], parts[1] if len(parts) == 2 else None, f"{list_file}:{number}"))
    jobs = []
    for path, name, where in entries:
        name = name or default_class
        if name is None:
            raise JobListError(f"{where}: no class for {path}: add it after the path or pass --class")
        try:
            jobs.append(Job(Path(path), resolve_class(name).name))
        except UnknownClassError as exc:
            raise JobListError(f"{where}: {exc}") from None
    return jobs


def shard(jobs: list[Job], index: int, count: int) -> list[Job]:
    """Every ``count``-th job from ``index``: shards of a sorted list are balanced and disjoint."""
    if count < 1 or not 0 <= index < count:
        raise JobListError(f"shard index {index} is not in 0..{count - 1}: set --shard-index below --shard-count")
    return jobs[index::count]


def label_file(segmenter: Segmenter, job: Job, orientation: str, views: int, max_points: int) -> dict:
    """One file's answer, shaped like ``/segment``'s JSON (labels, probabilities, IoU when labelled)."""
    result = segment_upload(
        segmenter,
        resolve_class(job.class_name),
        job.path.read_bytes(),
        job.path.name,
        max_points=max_points,
        orientation=orientation,
        views=views,
    )
    seg = result.segmentation
    return {
        "file": str(job.path),
        "class_name": job.class_name,
        "num_points": int(len(seg.labels)),
        "labels": seg.labels.astype(int).tolist(),
        "graspable_probability": [round(float(p), 4) for p in seg.probability],
        "graspable_fraction": float(seg.labels.mean()),
        "iou": None
        if result.iou is None
        else {"graspable": result.iou.graspable, "non_graspable": result.iou.non_graspable, "mean": result.iou.mean},
        "orientation": orientation,
        "views": seg.views,
        "neighbourhood": seg.neighbourhood,
        "model": {"name": segmenter.card.name, "version": segmenter.card.version, "sha256": segmenter.card.sha256},
        "timings_ms": {k: round(v, 2) for k, v in result.timings_ms.items()},
    }


def output_name(job: Job, index: int) -> str:
    """``<position>_<stem>.json``: two inputs with the same name never overwrite each other."""
    return f"{index:06d}_{job.path.stem}.json"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Label point-cloud files offline with the shipped model, as /segment would.")
    parser.add_argument("files", nargs="*", type=Path, help="files to label (any format /segment reads)")
    parser.add_argument("--list", type=Path, help="a file of 'PATH [CLASS]' lines")
    parser.add_argument("--class", dest="class_name", help="class of every file that names none (id or name)")
    parser.add_argument("--out", type=Path, required=True, help="folder for one JSON per file and the shard's summary")
    parser.add_argument("--weights", type=Path, default=Path(os.environ.get("GRASPSEG_WEIGHTS", DEFAULT_WEIGHTS)))
    parser.add_argument("--orientation", choices=ORIENTATIONS, default="up")
    parser.add_argument("--views", type=int, default=1)
    parser.add_argument("--max-points", type=int, default=500_000)
    parser.add_argument("--shard-index", type=int, default=int(os.environ.get("JOB_COMPLETION_INDEX", "0")))
    parser.add_argument("--shard-count", type=int, default=1)
    args = parser.parse_args(argv)
    try:
        jobs = read_jobs(args.files, args.list, args.class_name)
        positions = {id(job): i for i, job in enumerate(jobs)}
        mine = shard(jobs, args.shard_index, args.shard_count)
    except (JobListError, OSError) as exc:
        parser.error(str(exc))
    segmenter = Segmenter.from_file(args.weights)
    args.out.mkdir(parents=True, exist_ok=True)
    failed: dict[str, str] = {}
    for job in mine:
        try:
            answer = label_file(segmenter, job, args.orientation, args.views, args.max_points)
        except (PointCloudError, OSError) as exc:
            failed[str(job.path)] = str(exc)
            print(f"{job.path}: {exc}", file=sys.stderr)
            continue
        (args.out / output_name(job, positions[id(job)])).write_text(json.dumps(answer))
    summary = {
        "shard": args.shard_index,
        "shards": args.shard_count,
        "files": len(mine),
        "labelled": len(mine) - len(failed),
        "failed": failed,
    }
    (args.out / f"summary_{args.shard_index:04d}.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
