"""bench/cap_step.py is a script that nothing else calls: this keeps its choice and its scoring
from breaking unseen."""

import numpy as np

from model.evaluation.protocols import LabelledObject
from model.geometry.cap_step import CapStep
from model.inference import Segmenter
from tests.bench import load_bench


def test_the_setting_with_the_largest_gain_over_the_classes_that_gain_is_suggested():
    bench = load_bench("cap_step")
    base = {"bottle": 92.0, "mug": 94.0, "knife": 90.0}
    grid = {
        (0.06, 0.02): {"bottle": 94.0, "mug": 94.1, "knife": 90.3},  # knife gains the margin: 2.3 in all
        (0.12, 0.04): {"bottle": 95.0, "mug": 60.0, "knife": 90.1},  # a mug's loss does not count against it
    }
    assert bench.suggested(base, grid) == ((0.12, 0.04), ["bottle"])
    flat = {key: dict(base) for key in grid}
    assert bench.suggested(base, flat)[1] == []


def test_scores_with_serves_the_rule_it_is_given_and_none_after(random_weights):
    bench = load_bench("cap_step")
    segmenter = Segmenter.from_file(random_weights)
    rng = np.random.default_rng(0)
    points = rng.normal(size=(600, 3)) * [0.03, 0.03, 0.1]
    labels = (points[:, 2] > 0.1).astype(np.uint8)
    objects = [LabelledObject(0, points, labels, points, labels)]
    with_rule = bench.scores_with(segmenter, objects, CapStep(("bottle",)))
    assert segmenter.cap_step == CapStep(("bottle",)) and set(with_rule) == {"tabletop", "single_view", "sparse", "voxel", "any_pose"}
    assert all(0 <= r.scores.per_class["bottle"] <= 100 for r in with_rule.values())
    bench.scores_with(segmenter, objects, None)
    assert segmenter.cap_step is None
