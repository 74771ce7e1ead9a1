import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from model.geometry.normalize import to_network_frame
from model.geometry.pose import (
    BodyAxisRule,
    LieFlatRule,
    UpPrior,
    body_axis,
    candidate_frames,
    choose_up,
    parse_class_weights,
    principal_axes,
    rotation_to_z,
    up_candidates,
    up_rank_counts,
)


def _skewed_cloud(rng, n=600):
    """Distinct spreads along x, y, z and a heavy tail along each, so every axis and sign is defined."""
    pts = rng.standard_normal((n, 3)) * [0.2, 0.5, 1.0]
    pts += rng.exponential(0.3, (n, 3))
    return pts - pts.mean(axis=0)


@pytest.mark.parametrize("up", [[0, 0, 1], [0, 0, -1], [1, 0, 0], [0.3, -0.4, 0.866]])
def test_rotation_to_z_is_proper_and_takes_up_to_z(up):
    u = np.asarray(up, float) / np.linalg.norm(up)
    r = rotation_to_z(u)
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-12) and np.linalg.det(r) == pytest.approx(1.0)
    assert np.allclose(r @ u, [0, 0, 1], atol=1e-12)


def test_candidates_are_the_signed_principal_axes_by_variance(rng):
    pts = _skewed_cloud(rng)
    axes = principal_axes(pts)
    assert np.allclose(np.abs(axes), np.eye(3), atol=0.1)  # x, y, z: ascending spread
    for axis in axes:
        assert np.mean((pts @ axis) ** 3) > 0
    ups = up_candidates(pts)
    assert ups.shape == (6, 3) and np.allclose(ups[0::2], -ups[1::2])


def test_candidate_frames_do_not_depend_on_the_pose(rng):
    pts = _skewed_cloud(rng)
    frames, ups = candidate_frames(pts)
    turn = Rotation.random(random_state=3).as_matrix()
    frames_turned, ups_turned = candidate_frames(pts @ turn.T)
    assert np.allclose(ups_turned, ups @ turn.T, atol=1e-9)
    assert np.allclose(frames_turned, frames, atol=1e-5)
    assert np.allclose(frames[4], to_network_frame(pts @ rotation_to_z(ups[4]).T), atol=1e-6)


def test_choice_weighs_the_prior_against_confidence():
    sure, unsure = np.full(100, 0.99), np.full(100, 0.6)
    probs = np.stack([unsure] * 6)
    assert choose_up(probs, np.array([0, 0, 50])) in (4, 5)  # equal confidence: the prior decides
    probs[1] = sure
    assert choose_up(probs, np.array([0, 0, 50])) == 1  # far surer labels outweigh it
    assert choose_up(probs, np.array([0, 0, 50]), weight=0.0) in (4, 5)


def test_rank_counts_find_the_up_axis_of_upright_clouds(rng):
    tall = [rng.standard_normal((300, 3)) * [0.2, 0.3, 1.0] for _ in range(4)]
    flat = [rng.standard_normal((300, 3)) * [1.0, 0.5, 0.05] for _ in range(3)]
    counts = up_rank_counts(tall + flat, [0] * 4 + [3] * 3)
    assert counts[0].tolist() == [0, 0, 4] and counts[3].tolist() == [3, 0, 0] and counts.sum() == 7


def test_candidates_whose_share_is_out_of_the_class_range_are_passed_over():
    probs = np.full((6, 100), 0.02)  # five candidates: "nothing graspable", and sure of it
    probs[3, :10] = 0.7  # one: 10% graspable, less sure
    assert choose_up(probs, np.zeros(3)) != 3
    assert choose_up(probs, np.zeros(3), share_range=(0.02, 0.2)) == 3
    assert choose_up(probs, np.zeros(3), share_range=(0.5, 0.6)) != 3  # none inside: the range is ignored
    prior = UpPrior(np.zeros((6, 3)), np.array([[0.02, 0.2]] * 6))
    assert prior.choose(probs, 4) == 3 and UpPrior(np.zeros((6, 3))).choose(probs, 4) != 3


