from dataclasses import replace

import numpy as np
import pytest

from model.classes import resolve_class
from model.data.generate import sample_shape
from model.evaluation import protocols
from model.inference import Segmenter


def _objects(names: tuple[str, ...]) -> list[protocols.LabelledObject]:
    out = []
    for name in names:
        class_id = resolve_class(name).id
        shape = sample_shape(class_id, 3)
        metres = shape.points.astype(np.float64) * 0.1
        out.append(protocols.LabelledObject(class_id, metres, shape.labels, metres, shape.labels))
    return out


class Recording(Segmenter):
    """The served segmenter, noting the views each call asked for."""

    asked: list[int]

    def segment(self, points, class_id, orientation="up", views=1, fills=None):
        self.asked.append(views)
        return super().segment(points, class_id, orientation, views, fills)


@pytest.fixture(scope="module")
def segmenter(random_weights) -> Recording:
    base = Segmenter.from_file(random_weights)
    recording = Recording(base.network, base.card)
    recording.asked = []
    return recording


@pytest.mark.parametrize("protocol", ["tabletop", "sparse", "voxel"])
def test_a_protocol_scores_each_class_sent(segmenter, protocol):
    objects = _objects(("mug", "knife"))
    result = protocols.score_protocol(segmenter, objects, protocol, progress=False)
    assert set(result.scores.per_class) == {"mug", "knife"} == set(result.end_accuracy)
    assert all(0.0 <= v <= 100.0 for v in result.end_accuracy.values())
    assert all(0.0 <= v <= 100.0 for v in result.scores.per_class.values())


def test_views_reach_the_served_path(segmenter):
    segmenter.asked.clear()
    objects = _objects(("mug",))
    one = protocols.score_protocol(segmenter, objects, "tabletop", progress=False)
    three = protocols.score_protocol(segmenter, objects, "tabletop", progress=False, views=3)
    assert segmenter.asked == [1, 3]
    assert one.scores.per_class.keys() == three.scores.per_class.keys()


def test_the_served_path_ignores_units_translation_and_yaw(segmenter):
    same, total, worst = protocols.frame_invariance(segmenter, _objects(("bottle", "scissors")), turns=2)
    assert (same, total, worst) == (4, 4, 1.0)


def test_an_object_sent_from_a_subset_gets_the_cloud_it_gets_in_the_whole_set(segmenter):
    """A bench that sends one class's objects sends each the cloud the evaluation sends it."""
    objects = [replace(obj, number=i) for i, obj in enumerate(_objects(("mug", "knife")))]
    whole = [cloud for _, cloud, _ in protocols.sent_objects(segmenter, objects, "single_view", progress=False)]
    alone = [cloud for _, cloud, _ in protocols.sent_objects(segmenter, objects[1:], "single_view", progress=False)]
    np.testing.assert_array_equal(alone[0].points, whole[1].points)
    unnumbered = [replace(obj, number=None) for obj in objects[1:]]  # its place in the list sent instead
    first = next(protocols.sent_objects(segmenter, unnumbered, "single_view", progress=False))[1]
    assert first.points.shape != whole[1].points.shape or not np.array_equal(first.points, whole[1].points)


def test_sent_objects_sends_the_same_cloud_for_the_same_seed(segmenter):
    objects = _objects(("mug", "knife"))
    first = list(protocols.sent_objects(segmenter, objects, "single_view", progress=False))
    again = list(protocols.sent_objects(segmenter, objects, "single_view", progress=False))
    other = list(protocols.sent_objects(segmenter, objects, "single_view", seed=7, progress=False))
    assert [obj.class_id for obj, _, _ in first] == [obj.class_id for obj in objects]
    for (_, cloud, seg), (_, cloud_again, _), (_, cloud_other, _) in zip(first, again, other, strict=True):
        assert len(seg.labels) == len(cloud.labels) == len(cloud.points) < len(objects[0].points)
        np.testing.assert_array_equal(cloud.points, cloud_again.points)
        assert cloud_other.points.shape != cloud.points.shape or not np.array_equal(cloud_other.points, cloud.points)
