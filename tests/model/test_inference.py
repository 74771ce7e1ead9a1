"""The shipped weights on the repo's examples, the request path without HTTP."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from model.inference import Segmenter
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
def test_served_views_are_what_the_evaluation_measures(shipped, mug, orientation):
    """The service and graspseg-evaluate --views must average the same views the same way."""
    from model.evaluation.predict import predict_graspable
    from model.geometry.neighbourhood import neighbourhood
    from model.geometry.normalize import normalize_points, to_network_frame
    from model.geometry.pose import candidate_frames
    from model.geometry.views import MAX_VIEWS, served_views

    points, truth = mug
    assert len(points) == shipped.points  # no resampling, so both see the same cloud
    seg = shipped.segment(points, 4, orientation, views=4)
    unit = normalize_points(points)[0]
    # the frame the service meshes in: the triangulation's ties can fall differently in another
    first = to_network_frame(unit) if orientation == "up" else candidate_frames(unit)[0][0]
    nb = neighbourhood(first, shipped.k, shipped.method, shipped.alpha).indices
    prior = shipped.up_prior if orientation == "any" else None
    expected = predict_graspable(
        shipped.network, unit[None], np.array([4]), nb[None], up_prior=prior, views=served_views(4), smoothing=shipped.smoothing
    )[0]
    assert seg.views == 4
    # float32 sums run in another batch shape differ by about 1e-6 at the median, and a feature-space
    # k-NN near-tie can move a point or two by a few thousandths (one of 2,048 by 0.0057 with run 8's
    # weights); one view too few or too many moves 8-13% of the points by over 1e-3, some by 0.13-0.22.
    off = np.abs(seg.probability - expected)
    assert np.mean(off > 1e-3) <= 0.005 and off.max() < 0.05, (np.mean(off > 1e-3), off.max())
    assert object_iou(seg.labels, truth).mean > 0.85 or orientation == "any"
    with pytest.raises(ValueError, match="views"):
        shipped.segment(points, 4, views=MAX_VIEWS + 1)


def test_the_cards_smoothing_is_applied_last_and_only_when_named(shipped, mug):
    """A card without ``postprocess.smoothing`` serves the network alone; with a rule, the served
    probabilities are that rule applied to the network's, over the mesh neighbourhood served."""
    from model.geometry.neighbourhood import neighbourhood
    from model.geometry.normalize import normalize_points, to_network_frame
    from model.geometry.smoothing import MeshSmoothing

    points, truth = mug
    card = {key: value for key, value in shipped.card.items() if key != "postprocess"}
    alone = Segmenter(shipped.network, card)
    assert alone.smoothing is None
    raw = alone.segment(points, 4)
    assert raw.smoothing is None
    rule = MeshSmoothing(k=10, blend=0.5, rounds=2)
    smoothed = Segmenter(shipped.network, {**card, "postprocess": {"smoothing": rule.as_card()}}).segment(points, 4)
    assert smoothed.smoothing == rule
    nb = neighbourhood(to_network_frame(normalize_points(points)[0]), shipped.k, shipped.method, shipped.alpha).indices
    np.testing.assert_allclose(smoothed.probability, rule.apply(raw.probability, nb), atol=1e-5)
    assert not np.allclose(smoothed.probability, raw.probability, atol=1e-3)
    assert object_iou(smoothed.labels, truth).mean > 0.85


def test_the_service_finds_the_pose_with_the_share_rule(shipped):
    """orientation=any passes over candidates whose graspable share is outside the class's training
    range (docs/pose.md): the rule validation chose, which also mended real knives."""
    assert shipped.up_prior.share_range is not None and shipped.up_prior.share_range.shape == (6, 2)
