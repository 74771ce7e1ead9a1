"""The shipped weights on the repo's examples, the request path without HTTP."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from model.card import CardError, ModelCard
from model.inference import FRAMES_PER_PASS, Segmenter, graspable_probability
from model.io.pointcloud import read_labels, read_point_cloud
from model.metrics import object_iou
from model.weights import DEFAULT_WEIGHTS
from tests.conftest import EXAMPLES


@pytest.fixture(scope="module")
def shipped() -> Segmenter:
    return Segmenter.from_file(DEFAULT_WEIGHTS)


@pytest.fixture(scope="module")
def mug():
    cloud = read_point_cloud((EXAMPLES / "mug.ply").read_bytes())
    return cloud.points, cloud.labels.astype(bool)


@pytest.fixture(scope="module")
def knife():
    points = read_point_cloud((EXAMPLES / "knife.npy").read_bytes(), "knife.npy").points
    return points, read_labels((EXAMPLES / "knife_labels.txt").read_bytes(), "knife_labels.txt").astype(bool)


def test_upright_examples_are_segmented(shipped, mug, knife):
    assert object_iou(shipped.segment(mug[0], 4).labels, mug[1]).mean > 0.85
    assert object_iou(shipped.segment(knife[0], 3).labels, knife[1]).mean > 0.85


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_knife_in_an_unknown_pose_is_turned_upright_and_segmented(shipped, knife, seed):
    points, truth = knife
    turn = Rotation.random(random_state=seed).as_matrix()
    seg = shipped.segment((points @ turn.T).astype(np.float32), 3, orientation="any")
    assert object_iou(seg.labels, truth).mean > 0.85
    # the generator's knives are mirror images of themselves across the blade's plane (every part is
    # extruded about z = 0), so up and down are the same knife: the axis must be found, not its sign
    assert abs(np.dot(seg.up, turn @ [0, 0, 1])) > np.cos(np.radians(10))


def test_unknown_orientation_value_is_refused(shipped, mug):
    with pytest.raises(ValueError, match="orientation"):
        shipped.segment(mug[0], 4, orientation="sideways")


@pytest.mark.parametrize("orientation", ["up", "any"])
def test_views_average_the_served_maps_and_start_from_the_first(shipped, mug, orientation):
    """``views`` > 1 averages more forward passes; the first view is the plain answer's frame."""
    from model.geometry.views import MAX_VIEWS

    points, truth = mug
    one = shipped.segment(points, 4, orientation)
    four = shipped.segment(points, 4, orientation, views=4)
    assert four.views == 4 and one.views == 1
    moved = np.abs(four.probability - one.probability)
    assert moved.max() > 1e-3  # more views change the probabilities...
    assert np.mean(four.labels == one.labels) > 0.97  # ...but not what the object is
    assert object_iou(four.labels, truth).mean > 0.85
    with pytest.raises(ValueError, match="views"):
        shipped.segment(points, 4, views=MAX_VIEWS + 1)


def test_the_evaluation_scores_exactly_what_the_service_answers(shipped, mug, knife):
    """graspseg-evaluate and POST /segment run the same Segmenter: identical labels per point."""
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings
    from model.data.dataset import Split
    from model.evaluation.evaluate import served_probabilities

    split = Split(
        points=np.stack([mug[0], knife[0]]).astype(np.float32),
        labels=np.stack([mug[1], knife[1]]).astype(np.uint8),
        class_ids=np.array([4, 3], dtype=np.uint8),
        seeds=np.zeros(2, dtype=np.int64),
        scales=np.ones(2, dtype=np.float32),
        params=[{}, {}],
    )
    evaluated = served_probabilities(shipped, split) > 0.5
    with TestClient(create_app(Settings(weights=DEFAULT_WEIGHTS, torch_threads=2))) as client:
        files = {"file": ("mug.ply", (EXAMPLES / "mug.ply").read_bytes())}
        mug_answer = client.post("/segment", data={"class_id": "mug"}, files=files).json()
        files = {"file": ("knife.npy", (EXAMPLES / "knife.npy").read_bytes())}
        knife_answer = client.post("/segment", data={"class_id": "knife"}, files=files).json()
    assert mug_answer["labels"] == evaluated[0].astype(int).tolist()
    assert knife_answer["labels"] == evaluated[1].astype(int).tolist()


