"""Shared fixtures: a random-weight exported network and a TestClient serving it."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import torch
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from model.export import export
from model.network.dgcnn import DGCNNPartSeg

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def _load_soak():
    """``bench/soak.py`` is a script, not a package; its server helpers serve the process tests too."""
    spec = importlib.util.spec_from_file_location("soak", ROOT / "bench" / "soak.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


soak = _load_soak()


@pytest.fixture(scope="session")
def random_weights(tmp_path_factory) -> Path:
    """TorchScript + card of an untrained network: the service's tests must not need training."""
    torch.manual_seed(0)
    model = DGCNNPartSeg().eval()
    out = tmp_path_factory.mktemp("weights") / "random.pt"
    export(model, out, {"neighbourhood": {"method": "mesh", "alpha": 2.0}, "metrics": None})
    return out


@pytest.fixture(scope="session")
def settings(random_weights: Path) -> Settings:
    return Settings(weights=random_weights, torch_threads=2, max_upload_bytes=8 * 1024 * 1024, max_points=500_000)


@pytest.fixture(scope="session")
def client(settings: Settings):
    with TestClient(create_app(settings)) as c:
        yield c


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)
