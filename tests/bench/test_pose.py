"""bench/pose.py is a script, not a package module, so nothing else calls it: this keeps it from
breaking unseen when the evaluation functions it uses change (it did once)."""

import torch

from model.data.dataset import build_dataset, load_split
from model.network.dgcnn import DGCNNPartSeg
from tests.bench import load_bench


def test_every_up_candidate_of_every_shape_is_scored(tmp_path):
    pose = load_bench("pose")
    build_dataset(tmp_path, seed=0, per_class=7, variants=False)
    split = load_split(tmp_path / "val.npz")
    torch.manual_seed(0)
    card = {"k": 20, "neighbourhood": {"method": "mesh"}}
    ious, probs = pose.per_candidate(DGCNNPartSeg().eval(), card, split, "val", tmp_path / "cache")
    assert ious.shape == (len(split), 6) and probs.shape == (len(split), 6, split.points.shape[1])
    assert ((ious >= 0) & (ious <= 1)).all() and ((probs >= 0) & (probs <= 1)).all()
