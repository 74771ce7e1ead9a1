"""bench/visible_parts.py's groups of objects by how many graspable points they still show."""

import numpy as np
import pytest

from model.classes import resolve_class
from model.data.generate import sample_shape
from model.evaluation.protocols import LabelledObject
from model.inference import Segmenter
from tests.bench import load_bench


def test_the_groups_are_named_by_the_counts_they_hold():
    visible = load_bench("visible_parts")
    assert visible.bucket_names([0, 5, 20]) == ["0", "1-5", "6-20", "over 20"]
    assert visible.bucket_names([2, 9]) == ["0-2", "3-9", "over 9"]
    # np.digitize with right=True puts a count in the group whose upper end it does not pass
    assert np.digitize([0, 1, 5, 6, 20, 21], [0, 5, 20], right=True).tolist() == [0, 1, 1, 2, 2, 3]


@pytest.fixture(scope="module")
def segmenter(random_weights) -> Segmenter:
    return Segmenter.from_file(random_weights)


def test_a_whole_mug_shows_its_handle_and_an_unlabelled_one_shows_nothing(segmenter):
    visible = load_bench("visible_parts")
    mug = resolve_class("mug").id
    shape = sample_shape(mug, 3)
    metres = shape.points.astype(np.float64) * 0.1
    whole = LabelledObject(mug, metres, shape.labels, metres, shape.labels)
    bare = np.zeros_like(shape.labels)
    unlabelled = LabelledObject(mug, metres, bare, metres, bare)
    table = visible.visible_table(segmenter, {"whole": [whole], "bare": [unlabelled]}, "tabletop", [0, 5, 20], [mug])
    rows = {line.split(" | ")[0].strip("| "): line for line in table.splitlines()[2:]}
    assert set(rows) == {"whole", "bare"}
    assert " | 0 %, – | 0 %, – | 0 %, – | 100 %, " in rows["whole"]
    assert " | 100 %, " in rows["bare"] and rows["bare"].count("0 %, –") == 3
    assert rows["bare"].endswith(" | – |")  # nothing above 5 points to score
