"""Loading exported weights: the card beside the file, and a sha256 that must match it.

A robot acting on labels from a swapped or corrupted file is worse than no service, so the
loader refuses any file whose digest differs from the one its card records.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from pathlib import Path

import torch

import model.network.topk  # noqa: F401  (the operator the exported network calls: load it first)

DEFAULT_WEIGHTS = Path(__file__).resolve().parent.parent / "weights" / "graspseg_dgcnn.pt"


class WeightsError(RuntimeError):
    """The weights file or its card is missing, unreadable or does not match."""


def sha256_of(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def card_path(weights: Path) -> Path:
    return weights.with_suffix(".json")


def load_card(weights: Path) -> dict:
    path = card_path(weights)
    if not path.exists():
        raise WeightsError(f"no model card at {path}: export the weights with graspseg-export, which writes both")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise WeightsError(f"model card {path} is not valid JSON: {exc}") from None


def load_torchscript(weights: Path) -> tuple[torch.jit.ScriptModule, dict]:
    """The verified TorchScript module (in eval mode) and its card."""
    weights = Path(weights)
    if not weights.exists():
        raise WeightsError(f"weights file {weights} does not exist: set GRASPSEG_WEIGHTS to an exported .pt file")
    card = load_card(weights)
    actual = sha256_of(weights)
    if actual != card.get("sha256"):
        raise WeightsError(
            f"weights file {weights} has sha256 {actual} but its card says {card.get('sha256')}: "
            "the file was changed or replaced; re-export it or restore the shipped one"
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        module = torch.jit.load(str(weights), map_location="cpu")
    module.eval()
    return module, card
