"""bench/tta.py's choice of one view per object, on hand-made probabilities."""

import numpy as np

from tests.bench import load_bench


def test_the_view_furthest_from_one_half_is_chosen_per_object():
    tta = load_bench("tta")
    # two views, two objects of two points: object 0 is surer in view 1, object 1 in view 0
    probabilities = np.array([[[0.5, 0.6], [0.9, 0.1]], [[0.0, 1.0], [0.6, 0.5]]])
    chosen = tta.most_confident(probabilities)
    np.testing.assert_array_equal(chosen, [[0.0, 1.0], [0.9, 0.1]])


def test_one_view_is_itself():
    tta = load_bench("tta")
    probabilities = np.random.default_rng(0).uniform(size=(1, 3, 5))
    np.testing.assert_array_equal(tta.most_confident(probabilities), probabilities[0])