def test_a_class_with_its_own_weight_follows_its_prior_and_the_rest_the_cards_weight():
    probs = np.full((6, 100), 0.6)
    probs[1] = 0.99  # candidate 1 is far surer; the prior says candidates 4 and 5
    counts = np.tile([0, 0, 50], (6, 1))
    prior = UpPrior(counts, None, 300.0, {"knife": 0.0})
    assert prior.weight_for(3) == 0.0 and prior.weight_for(4) == 300.0
    assert prior.choose(probs, 3) in (4, 5)  # knife: the prior alone
    assert prior.choose(probs, 4) == 1  # mug: the card's one weight
    assert prior.choose(probs, 3, weight=300.0) == 1  # a sweep's weight still overrides


def test_per_class_weights_are_read_by_name_or_id_and_bad_ones_are_refused():
    assert parse_class_weights("knife=0, 4=100") == {"knife": 0.0, "mug": 100.0}
    assert parse_class_weights("") == {}
    for bad, message in [("cup=1", "unknown class"), ("knife=-1", "0 or more"), ("knife", "NAME=WEIGHT")]:
        with pytest.raises(ValueError, match=message):
            parse_class_weights(bad)
    with pytest.raises(ValueError, match="unknown classes"):
        UpPrior(np.zeros((6, 3)), class_weights={"Knife": 0.0})  # a card holds names as the class table spells them


def _cup(rng, n=2000):
    """A mug's outer surface without its handle: the side of a cylinder about z and its base."""
    side = int(n * 0.8)
    angle = rng.uniform(0, 2 * np.pi, n)
    radius = np.where(np.arange(n) < side, 0.4, 0.4 * np.sqrt(rng.uniform(0, 1, n)))
    height = np.where(np.arange(n) < side, rng.uniform(0, 1, n), 0.0)
    return np.column_stack([radius * np.cos(angle), radius * np.sin(angle), height])


def _sphere(rng, n=2000):
    pts = rng.standard_normal((n, 3))
    return pts / np.linalg.norm(pts, axis=1, keepdims=True)


def test_the_body_axis_is_the_direction_the_normals_avoid_in_any_pose(rng):
    turn = Rotation.random(random_state=5).as_matrix()
    axis, ratio = body_axis(_cup(rng) @ turn.T)
    # the base (a fifth of the points) is all the weight the normals put on the axis: 0.2 / (0.8 / 2)
    assert abs(axis @ (turn @ [0, 0, 1])) > np.cos(np.radians(2)) and ratio == pytest.approx(0.5, abs=0.05)
    assert body_axis(_sphere(rng))[1] > 0.8  # no direction stands out


def test_a_named_class_with_a_clear_body_axis_has_only_the_two_ways_along_it_as_candidates(rng):
    rule = BodyAxisRule(frozenset({"mug"}))
    prior = UpPrior(np.tile([0, 0, 50], (6, 1)), body_axis=rule)
    cup, sphere = _cup(rng), _sphere(rng)
    ups = prior.candidates(cup, 4)
    assert ups.shape == (2, 3) and np.allclose(ups[0], -ups[1]) and abs(ups[0][2]) > np.cos(np.radians(2))
    assert prior.candidates(cup, 0).shape == (6, 3)  # a bottle: the rule does not name it
    assert prior.candidates(sphere, 4).shape == (6, 3)  # no clear axis: the principal axes
    assert rule.axis(sphere, 4) is None and rule.axis(cup, 3) is None
    frames, given = candidate_frames(cup, ups)
    assert frames.shape == (2, len(cup), 3) and np.array_equal(given, ups)
    probs = np.full((2, 100), 0.6)
    probs[1] = 0.99
    assert prior.choose(probs, 4) == 1  # no principal-axis prior for the two ways along a body axis


