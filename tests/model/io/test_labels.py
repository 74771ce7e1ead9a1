import numpy as np
import pytest

from model.io.errors import PointCloudError
from model.io.labels import graspable_flags


def test_flags_and_part_ids():
    assert graspable_flags(np.array([0, 1, 1]), 4).tolist() == [0, 1, 1]
    assert graspable_flags(np.array([8, 9, 9]), 4).tolist() == [0, 1, 1]


@pytest.mark.parametrize("values", [[0, 2], [10, 11], [-1, 0], [5]])
def test_out_of_range(values):
    with pytest.raises(PointCloudError) as info:
        graspable_flags(np.array(values), 4)
    assert info.value.kind == "invalid_labels"
