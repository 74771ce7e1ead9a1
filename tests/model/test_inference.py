"""The shipped weights on the repo's example mug, the request path without HTTP."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from model.inference import Segmenter
from model.io.pointcloud import read_point_cloud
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


def test_upright_mug_is_segmented(shipped, mug):
    points, truth = mug
    assert object_iou(shipped.segment(points, 4).labels, truth).mean > 0.85


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_mug_in_an_unknown_pose_is_turned_upright_and_segmented(shipped, mug, seed):
    points, truth = mug
    turn = Rotation.random(random_state=seed).as_matrix()
    turned = (points @ turn.T).astype(np.float32)
    seg = shipped.segment(turned, 4, orientation="any")
    assert object_iou(seg.labels, truth).mean > 0.85
    # a principal axis: on this mug (variances within 25% of each other) 23 degrees off its true up,
    # within what the network copes with
    assert np.dot(seg.up, turn @ [0, 0, 1]) > np.cos(np.radians(30))


def test_unknown_orientation_value_is_refused(shipped, mug):
    with pytest.raises(ValueError, match="orientation"):
        shipped.segment(mug[0], 4, orientation="sideways")
