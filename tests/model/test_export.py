import json
import warnings

import pytest
import torch

from model.export import example_inputs
from model.network.dgcnn import DGCNNPartSeg
from model.weights import WeightsError, load_torchscript


def test_exports_match_eager_and_card_is_complete(random_weights):
    scripted, card = load_torchscript(random_weights)
    torch.manual_seed(0)
    eager = DGCNNPartSeg().eval()  # same seed as the fixture, so the same weights
    inputs = example_inputs(2048, 20, seed=5)
    with torch.inference_mode():
        ref = eager(*inputs)
        assert (scripted(*inputs) - ref).abs().max() < 1e-5
        program = torch.export.load(str(random_weights.with_suffix(".pt2")))
        assert (program.module()(*inputs) - ref).abs().max() < 1e-5
    for key in ("classes", "points", "k", "neighbourhood", "torch_version", "sha256", "pt2_sha256"):
        assert key in card
    assert card["points"] == 2048 and card["k"] == 20 and len(card["classes"]) == 6


def test_loading_prints_no_deprecation_warnings(random_weights):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_torchscript(random_weights)
    assert not [w for w in caught if "jit" in str(w.message).lower() or "torchscript" in str(w.message).lower()]


def test_tampered_file_is_refused(random_weights, tmp_path):
    bad = tmp_path / "bad.pt"
    data = bytearray(random_weights.read_bytes())
    data[len(data) // 2] ^= 0xFF
    bad.write_bytes(bytes(data))
    bad.with_suffix(".json").write_text(random_weights.with_suffix(".json").read_text())
    with pytest.raises(WeightsError, match="sha256"):
        load_torchscript(bad)
    with pytest.raises(WeightsError, match="does not exist"):
        load_torchscript(tmp_path / "missing.pt")
    (tmp_path / "nocard.pt").write_bytes(random_weights.read_bytes())
    with pytest.raises(WeightsError, match="card"):
        load_torchscript(tmp_path / "nocard.pt")
    card = json.loads(random_weights.with_suffix(".json").read_text())
    assert len(card["sha256"]) == 64
