"""Property-based fuzzing of the reader: it returns points or raises PointCloudError, nothing else."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from model.io.errors import PointCloudError
from model.io.pointcloud import read_labels, read_point_cloud, write_npy, write_ply

SEEDS = [
    write_ply(np.random.default_rng(0).normal(size=(40, 3)), np.arange(40) % 2),
    write_ply(np.random.default_rng(1).normal(size=(40, 3)), np.arange(40) % 2, binary=False),
    write_npy(np.random.default_rng(2).normal(size=(40, 3))),
    b"0 0 0 1\n1 0 0 0\n0 1 0 1\n",
]
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _read(data: bytes) -> None:
    try:
        cloud = read_point_cloud(data, "fuzz", max_points=10_000)
    except PointCloudError as exc:
        assert exc.kind in ("unsupported_format", "malformed", "invalid_points", "too_many_points", "invalid_labels")
        return
    assert cloud.points.ndim == 2 and cloud.points.shape[1] == 3 and np.isfinite(cloud.points).all()
    assert cloud.labels is None or len(cloud.labels) == len(cloud.points)


@FUZZ
@given(st.binary(max_size=2000))
def test_random_bytes(data):
    _read(data)


@FUZZ
@given(st.sampled_from(SEEDS), st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 255)), max_size=8), st.integers(0, 4000))
def test_mutated_valid_files(seed, flips, cut):
    data = bytearray(seed)
    for pos, value in flips:
        data[pos % len(data)] = value
    _read(bytes(data[: max(1, len(data) - cut % len(data))]))


@FUZZ
@given(st.binary(max_size=500))
def test_label_files(data):
    try:
        labels = read_labels(data)
    except PointCloudError:
        return
    assert labels.ndim == 1
