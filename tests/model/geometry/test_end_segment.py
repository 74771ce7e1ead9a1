import numpy as np
import pytest

from model.card import CardError, ModelCard
from model.geometry.end_segment import EndSegment


def _rod(n: int = 200, seed: int = 0) -> np.ndarray:
    """A knife-like cloud: long along x, narrow in y and z."""
    rng = np.random.default_rng(seed)
    return np.column_stack([np.linspace(0.0, 1.0, n), rng.uniform(0, 0.05, n), rng.uniform(0, 0.01, n)])


def test_a_part_in_the_middle_moves_to_the_nearer_end_with_as_many_points():
    points = _rod()
    probs = np.full(len(points), 0.1)
    probs[70:90] = 0.9  # 20 points between x 0.35 and 0.45: nearer the x = 0 end
    out = EndSegment(("knife",)).apply(probs, points, 3)
    labels = out > 0.5
    assert labels.sum() == 20 and labels[:20].all()
    assert np.all(out[:20] > 0.5) and np.all(out[20:] < 0.5)


def test_bits_at_both_ends_join_the_end_with_more_of_the_part():
    points = _rod()
    probs = np.full(len(points), 0.2)
    probs[185:] = 0.8  # 15 points at the x = 1 end
    probs[:5] = 0.7  # 5 stray points at the other end
    labels = EndSegment(("knife",)).apply(probs, points, 3) > 0.5
    assert labels.sum() == 20 and labels[180:].all() and not labels[:180].any()


def test_other_classes_and_empty_or_full_parts_are_left_alone():
    points = _rod()
    probs = np.linspace(0.0, 1.0, len(points))[::-1].copy()
    rule = EndSegment(("knife",))
    assert rule.apply(probs, points, 4) is probs  # a mug
    for flat in (np.full(len(points), 0.1), np.full(len(points), 0.9)):
        assert rule.apply(flat, points, 3) is flat


def test_the_labels_do_not_depend_on_the_frame_or_unit():
    points = _rod(seed=3)
    probs = np.full(len(points), 0.1)
    probs[120:150] = 0.9
    yaw = np.radians(73.0)
    turn = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    moved = 1000.0 * points @ turn.T + np.array([500.0, -200.0, 30.0])
    rule = EndSegment(("knife",))
    np.testing.assert_array_equal(rule.apply(probs, points, 3) > 0.5, rule.apply(probs, moved, 3) > 0.5)


def test_parse_reads_names_and_ids_and_the_card_refuses_unknown_classes():
    assert EndSegment.parse("knife, 5").classes == ("knife", "scissors")
    with pytest.raises(ValueError):
        EndSegment.parse("spoon")
    assert EndSegment.from_card({}) is None and EndSegment.from_card({"postprocess": {"end_segment": {"classes": []}}}) is None
    card = {"postprocess": {"end_segment": {"classes": ["knife"], "source": "bench/postprocess.py"}}}
    assert EndSegment.from_card(card).classes == ("knife",)
    base = {"name": "n", "version": "1", "sha256": "0" * 64, "points": 2048, "k": 20, "neighbourhood": {"method": "mesh"}}
    ModelCard.parse({**base, **card})
    with pytest.raises(CardError, match="unknown classes"):
        ModelCard.parse({**base, "postprocess": {"end_segment": {"classes": ["spoon"]}}})