def test_body_axis_rules_are_read_from_text_and_cards_and_bad_ones_are_refused():
    rule = BodyAxisRule.parse("mug, 0")
    assert rule.classes == {"mug", "bottle"} and BodyAxisRule.parse("").classes == frozenset()
    assert BodyAxisRule.from_card(rule.as_card()) == rule
    assert BodyAxisRule.from_card(None) is None and BodyAxisRule.from_card({"classes": []}) is None
    with pytest.raises(ValueError, match="unknown class"):
        BodyAxisRule.parse("cup")
    with pytest.raises(ValueError, match="max_ratio"):
        BodyAxisRule(frozenset({"mug"}), max_ratio=0.0)
    with pytest.raises(ValueError, match="neighbours"):
        BodyAxisRule(frozenset({"mug"}), neighbours=2)


def test_the_share_slack_widens_the_training_range_at_both_ends_and_bad_ones_are_refused():
    probs = np.full((6, 100), 0.02)  # five candidates: "nothing graspable", and sure of it
    probs[3, :6] = 0.7  # one: 6 % graspable, just under the training range's least share
    ranges = np.array([[0.0679, 0.4487]] * 6)
    assert UpPrior(np.zeros((6, 3)), ranges).choose(probs, 2) != 3  # outside: passed over
    widened = UpPrior(np.zeros((6, 3)), ranges, share_slack=0.2)
    assert widened.share_bounds(2) == pytest.approx((0.0679 * 0.8, 0.4487 * 1.2))
    assert widened.choose(probs, 2) == 3
    assert UpPrior(np.zeros((6, 3)), np.array([[0.1, 0.9]] * 6), share_slack=0.5).share_bounds(0)[1] == 1.0
    for bad in (-0.1, 1.0):
        with pytest.raises(ValueError, match="slack"):
            UpPrior(np.zeros((6, 3)), share_slack=bad)


def _blade(rng, n=1500, size=(1.0, 0.2, 0.02)):
    """A flat slab lying on its side: long along x, wide along y, thin along z."""
    return rng.uniform(-0.5, 0.5, (n, 3)) * np.array(size)


def test_a_flat_class_standing_on_its_edge_is_laid_flat_and_one_lying_flat_is_not(rng):
    rule, knife = LieFlatRule(frozenset({"knife"})), 3
    flat = _blade(rng)
    assert rule.up(flat, knife) is None
    on_edge = flat @ Rotation.from_euler("x", 90, degrees=True).as_matrix().T
    up = rule.up(on_edge, knife)
    assert up is not None and abs(up[1]) > 0.99 and up[2] >= 0  # the slab's thin axis, now along y
    tilted = flat @ Rotation.from_euler("x", 30, degrees=True).as_matrix().T  # under the least tilt of 45
    assert rule.up(tilted, knife) is None
    assert rule.up(on_edge, 5) is None  # scissors: the rule does not name them
    rod = _blade(rng, size=(1.0, 0.05, 0.04)) @ Rotation.from_euler("x", 90, degrees=True).as_matrix().T
    assert rule.up(rod, knife) is None  # thickness and width alike: no flat side to lay it on
    yaw = Rotation.from_euler("z", 37, degrees=True).as_matrix()
    np.testing.assert_allclose(rule.up(on_edge @ yaw.T, knife), yaw @ up, atol=1e-9)  # turns with the cloud


def test_lie_flat_rules_are_read_from_text_and_cards_and_bad_ones_are_refused():
    rule = LieFlatRule.parse("knife, 5")
    assert rule.classes == {"knife", "scissors"} and LieFlatRule.parse("").classes == frozenset()
    assert LieFlatRule.from_card(rule.as_card()) == rule
    assert LieFlatRule.from_card(None) is None and LieFlatRule.from_card({"classes": []}) is None
    with pytest.raises(ValueError, match="unknown class"):
        LieFlatRule.parse("spoon")
    with pytest.raises(ValueError, match="min_tilt_deg"):
        LieFlatRule(frozenset({"knife"}), min_tilt_deg=100.0)
    with pytest.raises(ValueError, match="max_ratio"):
        LieFlatRule(frozenset({"knife"}), max_ratio=0.0)
