import numpy as np
import pytest

from model.card import CardError, ModelCard
from model.geometry.width_step import WidthStep

STEP = -0.3  # where the toy knife's handle gives way to its blade, along x


def _knife(n: int = 2048, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A toy knife in the unit sphere, long along x: a handle 0.06 high from x = -1 to -0.3, then
    a blade 0.2 high (along y), both thin along z; labels mark the handle."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-0.95, 0.95, n)
    height = np.where(x < STEP, 0.06, 0.2)
    points = np.column_stack([x, rng.uniform(-0.5, 0.5, n) * height, rng.uniform(-0.01, 0.01, n)])
    return points, x < STEP


def _cut_at(points: np.ndarray, x: float) -> np.ndarray:
    """Probabilities of a network that ends the handle at ``x``."""
    return np.where(points[:, 0] < x, 0.8, 0.2)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


@pytest.mark.parametrize("x", [-0.42, -0.38, -0.21, -0.2])
def test_a_cut_short_of_or_past_the_step_moves_onto_it(x):
    points, handle = _knife()
    probs = _cut_at(points, x)
    assert _iou(probs > 0.5, handle) < 0.9
    labels = WidthStep(("knife",)).apply(probs, points, 3) > 0.5
    assert abs(points[labels, 0].max() - STEP) < 0.02 and _iou(labels, handle) > 0.95
    assert np.all(np.abs(WidthStep(("knife",)).apply(probs, points, 3) - 0.5) >= 1e-3)


def test_a_handle_as_wide_as_its_blade_keeps_the_networks_cut():
    rng = np.random.default_rng(1)
    x = rng.uniform(-0.95, 0.95, 2048)
    points = np.column_stack([x, rng.uniform(-0.1, 0.1, 2048), rng.uniform(-0.01, 0.01, 2048)])
    probs = _cut_at(points, -0.3)
    labels = WidthStep(("knife",)).apply(probs, points, 3) > 0.5
    assert abs(points[labels, 0].max() - -0.3) < 0.12  # a step of noise only: it may move, but within the window


def test_the_part_is_measured_from_its_own_end():
    points, handle = _knife(seed=2)
    flipped = points * np.array([-1.0, 1.0, 1.0])  # the handle at +x: the rule follows the network's end
    labels = WidthStep(("knife",)).apply(_cut_at(points, -0.4), flipped, 3) > 0.5
    assert _iou(labels, handle) > 0.95


def test_other_classes_and_empty_or_full_parts_are_left_alone():
    points, _ = _knife()
    probs = _cut_at(points, -0.4)
    rule = WidthStep(("knife",))
    assert rule.apply(probs, points, 4) is probs  # a mug
    for flat in (np.full(len(points), 0.1), np.full(len(points), 0.9)):
        assert rule.apply(flat, points, 3) is flat


def test_the_labels_do_not_depend_on_the_frames_turn_or_offset():
    points, _ = _knife(seed=3)
    probs = _cut_at(points, -0.2)
    turn = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0]
    moved = points @ turn.T + np.array([0.03, -0.02, 0.01])
    rule = WidthStep(("knife",))
    np.testing.assert_array_equal(rule.apply(probs, points, 3) > 0.5, rule.apply(probs, moved, 3) > 0.5)


def test_the_card_records_window_and_band_and_refuses_bad_ones():
    rule = WidthStep(("knife",), window=0.1, band=0.05)
    card = {"postprocess": {"width_step": {**rule.as_card(), "source": "bench/end_rules.py"}}}
    assert WidthStep.from_card(card) == rule
    assert WidthStep.from_card({}) is None and WidthStep.from_card({"postprocess": {"width_step": {"classes": []}}}) is None
    with pytest.raises(ValueError, match="positive"):
        WidthStep(("knife",), window=0.0)
    base = {"name": "n", "version": "1", "sha256": "0" * 64, "points": 2048, "k": 20, "neighbourhood": {"method": "mesh"}}
    ModelCard.parse({**base, **card})
    with pytest.raises(CardError, match="unknown classes"):
        ModelCard.parse({**base, "postprocess": {"width_step": {"classes": ["spoon"], "window": 0.1, "band": 0.05}}})
    with pytest.raises(CardError, match="band"):
        ModelCard.parse({**base, "postprocess": {"width_step": {"classes": ["knife"], "window": 0.1, "band": 0}}})
