"""``graspseg-segment``: label point-cloud files offline, through the service's own path.

For batches that need no server (a folder of scans, re-labelling after a model update, a
Kubernetes Indexed Job where each pod takes one shard of a file list: ``deploy/k8s/batch``),
each file goes through ``model.pipeline.segment_upload``, the function ``/segment`` calls, so
the labels are the ones the service would answer. One JSON per input, shaped like ``/segment``'s
answer, and one summary per shard; a bad file is reported and skipped, and the exit status is 1
when any file failed.

    graspseg-segment scans/ --class mug --out labels/ --workers 2
    graspseg-segment --list files.txt --shard-index 3 --shard-count 8 --out labels/ --resume

A folder stands for the files in it (and below it) that /segment reads, by extension, sorted.
A list has one file per line, optionally followed by its class (``scan_017.pcd mug``); lines
starting with ``#`` are skipped. ``--shard-index`` defaults to ``$JOB_COMPLETION_INDEX``, the
index Kubernetes gives each pod of an Indexed Job. ``--resume`` skips files whose answer is
already written (an interrupted run picks up where it stopped); ``--workers`` runs that many
processes, each with its own copy of the network and one torch thread. Besides the summary, a
``summary_<shard>.jsonl`` holds one line per file: its status, output and graspable share or error.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import asdict, dataclass
from multiprocessing import Pool
from pathlib import Path

import torch
from tqdm import tqdm

from model.classes import UnknownClassError, resolve_class
from model.inference import ORIENTATIONS, Segmenter
from model.io.errors import PointCloudError
from model.pipeline import segment_upload
from model.weights import DEFAULT_WEIGHTS

EXTENSIONS = (".ply", ".pcd", ".npy", ".npz", ".txt", ".xyz", ".csv", ".obj", ".stl", ".off", ".glb")


@dataclass(frozen=True)
class Job:
    """One file to label and its class name."""

    path: Path
    class_name: str


class JobListError(ValueError):
    """A file list that cannot be read: says which line and how to fix it."""


def read_jobs(files: list[Path], list_file: Path | None, default_class: str | None) -> list[Job]:
    """Positional files and the list's lines, in order; every one must end up with a class."""
    entries: list[tuple[str, str | None, str]] = []
    for f in files:
        if f.is_dir():
            found = sorted(p for p in f.rglob("*") if p.is_file() and p.suffix.lower() in EXTENSIONS)
            entries += [(str(p), None, f"folder {f}") for p in found]
        else:
            entries.append((str(f), None, f"argument {f}"))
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
        "grasp_regions": [asdict(region) for region in result.regions],
        "iou": None
        if result.iou is None
        else {"graspable": result.iou.graspable, "non_graspable": result.iou.non_graspable, "mean": result.iou.mean},
        "orientation": orientation,
        "views": seg.views,
        "fills": seg.fills,
        "neighbourhood": seg.neighbourhood,
        "model": {"name": segmenter.card.name, "version": segmenter.card.version, "sha256": segmenter.card.sha256},
        "timings_ms": {k: round(v, 2) for k, v in result.timings_ms.items()},
    }


def output_name(job: Job, index: int) -> str:
    """``<position>_<stem>.json``: two inputs with the same name never overwrite each other."""
    return f"{index:06d}_{job.path.stem}.json"


_WORKER: dict = {}


def _start_worker(weights: Path, threads: int) -> None:
    torch.set_num_threads(threads)
    _WORKER["segmenter"] = Segmenter.from_file(weights)


def _run(task: tuple[Job, Path, str, int, int]) -> dict:
    """One file in a worker: its answer written, and its line of the JSONL summary."""
    job, out, orientation, views, max_points = task
    try:
        answer = label_file(_WORKER["segmenter"], job, orientation, views, max_points)
    except (PointCloudError, OSError) as exc:
        return {"file": str(job.path), "status": "failed", "error": str(exc)}
    out.write_text(json.dumps(answer))
    return {"file": str(job.path), "status": "labelled", "output": out.name, "graspable_fraction": answer["graspable_fraction"]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Label point-cloud and mesh files offline with the shipped model, as /segment would.")
    parser.add_argument("files", nargs="*", type=Path, help="files or folders to label (any format /segment reads)")
    parser.add_argument("--list", type=Path, help="a file of 'PATH [CLASS]' lines")
    parser.add_argument("--class", dest="class_name", help="class of every file that names none (id or name)")
    parser.add_argument("--out", type=Path, required=True, help="folder for one JSON per file and the shard's summaries")
    parser.add_argument("--weights", type=Path, default=Path(os.environ.get("GRASPSEG_WEIGHTS", DEFAULT_WEIGHTS)))
    parser.add_argument("--orientation", choices=ORIENTATIONS, default="up")
    parser.add_argument("--views", type=int, default=1)
    parser.add_argument("--max-points", type=int, default=500_000)
    parser.add_argument("--shard-index", type=int, default=int(os.environ.get("JOB_COMPLETION_INDEX", "0")))
    parser.add_argument("--shard-count", type=int, default=1)
    parser.add_argument("--workers", type=int, default=1, help="processes, one torch thread each (1: this process, 2 threads)")
    parser.add_argument("--resume", action="store_true", help="skip files whose answer is already in --out")
    args = parser.parse_args(argv)
    try:
        jobs = read_jobs(args.files, args.list, args.class_name)
        positions = {id(job): i for i, job in enumerate(jobs)}
        mine = shard(jobs, args.shard_index, args.shard_count)
    except (JobListError, OSError) as exc:
        parser.error(str(exc))
    args.out.mkdir(parents=True, exist_ok=True)
    outputs = {id(job): args.out / output_name(job, positions[id(job)]) for job in mine}
    lines = [
        {"file": str(j.path), "status": "skipped", "output": outputs[id(j)].name} for j in mine if args.resume and outputs[id(j)].exists()
    ]
    todo = [j for j in mine if not (args.resume and outputs[id(j)].exists())]
    tasks = [(job, outputs[id(job)], args.orientation, args.views, args.max_points) for job in todo]
    progress = {"total": len(tasks), "unit": "file", "desc": f"shard {args.shard_index}"}
    if args.workers > 1:
        with Pool(args.workers, initializer=_start_worker, initargs=(args.weights, 1)) as pool:
            lines += list(tqdm(pool.imap(_run, tasks), **progress))
    else:
        _start_worker(args.weights, 2)
        lines += [_run(task) for task in tqdm(tasks, **progress)]
    failed = {line["file"]: line["error"] for line in lines if line["status"] == "failed"}
    for path, error in failed.items():
        print(f"{path}: {error}", file=sys.stderr)
    (args.out / f"summary_{args.shard_index:04d}.jsonl").write_text("".join(json.dumps(line) + "\n" for line in lines))
    summary = {
        "shard": args.shard_index,
        "shards": args.shard_count,
        "files": len(mine),
        "labelled": sum(line["status"] == "labelled" for line in lines),
        "skipped": sum(line["status"] == "skipped" for line in lines),
        "failed": failed,
    }
    (args.out / f"summary_{args.shard_index:04d}.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
