import os
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from model.classes import CLASSES
from model.data.generate import build_parts, combine, sample_shape


@pytest.mark.parametrize("class_id", range(6))
def test_both_parts_and_normalised(class_id):
    for seed in range(5):
        shape = sample_shape(class_id, seed)
        assert shape.points.shape == (2048, 3) and shape.points.dtype == np.float32
        assert set(np.unique(shape.labels)) == {0, 1}, (CLASSES[class_id].name, seed)
        radius = np.linalg.norm(shape.points, axis=1).max()
        assert radius == pytest.approx(1.0, abs=1e-5)
        assert np.allclose(shape.points.mean(axis=0), 0, atol=1e-5)


@pytest.mark.parametrize("class_id", range(6))
def test_points_lie_on_the_generating_surface(class_id):
    seed = 3
    shape = sample_shape(class_id, seed)
    mesh = combine(build_parts(class_id, seed)[0]).mesh
    metres = shape.points.astype(np.float64) * shape.scale + shape.centre
    _, distance, _ = trimesh.proximity.closest_point_naive(mesh, metres[:200])
    assert distance.max() < 1e-6 * 1000 * shape.scale  # under a micrometre per metre of size


@pytest.mark.parametrize("class_id", range(6))
def test_parameters_vary_and_are_metric(class_id):
    params = [build_parts(class_id, s)[1] for s in range(30)]
    assert len(params[0]) >= 6
    varying = [k for k in params[0] if len({str(p[k]) for p in params}) > 1]
    assert len(varying) >= 6
    extents = [combine(build_parts(class_id, s)[0]).mesh.extents.max() for s in range(5)]
    assert all(0.04 < e < 0.4 for e in extents)  # household objects, in metres


def test_seed_fixes_the_shape():
    a, b = sample_shape(4, 11), sample_shape(4, 11)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.labels, b.labels)
    assert not np.array_equal(a.points, sample_shape(4, 12).points)


def test_folded_temples_rest_behind_the_front_without_touching_it():
    from scipy.spatial import cKDTree

    from model.data.objects.eyeglasses import HINGE_SETBACK

    eyeglasses = next(c.id for c in CLASSES if c.name == "eyeglasses")
    folded = [s for s in range(80) if build_parts(eyeglasses, s)[1]["fold_deg"] == 90.0][:8]
    assert folded, "no fully folded eyeglasses in the first 80 seeds"
    for seed in folded:
        parts, params = build_parts(eyeglasses, seed)
        front = trimesh.util.concatenate([p.mesh for p in parts if not p.graspable])
        temples = [p.mesh for p in parts if p.graspable]  # the side -1 temple, then the side +1
        front_points = trimesh.sample.sample_surface(front, 40_000, seed=0)[0]
        # each temple away from its own hinge, which meets the end piece by design; the tip that
        # reaches the far hinge must not touch it
        hinge_x = 0.5 * params["bridge_width"] + params["lens_width"] + 0.002
        far = np.vstack(
            [
                t.vertices[np.linalg.norm(t.vertices[:, :2] - [side * hinge_x, -HINGE_SETBACK], axis=1) > HINGE_SETBACK + 0.004]
                for t, side in zip(temples, (-1.0, 1.0))
            ]
        )
        gap = cKDTree(front_points).query(far)[0].min()
        assert gap > 0.001, (seed, gap)  # metres: a folded temple must not pass through rim or lens


def _outside_every_part(parts, shape) -> np.ndarray:
    """Per point: whether a 5 µm step along its normal lands outside every part that is a solid
    on its own (a point on a face hidden inside another part steps into that part)."""
    from model.data.generate import _solid

    metres = shape.points.astype(np.float64) * shape.scale + shape.centre + 5e-6 * shape.normals
    outside = np.ones(len(metres), dtype=bool)
    for part in parts:
        solid = _solid(part.mesh, np.zeros(len(part.mesh.faces)))
        if solid is None:  # an open part (a bottle's body or cap): nothing to be inside
            continue
        outside &= np.asarray(solid.winding_number(metres)) == 0
    return outside


