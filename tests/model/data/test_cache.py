import numpy as np

from model.data.cache import cached_subsets
from model.data.dataset import build_dataset, load_split
from model.geometry.neighbourhood import neighbourhood


def test_each_surface_graph_has_its_own_cached_neighbourhoods(tmp_path):
    build_dataset(tmp_path, seed=0, per_class=7, variants=False)
    split = load_split(tmp_path / "val.npz")
    delaunay = cached_subsets(split, "val", 512, 1, 20, "mesh", tmp_path / "cache")
    tangent = cached_subsets(split, "val", 512, 1, 20, "mesh", tmp_path / "cache", graph="tangent")
    assert len(list((tmp_path / "cache").glob("val_*.npz"))) == 2
    assert np.array_equal(delaunay.subsets, tangent.subsets)
    cloud = split.points[0][delaunay.subsets[0, 0].astype(np.int64)]
    assert np.array_equal(tangent.neighbours[0, 0], neighbourhood(cloud, 20, "mesh", graph="tangent").indices)
    assert not np.array_equal(tangent.neighbours, delaunay.neighbours)


def test_cache_files_are_named_by_the_code_that_wrote_them(tmp_path, monkeypatch):
    import model.data.cache as cache

    build_dataset(tmp_path, seed=0, per_class=7, variants=False)
    split = load_split(tmp_path / "val.npz")
    cache.cached_subsets(split, "val", 256, 1, 8, "knn", tmp_path / "cache")
    assert [cache.code_fingerprint() in p.name for p in (tmp_path / "cache").glob("val_*.npz")] == [True]
    monkeypatch.setattr(cache, "code_fingerprint", lambda: "0badc0de")  # as if a protocol or the graph had changed
    cache.cached_subsets(split, "val", 256, 1, 8, "knn", tmp_path / "cache")
    assert len(list((tmp_path / "cache").glob("val_*.npz"))) == 2
