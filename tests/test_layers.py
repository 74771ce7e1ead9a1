"""The layers of the architecture, held by reading every module's imports.

``app`` (HTTP) sits over ``model``; ``model`` never imports ``app``; ``client`` stands alone
(httpx only), so robot software can install it without torch. Inside ``model`` the serving
code (io, geometry, network, inference and what it needs) never imports training, evaluation or
data generation, so the service's image can leave those out; evaluation never imports training,
so the two can change apart.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SERVING = [
    "model/io",
    "model/geometry",
    "model/network",
    "model/inference.py",
    "model/card.py",
    "model/weights.py",
    "model/pipeline.py",
    "model/batching.py",
    "model/classes.py",
    "model/metrics.py",
    "model/allocator.py",
    "model/segment_files.py",
]


def imports(path: Path) -> set[str]:
    """Every module a file imports, at any depth (function-level imports included)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


def files(*roots: str) -> list[Path]:
    out = []
    for root in roots:
        path = ROOT / root
        out += [path] if path.is_file() else sorted(path.rglob("*.py"))
    return out


def offending(paths: list[Path], banned: tuple[str, ...]) -> list[str]:
    """``file imports module`` for every import of a banned package (or of its submodules)."""
    return [
        f"{p.name} imports {name}"
        for p in paths
        for name in sorted(imports(p))
        if any(name == b or name.startswith(b + ".") for b in banned)
    ]


def test_model_never_imports_app():
    assert offending(files("model"), ("app",)) == []


def test_serving_code_never_imports_training_evaluation_or_data_generation():
    assert offending(files(*SERVING), ("model.training", "model.evaluation", "model.data")) == []


def test_the_client_needs_neither_the_model_nor_the_server():
    assert offending(files("client"), ("model", "app", "torch", "numpy")) == []


def test_evaluation_never_imports_training():
    assert offending(files("model/evaluation"), ("model.training",)) == []


@pytest.mark.parametrize("banned", ["model.training", "app"])
def test_the_check_sees_a_banned_import(tmp_path, banned):
    """The contract would notice a breach: a file with a function-level import is caught."""
    bad = tmp_path / "bad.py"
    bad.write_text(f"def f():\n    import {banned}.x\n")
    assert offending([bad], (banned,)) == [f"bad.py imports {banned}.x"]
