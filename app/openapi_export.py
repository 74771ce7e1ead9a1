"""Write the served OpenAPI spec to ``openapi/openapi.json`` (a test keeps the two in sync).

graspseg-openapi [--out openapi/openapi.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from app.main import create_app

DEFAULT_OUT = Path(__file__).resolve().parent.parent / "openapi" / "openapi.json"


def spec_text() -> str:
    return json.dumps(create_app().openapi(), indent=2, sort_keys=True) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Write the OpenAPI spec of the service.")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(spec_text())
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
