import numpy as np

from model.geometry.profile_step import MIN_POINTS, slice_medians, slice_stds, step_edge


def test_slice_statistics_agree_with_numpy_slice_by_slice():
    values = np.random.default_rng(0).normal(size=50)
    starts, stops = np.array([0, 3, 10, 40]), np.array([5, 4, 30, 50])
    np.testing.assert_allclose(slice_medians(values, starts, stops), [np.median(values[a:b]) for a, b in zip(starts, stops, strict=True)])
    np.testing.assert_allclose(
        slice_stds(values, starts, stops), [values[a:b].std() for a, b in zip(starts, stops, strict=True)], atol=1e-12
    )


def _means(values: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    return np.array([values[a:b].mean() for a, b in zip(starts, stops, strict=True)])


def test_the_edge_is_where_the_statistic_steps_up_most_and_none_where_it_never_does():
    along = np.random.default_rng(1).permutation(np.linspace(0.0, 1.0, 101))  # in no order
    values = np.where(along >= 0.6, 2.0, 1.0)  # steps up at 0.6
    assert step_edge(along, values, 0.55, 0.1, 0.05, _means) == 0.6
    assert step_edge(along, -values, 0.55, 0.1, 0.05, _means) is None  # it only steps down
    assert step_edge(along, values, 0.2, 0.1, 0.05, _means) is None  # the step is out of the window
    # a median's step is as large at a few heights below the edge: the lowest of them is taken
    assert 0.6 - 0.05 < step_edge(along, values, 0.55, 0.1, 0.05, slice_medians) <= 0.6
    few = along[: 2 * MIN_POINTS - 1]
    assert step_edge(few, few, 0.02, 1.0, 1.0, slice_medians) is None  # too few points each side
