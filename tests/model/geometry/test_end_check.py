import numpy as np
import pytest

from model.card import CardError, ModelCard
from model.geometry.end_check import EndCheck

HANDLE_END = -0.3  # where the toy knife's handle gives way to its blade, along x


def _knife(n: int = 2048, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A toy knife in the unit sphere, long along x: a blunt, thick handle from x = -1 and a thin
    blade narrowing to its tip at x = 1, with as many points along the length as its cross
    section's perimeter gives, as a sampled surface has them; labels mark the handle."""
    rng = np.random.default_rng(seed)

    def width(x: np.ndarray) -> np.ndarray:
        return np.where(x < HANDLE_END, 0.08, 0.15 * (1.0 - x) / (1.0 - HANDLE_END))

    def thickness(x: np.ndarray) -> np.ndarray:
        return np.where(x < HANDLE_END, 0.06, 0.01)

    x = rng.uniform(-1.0, 1.0, 20 * n)
    x = x[rng.random(len(x)) < (width(x) + thickness(x)) / 0.16][:n]
    points = np.column_stack([x, rng.uniform(-1, 1, n) * width(x), rng.uniform(-1, 1, n) * thickness(x)])
    return points, x < HANDLE_END


def _at_tip(points: np.ndarray, sure: float) -> np.ndarray:
    """Probabilities of a network that puts the handle on the blade's last 30 %, ``sure``
    above 0.5 there and as far below it elsewhere."""
    return np.where(points[:, 0] > 0.4, 0.5 + sure / 2, 0.5 - sure / 2)


def test_an_unsure_part_at_the_tip_moves_to_the_blunt_end_with_as_many_points():
    points, handle = _knife()
    probs = _at_tip(points, 0.2)
    out = EndCheck(("knife",)).apply(probs, points, 3)
    labels = out > 0.5
    assert labels.sum() == (probs > 0.5).sum()
    assert handle[labels].all() and not labels[points[:, 0] > 0.0].any()
    assert np.all(np.abs(out - 0.5) >= 1e-3)  # the rounded probabilities keep the labels


def test_a_sure_part_stays_at_its_end_whatever_the_shape_says():
    points, _ = _knife()
    probs = _at_tip(points, 0.8)  # 0.9 against 0.1: a margin of 0.8
    assert EndCheck(("knife",), margin=0.5).apply(probs, points, 3) is probs
    assert (EndCheck(("knife",), margin=1.0).apply(probs, points, 3) > 0.5).sum() == (probs > 0.5).sum()


def test_a_part_at_the_end_with_more_points_stays():
    points, handle = _knife(seed=1)
    probs = np.where(handle, 0.55, 0.45)  # right but unsure
    assert EndCheck(("knife",)).apply(probs, points, 3) is probs


def test_other_classes_and_empty_or_full_parts_are_left_alone():
    points, _ = _knife()
    probs = _at_tip(points, 0.2)
    rule = EndCheck(("knife",))
    assert rule.apply(probs, points, 4) is probs  # a mug
    for flat in (np.full(len(points), 0.1), np.full(len(points), 0.9)):
        assert rule.apply(flat, points, 3) is flat


def test_the_labels_do_not_depend_on_the_frame_units_or_offset():
    points, _ = _knife(seed=2)
    probs = _at_tip(points, 0.2)
    turn = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0]
    moved = 1000.0 * points @ turn.T + np.array([300.0, -200.0, 50.0])
    rule = EndCheck(("knife",))
    np.testing.assert_array_equal(rule.apply(probs, points, 3) > 0.5, rule.apply(probs, moved, 3) > 0.5)


def test_the_card_records_margin_and_tail_and_refuses_bad_ones():
    rule = EndCheck(("knife",), margin=0.25, tail=0.15, ratio=1.25)
    card = {"postprocess": {"end_check": {**rule.as_card(), "source": "bench/end_check.py"}}}
    assert EndCheck.from_card(card) == rule
    assert EndCheck.from_card({}) is None and EndCheck.from_card({"postprocess": {"end_check": {"classes": []}}}) is None
    assert EndCheck.parse("knife") == EndCheck(("knife",))
    for bad in ({"margin": 1.5}, {"tail": 0.0}, {"tail": 0.5}, {"ratio": 0.9}):
        with pytest.raises(ValueError, match="margin must be in"):
            EndCheck(("knife",), **bad)
    base = {"name": "n", "version": "1", "sha256": "0" * 64, "points": 2048, "k": 20, "neighbourhood": {"method": "mesh"}}
    ModelCard.parse({**base, **card})
    with pytest.raises(CardError, match="unknown classes"):
        ModelCard.parse({**base, "postprocess": {"end_check": {"classes": ["spoon"], "margin": 0.5, "tail": 0.1, "ratio": 1.5}}})
    with pytest.raises(CardError, match="tail"):
        ModelCard.parse({**base, "postprocess": {"end_check": {"classes": ["knife"], "margin": 0.5, "tail": 0.7, "ratio": 1.5}}})
