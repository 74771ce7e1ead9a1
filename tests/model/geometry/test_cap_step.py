import numpy as np
import pytest

from model.card import CardError, ModelCard
from model.geometry.cap_step import CapStep, circle_centre

STEP = 0.75  # where the toy bottle's cap begins


def _bottle(n: int = 2048, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A revolved bottle in the unit sphere, z up: a body, a neck of radius 0.1 and, from z = 0.75,
    a cap of radius 0.13 with the annulus between them; labels mark the cap."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(-0.9, 0.95, n)
    radius = np.where(z < 0.5, 0.3, np.where(z < STEP, 0.1, 0.13))
    ring = rng.random(n) < 0.01  # the annulus under the cap, by its share of the surface
    z[ring], radius[ring] = STEP, rng.uniform(0.1, 0.13, ring.sum())
    angle = rng.uniform(0.0, 2.0 * np.pi, n)
    points = np.column_stack([radius * np.cos(angle), radius * np.sin(angle), z])
    return points, ((z > STEP) | ring).astype(bool)


def _cut_at(points: np.ndarray, height: float) -> np.ndarray:
    """Probabilities of a network that puts the cap's edge at ``height``."""
    return np.where(points[:, 2] > height, 0.8, 0.2)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


def _edge(points: np.ndarray, labels: np.ndarray) -> float:
    """How high the graspable part begins."""
    return float(points[labels, 2].min())


@pytest.mark.parametrize("height", [0.68, 0.71, 0.8, 0.84])
def test_a_cut_too_low_or_too_high_moves_to_the_step(height):
    points, cap = _bottle()
    probs = _cut_at(points, height)
    assert _iou(probs > 0.5, cap) < 0.9
    labels = CapStep(("bottle",)).apply(probs, points, 0) > 0.5
    # on the step within a few points' spacing (whether the level face under the cap is cut
    # with it is a tie on a perfect cylinder)
    assert abs(_edge(points, labels) - STEP) < 0.01 and _iou(labels, cap) > 0.9


def test_the_circle_fit_finds_the_centre_of_half_a_circle_where_the_mean_does_not():
    angle = np.random.default_rng(0).uniform(-np.pi / 2, np.pi / 2, 200)
    arc = np.column_stack([0.5 + 0.1 * np.cos(angle), -0.2 + 0.1 * np.sin(angle)])
    np.testing.assert_allclose(circle_centre(arc), [0.5, -0.2], atol=1e-9)
    assert np.linalg.norm(arc.mean(axis=0) - [0.5, -0.2]) > 0.05
    np.testing.assert_allclose(circle_centre(np.column_stack([np.linspace(0, 1, 9), np.zeros(9)])), [0.5, 0.0])  # a line


def test_one_cameras_half_of_the_bottle_finds_the_step_too():
    points, cap = _bottle(seed=1)
    seen = points[:, 0] > 0.02  # the side facing a camera at +x
    points, cap = points[seen], cap[seen]
    labels = CapStep(("bottle",)).apply(_cut_at(points, 0.69), points, 0) > 0.5
    assert abs(_edge(points, labels) - STEP) < 0.01 and _iou(labels, cap) > 0.9


def test_the_part_nearer_the_bottom_is_measured_from_the_bottom():
    points, cap = _bottle(seed=2)
    flipped = points * np.array([1.0, 1.0, -1.0])  # cap down: the rule keeps the network's end
    labels = CapStep(("bottle",)).apply(_cut_at(points, 0.7), flipped, 0) > 0.5
    assert abs(_edge(points, labels) - STEP) < 0.01 and _iou(labels, cap) > 0.9


def test_other_classes_and_empty_or_full_parts_are_left_alone():
    points, _ = _bottle()
    probs = _cut_at(points, 0.7)
    rule = CapStep(("bottle",))
    assert rule.apply(probs, points, 4) is probs  # a mug
    for flat in (np.full(len(points), 0.1), np.full(len(points), 0.9)):
        assert rule.apply(flat, points, 0) is flat


def test_the_labels_do_not_depend_on_the_yaw_or_offset_across_the_up_axis():
    points, _ = _bottle(seed=3)
    probs = _cut_at(points, 0.8)
    yaw = np.radians(41.0)
    turn = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    moved = points @ turn.T + np.array([0.3, -0.2, 0.0])
    rule = CapStep(("bottle",))
    np.testing.assert_array_equal(rule.apply(probs, points, 0) > 0.5, rule.apply(probs, moved, 0) > 0.5)


def test_the_card_records_window_and_band_and_refuses_bad_ones():
    rule = CapStep(("bottle",), window=0.1, band=0.03)
    card = {"postprocess": {"cap_step": {**rule.as_card(), "source": "bench/cap_step.py"}}}
    assert CapStep.from_card(card) == rule
    assert CapStep.from_card({}) is None and CapStep.from_card({"postprocess": {"cap_step": {"classes": []}}}) is None
    assert CapStep.parse("bottle, 1") == CapStep(("bottle", "eyeglasses"))
    with pytest.raises(ValueError, match="positive"):
        CapStep(("bottle",), band=0.0)
    base = {"name": "n", "version": "1", "sha256": "0" * 64, "points": 2048, "k": 20, "neighbourhood": {"method": "mesh"}}
    ModelCard.parse({**base, **card})
    with pytest.raises(CardError, match="unknown classes"):
        ModelCard.parse({**base, "postprocess": {"cap_step": {"classes": ["jar"], "window": 0.1, "band": 0.03}}})
    with pytest.raises(CardError, match="band"):
        ModelCard.parse({**base, "postprocess": {"cap_step": {"classes": ["bottle"], "window": 0.1, "band": -1}}})
