"""``graspseg-client``: segment a file with a running service from the command line.

    graspseg-client segment examples/mug.ply --class mug
    graspseg-client segment scan.pcd --class knife --out scan_segmented.ply --json
    graspseg-client classes

``--url`` (default ``$GRASPSEG_URL`` or http://127.0.0.1:8000) and ``--api-key`` (default
``$GRASPSEG_API_KEY``). Exit status 0 on success, 1 when the service answered with an error
(printed as its status, code and detail), 2 for wrong arguments.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from client.api import DEFAULT_URL, GraspsegClient, GraspsegError


def summary(name: str, answer: dict) -> str:
    """One line a person reads: how much is graspable, in how many regions, how well, how fast."""
    n, share = answer["num_points"], answer["graspable_fraction"]
    parts = [f"{name}: {round(share * n)} of {n} points graspable ({100 * share:.1f} %)"]
    regions = answer.get("grasp_regions", [])
    parts.append(f"{len(regions)} grasp region{'s' if len(regions) != 1 else ''}")
    if answer.get("iou"):
        parts.append(f"IoU {100 * answer['iou']['mean']:.2f} %")
    parts.append(f"{answer['timings_ms']['total']:.0f} ms")
    line = ", ".join(parts)
    for warning in answer.get("warnings", []):
        line += f"\nwarning: {warning}"
    return line


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="graspseg-client", description=__doc__.splitlines()[0])
    parser.add_argument("--url", default=os.environ.get("GRASPSEG_URL", DEFAULT_URL))
    parser.add_argument("--api-key", default=os.environ.get("GRASPSEG_API_KEY"))
    parser.add_argument("--retries", type=int, default=3, help="retries on 503 or a refused connection")
    commands = parser.add_subparsers(dest="command", required=True)
    seg = commands.add_parser("segment", help="segment one file")
    seg.add_argument("file", type=Path)
    seg.add_argument("--class", dest="class_id", required=True, help="class id 0..5 or name")
    seg.add_argument("--labels", type=Path, help="ground truth, for the IoU")
    seg.add_argument("--orientation", choices=("up", "any"), default="up")
    seg.add_argument("--views", type=int)
    seg.add_argument("--out", type=Path, help="write the answer as a coloured PLY here")
    seg.add_argument("--json", action="store_true", help="print the whole JSON answer")
    commands.add_parser("classes", help="the class table")
    args = parser.parse_args(argv)
    try:
        with GraspsegClient(args.url, args.api_key, retries=args.retries) as client:
            if args.command == "classes":
                print(json.dumps(client.classes(), indent=2))
                return 0
            if not args.file.is_file():
                parser.error(f"{args.file} is not a file")
            answer = client.segment(args.file, args.class_id, args.labels, args.orientation, args.views)
            print(json.dumps(answer) if args.json else summary(args.file.name, answer))
            if args.out is not None:
                args.out.write_bytes(client.segment_ply(args.file, args.class_id, args.orientation, args.views))
                print(f"wrote {args.out}", file=sys.stderr)
    except GraspsegError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
