import numpy as np
import pytest

from model.metrics import object_iou, object_ious, summarize


def test_perfect_and_inverted():
    truth = np.array([0, 0, 1, 1])
    assert object_iou(truth, truth).mean == 1.0
    assert object_iou(1 - truth, truth).mean == 0.0


def test_hand_computed():
    pred = np.array([1, 1, 0, 0, 0])
    truth = np.array([1, 0, 0, 0, 1])
    iou = object_iou(pred, truth)
    assert iou.graspable == pytest.approx(1 / 3)  # {0} / {0,1,4}
    assert iou.non_graspable == pytest.approx(2 / 4)  # {2,3} / {1,2,3,4}
    assert iou.mean == pytest.approx((1 / 3 + 0.5) / 2)


def test_empty_part_counts_one():
    nothing = np.zeros(6, dtype=int)
    iou = object_iou(nothing, nothing)
    assert iou.graspable == 1.0 and iou.non_graspable == 1.0


def test_all_non_graspable_floor():
    truth = np.array([0] * 94 + [1] * 6)
    iou = object_iou(np.zeros(100), truth)
    assert iou.graspable == 0.0 and iou.mean == pytest.approx(0.47)


def test_summary_means_over_objects_then_classes():
    per_object = np.array([1.0, 0.5, 0.2])
    scores = summarize(per_object, np.array([0, 0, 1]))
    assert scores.per_class == {"bottle": 75.0, "eyeglasses": pytest.approx(20.0)}
    assert scores.gmiou == pytest.approx(47.5)
    assert object_ious(np.array([[1, 0]]), np.array([[1, 0]])).tolist() == [1.0]


def test_shape_mismatch():
    with pytest.raises(ValueError):
        object_iou(np.zeros(3), np.zeros(4))
