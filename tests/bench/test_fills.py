"""bench/fills.py is a script that nothing else calls: this keeps its scoring and its rule from
breaking unseen."""

import numpy as np

from model.classes import CLASSES
from model.evaluation.protocols import LabelledObject, sent_objects
from model.inference import Segmenter
from model.metrics import object_iou
from tests.bench import load_bench


def _cup(seed: int) -> LabelledObject:
    """A 900-point sphere whose top cap is graspable: small enough to be filled up when sparse."""
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(900, 3))
    points /= np.linalg.norm(points, axis=1, keepdims=True) * 20
    labels = (points[:, 2] > 0.03).astype(np.uint8)
    return LabelledObject(4, points, labels, points, labels)


def test_each_fill_count_scores_the_first_fills_of_one_served_call(random_weights):
    fills = load_bench("fills")
    segmenter = Segmenter.from_file(random_weights)
    objects = [_cup(0), _cup(1)]
    scores = fills.scored(segmenter, objects, "sparse")
    assert sorted(scores) == sorted(fills.COUNTS)
    for miou, end in scores.values():
        assert set(miou) == {"mug"} and 0 <= miou["mug"] <= 100 and 0 <= end["mug"] <= 100
    # one fill is what a card with one fill serves
    sent = sent_objects(segmenter, objects, "sparse", progress=False, fills=1)
    one = [object_iou(seg.labels, cloud.labels).mean for _, cloud, seg in sent]
    assert np.isclose(scores[1][0]["mug"], 100 * np.mean(one), atol=1e-6)


def test_a_class_gets_the_fewest_fills_near_the_best_and_one_unless_they_gain():
    fills = load_bench("fills")
    gains = {1: 90.0, 2: 91.0, 3: 91.05, 4: 91.1, 6: 91.2, 8: 91.2}  # 2 is within the margin of the best
    flat = {n: 90.0 + 0.1 * (n > 1) for n in fills.COUNTS}  # gains less than the margin
    ends = {c.name: 100.0 for c in CLASSES}
    by_count = {n: ({c.name: (gains[n] if c.name == "mug" else flat[n]) for c in CLASSES}, ends) for n in fills.COUNTS}
    table = {"sparse": by_count, "voxel": by_count}
    chosen = fills.suggested(table)
    assert chosen["mug"] == 2 and all(chosen[c.name] == 1 for c in CLASSES if c.name != "mug")