def test_a_changed_card_value_changes_what_is_served(shipped, mug):
    """Settings come from the card, not code constants: the pose rule's weight and the
    neighbourhood method the card records are the ones the segmenter uses."""
    card = shipped.card.model_copy(deep=True)
    card.pose.likelihood_weight = 1e-6
    assert Segmenter(shipped.network, card).up_prior.weight == 1e-6
    assert shipped.up_prior.weight == shipped.card.pose.likelihood_weight
    # candidate 0 has the prior, candidate 4 the confidence: the weight decides between them
    probabilities = np.full((6, 64), 0.5)
    probabilities[4] = 0.999
    prior = Segmenter(shipped.network, card).up_prior
    counts = np.zeros((6, 3), dtype=np.int64)
    counts[:, 0] = 1000
    prior = type(prior)(counts, None, 1e-6)
    assert prior.choose(probabilities, 4) == 0
    assert type(prior)(counts, None, 300.0).choose(probabilities, 4) == 4
    knn = shipped.card.model_copy(deep=True)
    knn.neighbourhood.method = "knn"
    answer = Segmenter(shipped.network, knn).segment(mug[0], 4)
    assert answer.neighbourhood == "knn"
    assert not np.allclose(answer.probability, shipped.segment(mug[0], 4).probability, atol=1e-3)
    # the surface graph too; a card written before graphs were named meant the 3-D Delaunay one
    other = "delaunay" if shipped.graph == "tangent" else "tangent"
    graph = ModelCard.parse({**shipped.card.as_dict(), "neighbourhood": {"method": "mesh", "alpha": 2.0, "graph": other}})
    assert Segmenter(shipped.network, graph).graph == other
    changed = Segmenter(shipped.network, graph).segment(mug[0], 4).probability
    assert not np.array_equal(changed, shipped.segment(mug[0], 4).probability)
    assert ModelCard.parse({**shipped.card.as_dict(), "neighbourhood": {"method": "mesh"}}).neighbourhood.graph == "delaunay"


