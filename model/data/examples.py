"""Write the small sample files in ``examples/`` that the README's curl lines and tests use.

    graspseg-examples [--out examples]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from model.data.generate import sample_shape
from model.io.pointcloud import write_npy, write_ply

EXAMPLE_SEED = 7


def write_examples(out: Path) -> list[Path]:
    """A mug PLY with labels, a knife NPY without, and the knife's labels as text, in metres."""
    out.mkdir(parents=True, exist_ok=True)
    mug = sample_shape(4, EXAMPLE_SEED)
    knife = sample_shape(3, EXAMPLE_SEED)
    files = {
        "mug.ply": write_ply(mug.points * mug.scale + mug.centre, mug.labels),
        "knife.npy": write_npy(knife.points * knife.scale + knife.centre),
        "knife_labels.txt": ("\n".join(str(int(v)) for v in knife.labels) + "\n").encode(),
    }
    paths = []
    for name, data in files.items():
        (out / name).write_bytes(data)
        paths.append(out / name)
    return paths


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Write the sample point clouds.")
    parser.add_argument("--out", type=Path, default=Path("examples"))
    args = parser.parse_args(argv)
    for path in write_examples(args.out):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
