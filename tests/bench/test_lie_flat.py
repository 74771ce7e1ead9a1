"""bench/lie_flat.py is a script that nothing else calls: this keeps its class choice and its
scoring from breaking unseen."""

import itertools

import numpy as np

from model.evaluation.protocols import LabelledObject
from model.geometry.pose import LieFlatRule
from model.inference import Segmenter
from tests.bench import load_bench


def test_the_classes_tried_are_those_whose_training_clouds_rest_on_their_flat_side():
    bench = load_bench("lie_flat")
    counts = {"knife": [133, 7, 0], "scissors": [140, 0, 0], "eyeglasses": [106, 34, 0], "bottle": [0, 0, 140]}
    assert bench.flat_classes({"pose": {"up_rank_counts": counts}}) == ["knife", "scissors"]
    assert bench.flat_classes({}) == []  # no pose prior: no class known to lie flat


def test_scores_with_serves_the_rule_it_is_given_and_none_after(random_weights):
    bench = load_bench("lie_flat")
    segmenter = Segmenter.from_file(random_weights)
    rng = np.random.default_rng(0)
    points = rng.normal(size=(600, 3)) * [0.1, 0.005, 0.02]  # a knife on its edge
    labels = (points[:, 0] < -0.05).astype(np.uint8)
    objects = [LabelledObject(3, points, labels, points, labels)]
    rule = LieFlatRule(frozenset({"knife"}))
    with_rule = bench.scores_with(segmenter, objects, rule)
    assert segmenter.up_prior.lie_flat == rule and set(with_rule) == {"tabletop", "single_view", "sparse", "voxel", "any_pose"}
    assert all(0 <= r.scores.per_class["knife"] <= 100 for r in with_rule.values())
    bench.scores_with(segmenter, objects, None)
    assert segmenter.up_prior.lie_flat is None


def test_every_setting_of_the_grid_builds_a_valid_rule():
    bench = load_bench("lie_flat")
    for tilt, ratio in itertools.product(bench.MIN_TILT_DEG, bench.MAX_RATIO):
        rule = LieFlatRule(frozenset({"knife"}), tilt, ratio)
        assert (rule.min_tilt_deg, rule.max_ratio) == (tilt, ratio)