def test_the_cards_upsampling_fills_a_small_upload_and_answers_its_own_points(shipped, mug):
    """A 400-point upload is filled to 2,048 as the card says; every point gets its own answer,
    and a card written before ``upsample`` existed meant repeats."""
    points = mug[0][:: len(mug[0]) // 400][:400]
    recorded = {key: value for key, value in shipped.card.as_dict().items() if key != "upsample"}
    assert ModelCard.parse(recorded).upsample == "repeat"
    answers = {}
    for method in ("repeat", "interpolate"):
        answer = Segmenter(shipped.network, ModelCard.parse({**recorded, "upsample": method})).segment(points, 4)
        assert answer.labels.shape == (400,) and answer.probability.shape == (400,)
        answers[method] = answer.probability
    assert not np.allclose(answers["repeat"], answers["interpolate"], atol=1e-3)
    with pytest.raises(CardError, match="upsample"):
        ModelCard.parse({**recorded, "upsample": "nearest"})


@pytest.mark.parametrize("orientation", ["up", "any"])
def test_the_cards_fills_average_draws_of_a_small_upload_only(shipped, mug, orientation):
    """A class the card gives three fills is answered, for a 400-point upload, with the mean of
    three fills; the first is the one-fill answer, and each is the one-fill answer of its own
    draw. An upload of the network's count or more, and any other class, keep one fill."""
    points = mug[0][:: len(mug[0]) // 400][:400]
    if orientation == "any":
        points = points @ Rotation.random(random_state=5).as_matrix().T
    card = ModelCard.parse({**shipped.card.as_dict(), "fills": {"counts": {"mug": 3}}})
    served = Segmenter(shipped.network, card)
    one = Segmenter(shipped.network, shipped.card.model_copy(update={"fills": None})).segment(points, 4, orientation)
    three = served.segment(points, 4, orientation)
    assert (one.fills, three.fills) == (1, 3) and three.fill_probability.shape == (3, 400)
    # the same draw in a batch of three: equal to float32 rounding
    np.testing.assert_allclose(three.fill_probability[0], one.probability, atol=1e-4)
    np.testing.assert_allclose(three.probability, three.fill_probability.mean(axis=0), atol=1e-6)
    assert np.abs(three.fill_probability[1] - three.fill_probability[0]).max() > 1e-3  # another draw
    assert np.array_equal(three.labels, three.probability > 0.5)
    np.testing.assert_allclose(served.segment(points, 4, orientation, fills=1).probability, one.probability, atol=1e-6)
    assert served.segment(points, 0, orientation).fills == 1  # bottles get one
    assert served.segment(mug[0], 4, orientation).fills == 1  # 2,048 points or more: one
    assert Segmenter(shipped.network, card, max_fills=2).segment(points, 4, orientation).fills == 2  # a deployment's cap
    with pytest.raises(ValueError, match="fills"):
        served.segment(points, 4, fills=0)
    with pytest.raises(CardError, match="fills"):
        ModelCard.parse({**shipped.card.as_dict(), "fills": {"counts": {"cup": 3}}})
    with pytest.raises(CardError, match="fills"):
        ModelCard.parse({**shipped.card.as_dict(), "fills": {"counts": {"mug": 99}}})


def test_fills_give_the_same_labels_in_any_frame_and_unit(shipped, mug):
    """Each fill's draw depends on the points' count and distances only, so a small upload in
    millimetres, moved and turned about z, gets every label it gets in metres at rest."""
    points = mug[0][:: len(mug[0]) // 400][:400].astype(np.float64)
    served = Segmenter(shipped.network, ModelCard.parse({**shipped.card.as_dict(), "fills": {"counts": {"mug": 3}}}))
    turn = Rotation.from_euler("z", 131, degrees=True).as_matrix()
    moved = 1000.0 * (points @ turn.T + [0.7, -0.4, 0.2])
    assert np.array_equal(served.segment(points, 4).labels, served.segment(moved, 4).labels)


def test_the_cards_smoothing_is_applied_last_and_only_when_named(shipped, mug):
    """A card without ``postprocess.smoothing`` serves the network alone; with a rule, the served
    probabilities are that rule applied to the network's, over the mesh neighbourhood served."""
    from model.geometry.neighbourhood import neighbourhood
    from model.geometry.normalize import normalize_points, to_network_frame
    from model.geometry.smoothing import MeshSmoothing

    points, truth = mug
    card = shipped.card.model_copy(update={"postprocess": None})
    alone = Segmenter(shipped.network, card)
    assert alone.smoothing is None
    raw = alone.segment(points, 4)
    assert raw.smoothing is None
    rule = MeshSmoothing(k=10, blend=0.5, rounds=2)
    with_rule = ModelCard.parse({**card.as_dict(), "postprocess": {"smoothing": rule.as_card()}})
    smoothed = Segmenter(shipped.network, with_rule).segment(points, 4)
    assert smoothed.smoothing == rule
    unit = normalize_points(points, np.float64)[0]  # as the service normalises
    nb = neighbourhood(to_network_frame(unit), shipped.k, shipped.method, shipped.alpha, shipped.graph).indices
    np.testing.assert_allclose(smoothed.probability, rule.apply(raw.probability, nb), atol=1e-5)
    assert not np.allclose(smoothed.probability, raw.probability, atol=1e-3)
    assert object_iou(smoothed.labels, truth).mean > 0.85


def test_the_cards_logit_shift_comes_before_the_smoothing_and_only_for_its_class(shipped, mug):
    from model.threshold import LogitShift

    points, _ = mug
    card = shipped.card.model_copy(update={"postprocess": None})
    raw = Segmenter(shipped.network, card).segment(points, 4)
    shift = LogitShift({"mug": 1.0})
    shifted_card = ModelCard.parse({**card.as_dict(), "postprocess": {"logit_shift": {"offsets": shift.as_card()}}})
    served = Segmenter(shipped.network, shifted_card)
    mug_answer = served.segment(points, 4)
    assert mug_answer.logit_shift == 1.0
    np.testing.assert_allclose(mug_answer.probability, shift.apply(raw.probability, 4), atol=1e-5)
    assert mug_answer.labels.sum() >= raw.labels.sum()
    other = served.segment(points, 0)  # the same cloud sent as a bottle: no bottle offset, no change
    assert other.logit_shift == 0.0
    np.testing.assert_allclose(other.probability, Segmenter(shipped.network, card).segment(points, 0).probability, atol=1e-6)


def test_the_cards_cap_step_comes_last_in_the_network_frame_and_only_for_its_classes(shipped):
    from model.data.generate import sample_shape
    from model.geometry.cap_step import CapStep
    from model.geometry.normalize import normalize_points, to_network_frame

    bottle = sample_shape(0, 11)
    points = bottle.points.astype(np.float64) * bottle.scale + bottle.centre  # in metres, as a client sends it
    card = shipped.card.as_dict()
    rules = {k: v for k, v in card.get("postprocess", {}).items() if k != "cap_step"}
    without = Segmenter(shipped.network, ModelCard.parse({**card, "postprocess": rules}))
    rule = CapStep(("bottle",))
    served = Segmenter(shipped.network, ModelCard.parse({**card, "postprocess": {**rules, "cap_step": rule.as_card()}}))
    raw, answer = without.segment(points, 0), served.segment(points, 0)
    assert answer.cap_step and not raw.cap_step
    framed = to_network_frame(normalize_points(points, np.float64)[0])  # 2,048 points: sent as they are
    np.testing.assert_array_equal(answer.labels, rule.apply(raw.probability, framed, 0) > 0.5)
    np.testing.assert_array_equal(answer.labels, (answer.probability > 0.5).astype(np.uint8))
    assert (answer.labels != raw.labels).any()  # this bottle's edge is moved, and nearer the truth
    assert object_iou(answer.labels, bottle.labels).mean > object_iou(raw.labels, bottle.labels).mean
    mug = served.segment(points, 4)  # the same cloud sent as a mug: no rule
    assert not mug.cap_step
    np.testing.assert_allclose(mug.probability, without.segment(points, 4).probability, atol=1e-6)


def test_the_cards_end_check_comes_after_the_end_segment_and_only_for_its_classes(shipped):
    from model.data.generate import sample_shape
    from model.geometry.end_check import EndCheck
    from model.geometry.normalize import normalize_points, to_network_frame

    knife = sample_shape(3, 2)
    points = knife.points.astype(np.float64) * knife.scale + knife.centre  # in metres, as a client sends it
    card = shipped.card.as_dict()
    # the end segment before it, and no width step after it, which would move the edge it draws
    rules = {k: v for k, v in card.get("postprocess", {}).items() if k not in ("end_check", "width_step")}
    assert "end_segment" in rules
    without = Segmenter(shipped.network, ModelCard.parse({**card, "postprocess": rules}))
    raw = without.segment(points, 3)

    def served_with(rule: EndCheck) -> Segmenter:
        return Segmenter(shipped.network, ModelCard.parse({**card, "postprocess": {**rules, "end_check": rule.as_card()}}))

    # margin and ratio 1: any surplus of points decides alone, and on this knife it points at the
    # blade's end (the test shows where the rule runs; bench/end_rules.py which settings pay)
    rule = EndCheck(("knife",), margin=1.0, tail=0.1, ratio=1.0)
    answer = served_with(rule).segment(points, 3)
    assert answer.end_check and not raw.end_check
    framed = to_network_frame(normalize_points(points, np.float64)[0])  # 2,048 points: sent as they are
    np.testing.assert_array_equal(answer.labels, rule.apply(raw.probability, framed, 3) > 0.5)
    assert (answer.labels != raw.labels).any() and answer.labels.sum() == raw.labels.sum()
    # the default margin: the network is sure of this generated knife's end, which stays
    np.testing.assert_array_equal(served_with(EndCheck(("knife",))).segment(points, 3).labels, raw.labels)
    scissors = served_with(rule).segment(points, 5)  # the same cloud sent as scissors: no rule
    assert not scissors.end_check
    np.testing.assert_allclose(scissors.probability, without.segment(points, 5).probability, atol=1e-6)


def test_the_cards_width_step_comes_after_the_end_check_and_only_for_its_classes(shipped):
    from model.data.generate import sample_shape
    from model.geometry.end_check import EndCheck
    from model.geometry.normalize import normalize_points, to_network_frame
    from model.geometry.width_step import WidthStep

    knife = sample_shape(3, 2)
    points = knife.points.astype(np.float64) * knife.scale + knife.centre
    card = shipped.card.as_dict()
    check = EndCheck(("knife",), margin=1.0, tail=0.1, ratio=1.0)  # it moves this knife's part (the end check's test)
    rules = {k: v for k, v in card.get("postprocess", {}).items() if k != "width_step"} | {"end_check": check.as_card()}
    without = Segmenter(shipped.network, ModelCard.parse({**card, "postprocess": rules}))
    rule = WidthStep(("knife",))
    served = Segmenter(shipped.network, ModelCard.parse({**card, "postprocess": {**rules, "width_step": rule.as_card()}}))
    raw, answer = without.segment(points, 3), served.segment(points, 3)
    assert answer.width_step and not raw.width_step
    framed = to_network_frame(normalize_points(points, np.float64)[0])  # 2,048 points: sent as they are
    np.testing.assert_array_equal(answer.labels, rule.apply(raw.probability, framed, 3) > 0.5)
    assert (answer.labels != raw.labels).any()  # the edge moves at the end the check chose
    scissors = served.segment(points, 5)  # the same cloud sent as scissors: no rule
    assert not scissors.width_step
    np.testing.assert_allclose(scissors.probability, without.segment(points, 5).probability, atol=1e-6)


def test_the_cards_guard_step_comes_after_the_width_step_and_only_for_its_classes(shipped):
    from model.geometry.guard_step import GuardStep
    from model.geometry.normalize import normalize_points, to_network_frame

    # a toy knife in metres, 0.24 long: a handle 0.016 high and 0.008 thick, a guard 0.08 high from
    # x = -0.035 to -0.025, a blade 0.024 high and 0.002 thick
    rng = np.random.default_rng(7)
    x = rng.uniform(-0.12, 0.12, 2048)
    height = np.where(x < -0.035, 0.016, np.where(x < -0.025, 0.08, 0.024))
    thickness = np.where(x < -0.025, 0.004, 0.001)
    points = np.column_stack([x, rng.uniform(-0.5, 0.5, 2048) * height, rng.uniform(-1, 1, 2048) * thickness]) + [0.4, -0.2, 0.05]
    card = shipped.card.as_dict()
    # the shipped network stops this handle at the guard; a large logit shift carries the part over
    # it, as the network does on real knives (the test shows where the rule runs; bench/end_rules.py
    # which settings pay)
    rules = {k: v for k, v in card.get("postprocess", {}).items() if k != "guard_step"}
    rules["logit_shift"] = {**rules["logit_shift"], "offsets": {**rules["logit_shift"]["offsets"], "knife": 4.0}}
    without = Segmenter(shipped.network, ModelCard.parse({**card, "postprocess": rules}))
    rule = GuardStep(("knife",), factor=1.5)
    served = Segmenter(shipped.network, ModelCard.parse({**card, "postprocess": {**rules, "guard_step": rule.as_card()}}))
    raw, answer = without.segment(points, 3), served.segment(points, 3)
    assert answer.guard_step and not raw.guard_step
    framed = to_network_frame(normalize_points(points, np.float64)[0])  # 2,048 points: sent as they are
    np.testing.assert_array_equal(answer.labels, rule.apply(raw.probability, framed, 3) > 0.5)
    ends = [points[labels.astype(bool), 0].max() - 0.4 for labels in (raw.labels, answer.labels)]  # where the part ends
    assert ends[0] > -0.025 and -0.036 < ends[1] < -0.025  # carried over the guard, then cut back to it
    scissors = served.segment(points, 5)  # the same cloud sent as scissors: no rule
    assert not scissors.guard_step
    np.testing.assert_allclose(scissors.probability, without.segment(points, 5).probability, atol=1e-6)


def test_the_cards_end_segment_comes_after_the_smoothing_and_only_for_its_classes(shipped, knife):
    from model.geometry.end_segment import EndSegment

    points, truth = knife
    card = shipped.card.as_dict()
    rules = {k: v for k, v in card.get("postprocess", {}).items() if k != "end_segment"}
    without = ModelCard.parse({**card, "postprocess": rules})
    raw = Segmenter(shipped.network, without).segment(points, 3)
    with_rule = ModelCard.parse({**card, "postprocess": {**rules, "end_segment": {"classes": ["knife"]}}})
    served = Segmenter(shipped.network, with_rule)
    answer = served.segment(points, 3)
    assert answer.end_segment and answer.labels.sum() == raw.labels.sum()
    np.testing.assert_array_equal(answer.labels, (answer.probability > 0.5).astype(np.uint8))
    # the example knife has all its points sent (no resampling), so the rule on the received points is the rule served
    np.testing.assert_array_equal(answer.labels, EndSegment(("knife",)).apply(raw.probability, points, 3) > 0.5)
    assert object_iou(answer.labels, truth).mean > 0.85
    other = served.segment(points, 5)  # the same cloud sent as scissors: no rule
    assert not other.end_segment
    np.testing.assert_allclose(other.probability, Segmenter(shipped.network, without).segment(points, 5).probability, atol=1e-6)


def test_the_service_finds_the_pose_with_the_share_rule(shipped):
    """orientation=any passes over candidates whose graspable share is outside the class's training
    range (docs/pose.md): the rule validation chose, which also mended real knives."""
    assert shipped.up_prior.share_range is not None and shipped.up_prior.share_range.shape == (6, 2)
    mug = 4
    low, high = shipped.up_prior.share_range[mug]
    probabilities = np.full((6, 1000), 0.3)
    probabilities[4] = 0.001  # the most confident, and the prior's favourite axis, but nothing graspable
    inside = int(round(1000 * (low + high) / 2))
    probabilities[0, :inside] = 0.9  # a believable handle share, less confidently
    assert shipped.up_prior.choose(probabilities, mug) == 0
    without = type(shipped.up_prior)(shipped.up_prior.rank_counts, None, shipped.up_prior.weight)
    assert without.choose(probabilities, mug) == 4


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_units_translation_and_yaw_do_not_change_a_single_label(shipped, mug, knife, seed):
    """A cloud in millimetres, a metre away, at any yaw, gets the labels it gets in metres at rest."""
    from model.data.protocols import yaw_rotation

    rng = np.random.default_rng(seed)
    # a sparse upload too: the service repeats its points up to 2,048, and each must keep its own label
    # and a knife on its edge, which the card lays flat by its own axes (model.geometry.pose.LieFlatRule)
    on_edge = knife[0] @ Rotation.from_euler("x", 90, degrees=True).as_matrix().T
    for points, class_id in ((mug[0], 4), (knife[0], 3), (knife[0][::4], 3), (on_edge, 3)):
        metres = points.astype(np.float64) * 0.1  # the examples are in the unit sphere
        base = shipped.segment(metres, class_id)
        moved = (metres @ yaw_rotation(rng).T + rng.uniform(-1.0, 1.0, 3)) * 1000.0
        answer = shipped.segment(moved, class_id)
        np.testing.assert_array_equal(answer.labels, base.labels)
        np.testing.assert_allclose(answer.probability, base.probability, atol=1e-6)  # float32 rounding only


def test_a_knife_in_an_unknown_pose_rests_on_its_flat_side_however_sure_the_labels_on_its_edge(shipped):
    """The card weighs a knife's up axis by the prior alone (docs/model.md): the labels of a knife
    turned onto its edge can look surer than those of the knife lying flat, most on real voxel
    knives, and the one weight the other classes use would follow them."""
    knife, mug = 3, 4
    probabilities = np.full((6, 1000), 0.3)
    probabilities[:, :400] = 0.7  # every candidate calls a believable 40 % of the points handle
    probabilities[2:, :400], probabilities[2:, 400:] = 0.999, 0.001  # the edge candidates, far surer
    assert shipped.up_prior.weight_for(knife) < shipped.up_prior.weight_for(mug)
    assert shipped.up_prior.choose(probabilities, knife) in (0, 1)  # the thinnest axis, up or down
    assert shipped.up_prior.choose(probabilities, knife, weight=shipped.up_prior.weight) >= 2


@pytest.mark.parametrize("seed", [0, 1])
def test_a_mug_in_an_unknown_pose_is_turned_upright_along_its_body_axis(shipped, mug, seed):
    """The card finds a mug's up axis as its body's axis (docs/pose.md): the example mug's handle
    tilts its principal axes well off its up axis, and a principal candidate keeps that tilt."""
    points, truth = mug
    assert "mug" in shipped.up_prior.body_axis.classes
    turn = Rotation.random(random_state=seed).as_matrix()
    seg = shipped.segment((points @ turn.T).astype(np.float32), 4, orientation="any")
    assert abs(np.dot(seg.up, turn @ [0, 0, 1])) > np.cos(np.radians(5))
    assert object_iou(seg.labels, truth).mean > 0.85


@pytest.mark.parametrize("degrees", [90, -70])
def test_a_knife_sent_up_but_standing_on_its_edge_is_laid_flat_and_segmented(shipped, knife, degrees):
    """A knife rests on its flat side, as the network learnt it; one sent z-up standing on its
    edge (in a block, or a voxel map in its grid's own axes) is laid flat first by the card's
    ``pose.lie_flat``, and one lying flat keeps the up it was sent with."""
    points, truth = knife
    assert "knife" in shipped.up_prior.lie_flat.classes
    turn = Rotation.from_euler("x", degrees, degrees=True).as_matrix()
    seg = shipped.segment((points @ turn.T).astype(np.float32), 3)
    assert abs(np.dot(seg.up, turn @ [0, 0, 1])) > np.cos(np.radians(5))
    assert object_iou(seg.labels, truth).mean > 0.85
    assert shipped.segment(points, 3).up == (0.0, 0.0, 1.0)


def test_a_card_naming_an_unknown_body_axis_class_is_refused(shipped):
    card = shipped.card.as_dict()
    card["pose"]["body_axis"] = {"classes": ["cup"], "max_ratio": 0.75, "neighbours": 40}
    with pytest.raises(CardError, match="unknown classes"):
        ModelCard.parse(card)


@pytest.mark.parametrize("orientation", ["up", "any"])
def test_a_request_runs_its_frames_one_a_pass_with_the_labels_of_one_batch(shipped, mug, orientation):
    """Fills, views and up candidates go through the network one frame a pass (FRAMES_PER_PASS,
    faster and lighter on CPU: bench/passes.py); all in one pass gives the same answer to float32
    rounding. ``per_pass`` below 1 is refused."""
    points = mug[0][:: len(mug[0]) // 400][:400]
    card = ModelCard.parse({**shipped.card.as_dict(), "fills": {"counts": {"mug": 3}}})
    batch_sizes: list[int] = []

    def recording(pts, cls, nbr):
        batch_sizes.append(int(pts.shape[0]))
        return shipped.network(pts, cls, nbr)

    served = Segmenter(shipped.network, card, recording)
    each = served.segment(points, 4, orientation, views=2)
    candidates = len(served.up_prior.candidates(served.sample(points)[1], 4)) if orientation == "any" else 1
    frames = 3 * 2 + candidates - 1  # fills x views, and the up candidates not kept (two along a mug's body axis)
    assert FRAMES_PER_PASS == 1 and batch_sizes == [1] * frames
    together = Segmenter(shipped.network, card, frames_per_pass=frames).segment(points, 4, orientation, views=2)
    gap = np.abs(each.fill_probability - together.fill_probability)
    assert np.median(gap) < 1e-5 and gap.max() < 0.2  # feature-space k-NN near-ties move a few points (README)
    assert (each.labels != together.labels).mean() < 0.01
    with pytest.raises(ValueError, match="per_pass"):
        graspable_probability(shipped.network, np.zeros((2, 8, 3), np.float32), np.array([0]), np.zeros((1, 8, 2)), 0)
    with pytest.raises(ValueError, match="frames_per_pass"):
        Segmenter(shipped.network, card, frames_per_pass=0)