@pytest.mark.parametrize("class_id", [c.id for c in CLASSES if c.name != "bottle"])  # a bottle's parts are open
def test_no_point_lies_on_a_face_hidden_inside_another_part(class_id):
    for seed in range(3):
        parts, _ = build_parts(class_id, seed)
        shape = sample_shape(class_id, seed)
        assert shape.joined and 0.0 < shape.hidden_share < 0.5, (CLASSES[class_id].name, seed, shape.hidden_share)
        outside = _outside_every_part(parts, shape)
        assert outside.mean() > 0.999, (CLASSES[class_id].name, seed, int((~outside).sum()))


def test_the_hidden_face_check_finds_the_faces_a_concatenation_samples():
    """The check above has teeth: sampling the parts as they are puts mug-handle points inside
    the wall and scissor-blade points inside the rings."""
    from model.data.generate import _concatenate

    for name in ("mug", "scissors"):
        class_id = next(c.id for c in CLASSES if c.name == name)
        parts, _ = build_parts(class_id, 0)
        mesh, labels = _concatenate(parts)
        points, faces = trimesh.sample.sample_surface(mesh, 2048, seed=0)
        shape = sample_shape(class_id, 0)
        shape.points = ((points - shape.centre) / shape.scale).astype(np.float32)
        shape.normals = mesh.face_normals[faces].astype(np.float32)
        assert (~_outside_every_part(parts, shape)).sum() > 20, name


def test_every_class_is_joined_into_one_outer_surface():
    for class_id in range(len(CLASSES)):
        for seed in range(10):
            assert combine(build_parts(class_id, seed)[0]).joined, (CLASSES[class_id].name, seed)


@pytest.mark.parametrize("name", [c.name for c in CLASSES])
def test_every_sub_type_builds_a_joined_outer_surface_with_both_parts(name):
    """Each style is drawn within a few dozen seeds, joins into one outer surface and samples both
    parts; its handle (or cap) share stays inside what real objects of the kind show."""
    from model.classes import resolve_class
    from model.data import objects

    cls = resolve_class(name).id
    styles = getattr(objects, name).STYLES
    found: dict[str, int] = {}
    for seed in range(400):
        found.setdefault(build_parts(cls, seed)[1]["style"], seed)
        if len(found) == len(styles):
            break
    assert set(found) == set(styles)
    for style, seed in found.items():
        shape = sample_shape(cls, seed)
        assert shape.joined, (name, style, seed)
        assert set(np.unique(shape.labels)) == {0, 1}, (name, style)
        assert 0.01 < shape.labels.mean() < 0.9, (name, style, shape.labels.mean())
        assert 0.04 < combine(build_parts(cls, seed)[0]).mesh.extents.max() < 0.4


def _avx512_dispatch() -> bool:
    from numpy._core._multiarray_umath import __cpu_features__

    return bool(__cpu_features__.get("AVX512_SKX"))


# seeds whose clouds differed with numpy's AVX-512 code on and off before model.data.primitives.power
CPU_SENSITIVE = [(5, 50224), (5, 50108), (5, 50047), (1, 10028), (1, 10123)]


@pytest.mark.skipif(not _avx512_dispatch(), reason="numpy has no AVX-512 code to switch off on this CPU")
def test_a_seed_builds_the_same_cloud_without_numpys_avx512_code(tmp_path):
    """The data set, and every figure measured on it, must not depend on the CPU's vector units."""
    script = (
        "import sys, numpy as np\n"
        "from model.data.generate import sample_shape\n"
        f"np.save(sys.argv[1], np.stack([sample_shape(c, s).points for c, s in {CPU_SENSITIVE!r}]))\n"
    )
    out = tmp_path / "clouds.npy"
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SKX"}
    subprocess.run([sys.executable, "-c", script, str(out)], env=env, check=True)
    here = np.stack([sample_shape(c, s).points for c, s in CPU_SENSITIVE])
    assert np.array_equal(np.load(out), here)
