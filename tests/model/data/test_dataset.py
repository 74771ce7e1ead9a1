import hashlib

import numpy as np
import pytest

from model.classes import resolve_class
from model.data.dataset import (
    SENSOR_KINDS,
    VARIANTS,
    build_dataset,
    dense_sample,
    graspable_share_table,
    load_split,
    make_variant,
    sensor_cloud,
    split_assignment,
)


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_same_seed_gives_identical_files(tmp_path):
    build_dataset(tmp_path / "a", seed=3, per_class=7, variants=False)
    build_dataset(tmp_path / "b", seed=3, per_class=7, variants=False)
    for name in ("train.npz", "val.npz", "test.npz"):
        assert _digest(tmp_path / "a" / name) == _digest(tmp_path / "b" / name)
    build_dataset(tmp_path / "c", seed=4, per_class=7, variants=False)
    assert _digest(tmp_path / "a" / "train.npz") != _digest(tmp_path / "c" / "train.npz")


def test_too_small_a_data_set_is_refused():
    import pytest

    with pytest.raises(ValueError, match="at least 7"):
        split_assignment(0, 4)


def test_split_is_70_15_15_per_class():
    parts = split_assignment(0, 200)
    assert [len(parts[s]) for s in ("train", "val", "test")] == [840, 180, 180]
    everything = parts["train"] + parts["val"] + parts["test"]
    assert len(set(everything)) == 1200


def test_files_round_trip_and_share_table(tmp_path):
    build_dataset(tmp_path, seed=0, per_class=7, variants=False)
    split = load_split(tmp_path / "train.npz")
    assert split.points.dtype == np.float32 and split.labels.dtype == np.uint8
    assert len(split.params) == len(split) and len(split.params[0]) >= 6
    rows = graspable_share_table(split)
    assert len(rows) == 6 and all(0 < lo <= mean <= hi < 1 for _, mean, lo, hi in rows)
    part = split.take(np.array([5, 0]))
    assert len(part) == 2 and part.params == [split.params[5], split.params[0]]
    assert np.array_equal(part.points[0], split.points[5]) and part.seeds[1] == split.seeds[0]
    assert part.fingerprint() != split.fingerprint()


def test_variants_are_deterministic_and_perturbed(tmp_path):
    build_dataset(tmp_path, seed=0, per_class=7, variants=False)
    test = load_split(tmp_path / "test.npz")
    for name in VARIANTS:
        a, b = make_variant(name, test), make_variant(name, test)
        assert np.array_equal(a.points, b.points), name
        assert a.points.shape == test.points.shape and not np.array_equal(a.points, test.points), name
        assert np.allclose(np.linalg.norm(a.points, axis=2).max(axis=1), 1.0, atol=0.1) or name.startswith("noise")


@pytest.mark.parametrize("kind", SENSOR_KINDS)
def test_every_sensor_kind_trains_on_a_served_cloud_with_both_parts(kind):
    """Each training kind ends as the service feeds the network: 2,048 points in the unit sphere,
    with one label per point and the mug's handle still in some of the draws."""
    dense, labels = dense_sample(resolve_class("mug").id, 7)
    shares = []
    for seed in range(4):
        points, cloud_labels = sensor_cloud(kind, dense, labels, np.random.default_rng(seed))
        assert points.shape == (2048, 3) and cloud_labels.shape == (2048,)
        assert np.linalg.norm(points, axis=1).max() == pytest.approx(1.0, abs=1e-5)
        shares.append(cloud_labels.mean())
    assert max(shares) > 0.0 and min(shares) < 0.5
