"""Grasp regions on generated objects with their true labels: as many pieces as the class has,
each centred on the graspable part, approached from outside, in the upload's frame and units."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from model.classes import CLASSES
from model.data.generate import sample_shape
from model.geometry.regions import MAX_POINTS, grasp_regions

SEEDS = range(1000, 1008)


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.name)
def test_each_class_gets_its_pieces_centred_on_the_graspable_part(cls):
    for seed in SEEDS:
        shape = sample_shape(cls.id, seed)
        labels = (shape.labels > 0).astype(np.int64)
        regions, region_of = grasp_regions(shape.points, labels, labels.astype(float), cls.grasp_regions)
        assert len(regions) == cls.grasp_regions, (cls.name, seed, [r.point_count for r in regions])
        tree = cKDTree(shape.points)
        centre = shape.points.mean(axis=0)
        for index, region in enumerate(regions):
            assert labels[tree.query(region.centroid)[1]] == 1, (cls.name, seed, index)
            assert region_of[tree.query(region.grasp_point)[1]] == index  # a point of the region itself
            assert region.point_count == int((region_of == index).sum())
            assert abs(np.linalg.norm(region.approach) - 1) < 1e-5
            # approached from outside: the approach points away from the object's centre
            assert np.dot(region.approach, np.subtract(region.centroid, centre)) > 0, (cls.name, seed, index)
            assert region.extents[0] >= region.extents[1] >= region.extents[2] >= 0
        assert set(np.unique(region_of[labels == 0])) == {-1}
        assert [r.point_count for r in regions] == sorted((r.point_count for r in regions), reverse=True)


def test_regions_follow_the_upload_into_millimetres_and_a_new_origin():
    cls = CLASSES[5]
    shape = sample_shape(cls.id, 1000)
    labels = (shape.labels > 0).astype(np.int64)
    metres, _ = grasp_regions(shape.points, labels, labels.astype(float), cls.grasp_regions)
    shift = np.array([1000.0, -250.0, 40.0])
    mm, _ = grasp_regions(shape.points * 1000 + shift, labels, labels.astype(float), cls.grasp_regions)
    for a, b in zip(metres, mm):
        assert a.point_count == b.point_count
        assert np.allclose(np.array(a.centroid) * 1000 + shift, b.centroid, atol=1e-2)
        assert np.allclose(np.array(a.extents) * 1000, b.extents, rtol=1e-4, atol=1e-2)
        assert np.allclose(a.approach, b.approach, atol=1e-3)


def test_a_large_cloud_is_summarised_from_a_subsample_and_every_point_gets_a_region():
    cls = CLASSES[5]
    shape = sample_shape(cls.id, 1001, count=3 * MAX_POINTS)
    points, labels = shape.points, (shape.labels > 0).astype(np.int64)
    regions, region_of = grasp_regions(points, labels, labels.astype(float), cls.grasp_regions)
    assert len(regions) == 2 and sum(r.point_count for r in regions) == labels.sum()
    assert (region_of[labels == 1] >= 0).all()


def test_too_few_graspable_points_give_no_region():
    points = np.random.default_rng(0).normal(size=(100, 3))
    labels = np.zeros(100, dtype=np.int64)
    labels[:3] = 1
    regions, region_of = grasp_regions(points, labels, labels.astype(float))
    assert regions == [] and (region_of == -1).all()
