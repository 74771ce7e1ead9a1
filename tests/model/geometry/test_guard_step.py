import numpy as np
import pytest

from model.card import CardError, ModelCard
from model.geometry.guard_step import GuardStep, guard_slice, guard_start, slice_spreads

GUARD = (-0.3, -0.22)  # where the toy knife's guard lies, along x


def _knife(n: int = 2048, seed: int = 0, guard: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """A toy knife in the unit sphere, long along x: a handle 0.08 high from x = -0.95 to -0.3, a
    guard 0.4 high to -0.22 (or none), then a blade 0.12 high, all thin along z; labels mark the
    handle."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-0.95, 0.95, n)
    height = np.where(x < GUARD[0], 0.08, np.where((x < GUARD[1]) & guard, 0.4, 0.12))
    points = np.column_stack([x, rng.uniform(-0.5, 0.5, n) * height, rng.uniform(-0.01, 0.01, n)])
    return points, x < GUARD[0]


def _cut_at(points: np.ndarray, x: float) -> np.ndarray:
    """Probabilities of a network that ends the handle at ``x``."""
    return np.where(points[:, 0] < x, 0.8, 0.2)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


@pytest.mark.parametrize("x", [-0.05, 0.0, -0.12])
def test_a_part_carried_over_the_guard_is_cut_back_to_its_handle_side(x):
    points, handle = _knife()
    probs = _cut_at(points, x)
    assert _iou(probs > 0.5, handle) < 0.8
    out = GuardStep(("knife",)).apply(probs, points, 3)
    labels = out > 0.5
    assert abs(points[labels, 0].max() - GUARD[0]) < 0.01 and _iou(labels, handle) > 0.97  # where the guard begins
    assert np.all(np.abs(out - 0.5) >= 1e-3)  # moved clearly across the decision


def test_a_cut_already_at_the_guard_or_before_it_is_kept():
    points, _ = _knife(seed=1)
    rule = GuardStep(("knife",))
    for x in (GUARD[0], -0.5):
        probs = _cut_at(points, x)
        assert rule.apply(probs, points, 3) is probs


def test_without_a_guard_nothing_changes():
    points, _ = _knife(seed=2, guard=False)  # a blade wider than the handle is a step, not a peak
    probs = _cut_at(points, 0.0)
    assert GuardStep(("knife",)).apply(probs, points, 3) is probs


def test_a_wide_butt_is_not_a_guard():
    points, _ = _knife(seed=3, guard=False)
    points[points[:, 0] < -0.9, 1] *= 5.0  # a pommel in the first tenth of the length
    probs = _cut_at(points, -0.6)
    assert GuardStep(("knife",)).apply(probs, points, 3) is probs


def test_the_part_is_measured_from_its_own_end():
    points, handle = _knife(seed=4)
    flipped = points * np.array([-1.0, 1.0, 1.0])  # the handle at +x: the rule follows the network's end
    labels = GuardStep(("knife",)).apply(_cut_at(points, 0.0), flipped, 3) > 0.5
    assert _iou(labels, handle) > 0.97


def test_other_classes_and_empty_or_full_parts_are_left_alone():
    points, _ = _knife()
    probs = _cut_at(points, 0.0)
    rule = GuardStep(("knife",))
    assert rule.apply(probs, points, 4) is probs  # a mug
    for flat in (np.full(len(points), 0.1), np.full(len(points), 0.9)):
        assert rule.apply(flat, points, 3) is flat


def test_the_labels_do_not_depend_on_the_frames_turn_or_offset():
    points, _ = _knife(seed=5)
    probs = _cut_at(points, 0.0)
    turn = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0]
    moved = points @ turn.T + np.array([0.03, -0.02, 0.01])
    rule = GuardStep(("knife",))
    np.testing.assert_array_equal(rule.apply(probs, points, 3) > 0.5, rule.apply(probs, moved, 3) > 0.5)


def test_a_guard_is_a_slice_wider_than_both_sides():
    spreads = np.array([1.0, 1.0, 1.1, 1.0, 3.0, 1.2, 1.2, 1.2])
    assert guard_slice(spreads, 0, 7, 1.5) == 4
    assert guard_slice(spreads, 0, 3, 1.5) is None  # not among the slices searched
    assert guard_slice(spreads, 0, 7, 3.0) is None  # not wide enough
    step = np.array([1.0, 1.0, 1.0, 1.0, 3.0, 3.0, 3.0, 3.0])  # a blade wider than its handle
    assert guard_slice(step, 0, 7, 1.5) is None
    assert guard_slice(np.array([1.0, np.nan, np.nan, 3.0, 1.0, 1.0]), 0, 5, 1.5) is None  # too few each side


def test_the_guard_begins_at_its_first_point_outside_the_handles_cross_section():
    points, _ = _knife(seed=6)
    along = points[:, 0] - points[:, 0].min()
    for length in (0.06, 0.1, 0.12):  # wherever a slice starts, the cut is the guard's start
        guard = int((GUARD[0] + 0.01 - points[:, 0].min()) // length)
        start = guard_start(along, points[:, 1], 0.0, guard, length)
        assert abs(start + points[:, 0].min() - GUARD[0]) < 0.01
    flat = np.zeros(len(points))  # nothing stands out: the slice's own start
    assert guard_start(along, flat, 0.0, 10, 0.06) == pytest.approx(0.6)


def test_slices_with_too_few_points_have_no_spread():
    along = np.array([0.0, 0.01, 0.02, 0.5, 0.51])
    spreads = slice_spreads(along, np.array([0.0, 1.0, 2.0, 0.0, 1.0]), 0.1)
    assert spreads.shape == (6,) and spreads[0] == pytest.approx(np.std([0.0, 1.0, 2.0])) and np.isnan(spreads[5])


def test_the_card_records_slice_and_factor_and_refuses_bad_ones():
    rule = GuardStep(("knife",), slice=0.06, factor=2.0)
    card = {"postprocess": {"guard_step": {**rule.as_card(), "source": "bench/end_rules.py"}}}
    assert GuardStep.from_card(card) == rule
    assert GuardStep.from_card({}) is None and GuardStep.from_card({"postprocess": {"guard_step": {"classes": []}}}) is None
    with pytest.raises(ValueError, match="factor over 1"):
        GuardStep(("knife",), factor=1.0)
    base = {"name": "n", "version": "1", "sha256": "0" * 64, "points": 2048, "k": 20, "neighbourhood": {"method": "mesh"}}
    ModelCard.parse({**base, **card})
    with pytest.raises(CardError, match="unknown classes"):
        ModelCard.parse({**base, "postprocess": {"guard_step": {"classes": ["spoon"], "slice": 0.06, "factor": 2}}})
    with pytest.raises(CardError, match="slice"):
        ModelCard.parse({**base, "postprocess": {"guard_step": {"classes": ["knife"], "slice": 0, "factor": 2}}})
