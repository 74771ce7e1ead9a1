"""bench/end_rules.py is a script that nothing else calls: this keeps its choice and its scoring
from breaking unseen."""

import itertools

import numpy as np

from model.data.protocols import PROTOCOLS
from model.evaluation.protocols import LabelledObject, ProtocolScores
from model.geometry.end_check import EndCheck
from model.geometry.guard_step import GuardStep
from model.geometry.width_step import WidthStep
from model.inference import Segmenter
from model.metrics import SegmentationScores
from tests.bench import load_bench


def test_the_setting_with_the_largest_gain_over_the_classes_that_take_it_is_suggested():
    bench = load_bench("end_rules")
    gains = {
        (0.25, 0.1): {"knife": [0.1, 1.0]},  # validation +0.1, real +1.0
        (0.5, 0.1): {"knife": [0.0, 2.0]},
        (1.0, 0.1): {"knife": [-0.1, 4.0]},  # the largest sum, but validation loses
    }
    assert bench.suggested(gains) == ((0.5, 0.1), ["knife"])
    assert bench.suggested({(0.5, 0.1): {"knife": [0.1]}})[1] == []  # validation alone, under the margin
    assert bench.suggested({(0.5, 0.1): {"knife": [0.3]}})[1] == ["knife"]  # no real objects: validation decides


def test_scores_with_serves_the_rule_it_is_given_and_none_after(random_weights):
    bench = load_bench("end_rules")
    segmenter = Segmenter.from_file(random_weights)
    rng = np.random.default_rng(0)
    points = rng.normal(size=(600, 3)) * [0.1, 0.02, 0.005]
    labels = (points[:, 0] < -0.05).astype(np.uint8)
    objects = [LabelledObject(3, points, labels, points, labels)]
    for rule in (EndCheck(("knife",)), WidthStep(("knife",)), GuardStep(("knife",))):
        with_rule = bench.scores_with(segmenter, objects, rule, rule.CARD_KEY)
        assert getattr(segmenter, rule.CARD_KEY) == rule and set(with_rule) == {"tabletop", "single_view", "sparse", "voxel", "any_pose"}
        assert all(0 <= r.scores.per_class["knife"] <= 100 for r in with_rule.values())
        bench.scores_with(segmenter, objects, None, rule.CARD_KEY)
        assert getattr(segmenter, rule.CARD_KEY) is None


def test_every_grid_names_its_rules_settings():
    bench = load_bench("end_rules")
    for name, grid in bench.GRIDS.items():
        assert grid.rule.CARD_KEY == name
        for value in itertools.product(*grid.values):  # each setting builds a valid rule
            rule = grid.rule(("knife",), *value)
            assert tuple(getattr(rule, field) for field in grid.settings) == value


def _scores(per_class: dict[str, float]) -> dict[str, ProtocolScores]:
    """Every protocol scoring each class ``per_class`` (mIoU), every end right."""
    scores = SegmentationScores(dict(per_class), float(np.mean(list(per_class.values()))), np.zeros(0), np.zeros(0))
    return {p: ProtocolScores(scores, {n: 100.0 for n in per_class}) for p in PROTOCOLS}


def test_a_sweep_tables_each_setting_against_the_rule_left_out_and_suggests_from_both_sets():
    bench = load_bench("end_rules")
    base = {"validation": _scores({"knife": 90.0, "scissors": 92.0}), "real": _scores({"knife": 70.0})}
    grid = {
        (0.5,): {"validation": _scores({"knife": 90.0, "scissors": 91.0}), "real": _scores({"knife": 72.0})},
        (1.0,): {"validation": _scores({"knife": 89.0, "scissors": 93.0}), "real": _scores({"knife": 75.0})},
    }
    sweep = bench.Sweep(["knife", "scissors"], base, grid)
    assert sweep.present("real") == ["knife"] and sweep.columns == [("validation", "knife"), ("validation", "scissors"), ("real", "knife")]
    # knife loses on validation at 1.0, so only 0.5 gives it; scissors gain at 1.0 alone, by less than knife at 0.5
    assert sweep.suggestion() == ((0.5,), ["knife"])
    table = sweep.table(("margin",))
    assert table[0] == "| margin | knife (validation) | scissors (validation) | knife (real) |"
    assert table[2] == "| – | 90.00 | 92.00 | 70.00 |"
    assert table[3] == "| 0.5 | 90.00 (+0.00) | 91.00 (-1.00) | 72.00 (+2.00) |" and len(table) == 5
    compared = sweep.comparisons((0.5,), ["knife"])
    assert "## Real, per protocol, with the suggestion" in compared and "| tabletop | 70.00 -> 72.00 (100.0 -> 100.0) |" in compared
    assert sweep.comparisons((0.5,), []) == []
