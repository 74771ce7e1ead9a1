"""Smoothing along the mesh: isolated mistakes flip, agreement stays, bad rules are refused."""

import numpy as np
import pytest

from model.geometry.smoothing import SERVED_SMOOTHING, MeshSmoothing


def ring(n: int, k: int) -> np.ndarray:
    """(n, k) neighbours of points on a ring: the k nearest others, alternating sides."""
    offsets = np.array([(i // 2 + 1) * (1 if i % 2 == 0 else -1) for i in range(k)])
    return (np.arange(n)[:, None] + offsets[None]) % n


def test_an_isolated_wrong_point_flips_and_a_clean_boundary_stays():
    probs = np.where(np.arange(40) < 20, 0.9, 0.1).astype(np.float32)
    probs[5] = 0.2  # one wrong point inside the graspable run
    out = MeshSmoothing(k=6, blend=0.7).apply(probs, ring(40, 6))
    assert out.dtype == np.float32
    assert out[5] > 0.5
    np.testing.assert_array_equal(out > 0.5, np.arange(40) < 20)


def test_blend_zero_is_the_identity_and_batches_match_single_clouds():
    rng = np.random.default_rng(0)
    probs, nbr = rng.random((3, 30)), np.stack([ring(30, 8)] * 3)
    np.testing.assert_allclose(MeshSmoothing(k=8, blend=0.0).apply(probs, nbr), probs)
    rule = MeshSmoothing(k=4, blend=0.5, rounds=3)
    batched = rule.apply(probs, nbr)
    for s in range(3):
        np.testing.assert_allclose(batched[s], rule.apply(probs[s], nbr[s]))
    # each round pulls values towards their neighbours' mean, so the spread shrinks
    assert batched.std(axis=1).max() < probs.std(axis=1).min()


def test_bad_rules_and_too_few_neighbours_are_refused():
    for bad in ({"k": 0, "blend": 0.5}, {"k": 5, "blend": 1.5}, {"k": 5, "blend": 0.5, "rounds": 0}):
        with pytest.raises(ValueError, match="smoothing needs"):
            MeshSmoothing(**bad)
    with pytest.raises(ValueError, match="at least that many"):
        MeshSmoothing(k=10, blend=0.5).apply(np.zeros(20), ring(20, 4))


def test_the_card_round_trip():
    assert MeshSmoothing.from_card({}) is None
    assert MeshSmoothing.from_card({"postprocess": {}}) is None
    card = {"postprocess": {"smoothing": {**SERVED_SMOOTHING.as_card(), "source": "test"}}}
    assert MeshSmoothing.from_card(card) == SERVED_SMOOTHING


def test_the_text_form_round_trip():
    assert MeshSmoothing.parse(SERVED_SMOOTHING.spec()) == SERVED_SMOOTHING
    assert MeshSmoothing.parse("8,0.25,3") == MeshSmoothing(k=8, blend=0.25, rounds=3)
    for bad, why in (("20,0.7", "three comma-separated"), ("k20,0.7,1", "invalid literal"), ("20,1.5,1", "smoothing needs")):
        with pytest.raises(ValueError, match=why):
            MeshSmoothing.parse(bad)
