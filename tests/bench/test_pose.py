"""bench/pose.py is a script, not a package module, so nothing else calls it: this keeps it from
breaking unseen when the evaluation functions it uses change (it did once)."""

import numpy as np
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


def test_a_class_keeps_the_one_weight_unless_its_own_beats_it_by_the_margin():
    pose = load_bench("pose")
    from model.geometry.pose import UpPrior

    n, objects = 50, 4
    class_ids = np.array([3, 3, 4, 4])  # two knives, two mugs
    probs = np.full((objects, 6, n), 0.6)  # every candidate calls 60 % of the points graspable
    probs[:, :, int(0.6 * n) :] = 0.4
    probs[:, 2:, : int(0.6 * n)], probs[:, 2:, int(0.6 * n) :] = 0.999, 0.001  # the other axes, far surer
    ious = np.full((objects, 6), 0.9)
    ious[:2, 2:] = 0.5  # for the knives those surer axes are wrong; for the mugs every axis is as good
    prior = UpPrior(np.tile([10, 0, 0], (6, 1)), np.tile([0.1, 0.9], (6, 1)), 300.0)
    table, chosen = pose.per_class_weights(ious, probs, class_ids, prior)
    assert table["knife"][0.0] == 90.0 and table["knife"][300.0] == 50.0
    assert chosen == {"knife": 0.0, "mug": 300.0}


def test_the_body_axis_runs_score_each_object_with_and_without_it(tmp_path):
    """Each object once with the principal axes and once per neighbour count with the body axis,
    its ratio beside it, so the section can pick between the runs at any largest ratio."""
    pose = load_bench("pose")
    from model.evaluation.protocols import synthetic_objects
    from model.weights import DEFAULT_WEIGHTS, load_torchscript

    build_dataset(tmp_path, seed=0, per_class=7, variants=False)
    mugs = [o for o in synthetic_objects(load_split(tmp_path / "val.npz")) if o.class_id == 4][:2]
    network, card = load_torchscript(DEFAULT_WEIGHTS)
    runs = pose.body_axis_runs(network, card, mugs, "mug")
    assert set(runs) == {None, *pose.BODY_NEIGHBOURS}
    assert np.isnan(runs[None][1]).all() and runs[None][0].shape == (len(mugs),)
    for k in pose.BODY_NEIGHBOURS:
        ious, ratios = runs[k]
        assert ((ious >= 0) & (ious <= 100)).all() and ((ratios > 0) & (ratios <= 1)).all()


def test_the_slack_table_shows_a_candidate_just_outside_the_range_taken_once_it_is_widened():
    pose = load_bench("pose")
    from model.geometry.pose import UpPrior

    n = 100
    probs = np.full((1, 6, n), 0.02)  # five candidates: "nothing graspable", and sure of it
    probs[0, 3, :6] = 0.7  # the right one: 6 % graspable, under the range's least share of 6.8 %
    ious = np.full((1, 6), 0.5)
    ious[0, 3] = 0.95
    results = {"validation, SO(3)": (ious, probs, np.array([2]))}
    prior = UpPrior(np.zeros((6, 3), dtype=np.int64), np.tile([0.068, 0.45], (6, 1)), 300.0)
    lines = pose.slack_section(results, prior, None, {}, [], ["headphones"])
    row = next(line for line in lines if "| headphones |" in line).split(" | ")
    assert row[2:4] == ["50.00", "50.00"] and row[4] == "95.00"  # slack 0 and 0.1 pass it over, 0.2 takes it
    assert lines[0] == "## The share rule's slack" and lines[-1].startswith("| test, SO(3) (read only) | gmIoU |")
