"""Augmentations for training and the deterministic perturbed test variants.

Training and evaluation call the same functions, so "noise 0.01" means the same thing in the
training config, the robustness table and the report.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

ROTATIONS = ("up", "so3")  # the modes random_rotation draws; a training config names one


def jitter(points: np.ndarray, rng: np.random.Generator, sigma: float = 0.01, clip: float = 0.05) -> np.ndarray:
    """Gaussian noise per coordinate, clipped so a rare draw cannot tear the shape apart."""
    noise = np.clip(rng.normal(0.0, sigma, points.shape), -clip, clip)
    return (points + noise).astype(np.float32)


def random_rotation(rng: np.random.Generator, mode: str = "so3") -> np.ndarray:
    """A 3x3 rotation: ``"up"`` about the z axis only, ``"so3"`` uniform over all rotations."""
    if mode == "up":
        a = rng.uniform(0.0, 2.0 * np.pi)
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    if mode == "so3":
        return Rotation.random(random_state=rng).as_matrix()
    raise ValueError(f"unknown rotation mode {mode!r}; use one of {list(ROTATIONS)}")


def small_tilt(rng: np.random.Generator, max_deg: float) -> np.ndarray:
    """A rotation about a random horizontal axis by up to ``max_deg``: a camera frame that is
    gravity-aligned only roughly, as a robot's usually is."""
    axis_angle = rng.uniform(0.0, 2.0 * np.pi)
    axis = np.array([np.cos(axis_angle), np.sin(axis_angle), 0.0])
    return Rotation.from_rotvec(axis * np.radians(rng.uniform(0.0, max_deg))).as_matrix()


def rotate(points: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    return (points @ rotation.T).astype(np.float32)


def translate_scale(
    points: np.ndarray, rng: np.random.Generator, shift: float = 0.1, scale_range: tuple[float, float] = (0.8, 1.2)
) -> np.ndarray:
    """Anisotropic scale and a shift, as in the DGCNN reference training recipe."""
    scale = rng.uniform(*scale_range, size=3)
    offset = rng.uniform(-shift, shift, size=3)
    return (points * scale + offset).astype(np.float32)


def mirror(points: np.ndarray, rng: np.random.Generator, p: float = 0.5) -> np.ndarray:
    """Reflect across the x-z plane with probability ``p``.

    The six classes have no handedness a grasp depends on (a mirrored mug is a mug), and a
    reflection keeps every distance, so the cached mesh neighbourhoods stay valid. Averaging a
    cloud's prediction with its mirror image's raised validation gmIoU by 0.35 (``bench/tta.py``),
    which says the network had not learnt the symmetry: this teaches it instead.
    """
    if rng.random() >= p:
        return np.asarray(points, dtype=np.float32)
    return (np.asarray(points) * np.array([1.0, -1.0, 1.0])).astype(np.float32)


def frame_yaw(points: np.ndarray, rng: np.random.Generator, max_deg: float) -> np.ndarray:
    """Turn a cloud already in the network frame by a yaw drawn uniformly from +-``max_deg``.

    The service turns every cloud to a canonical yaw (principal axis along x) before the network
    sees it, and training did the same, so the network only ever saw that exact frame. A cloud
    whose principal axis lands differently from its synthetic twin's (a real knife's voxel map, a
    noisy single view) is seen some degrees off, and the network is brittle to that
    (``bench/tta.py`` scores each view alone: the +-15 degree yaws against the frame itself). A
    yaw keeps every distance, so the cached neighbourhoods stay valid. E20 in
    ``docs/experiments.md`` fine-tuned with 20 degrees.
    """
    angle = np.deg2rad(rng.uniform(-max_deg, max_deg))
    c, s = np.cos(angle), np.sin(angle)
    return (np.asarray(points) @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T).astype(np.float32)


def frame_flip(points: np.ndarray, rng: np.random.Generator, p: float) -> np.ndarray:
    """Reverse the long axis of a cloud already in the network frame with probability ``p``.

    The canonical yaw (``model.geometry.normalize.canonical_yaw``) signs the long axis by the
    cloud's third moment, so most knives' handles fall at -x, and the network learns that side
    as well as the handle's shape: on the real knives of ``../shared/realdata`` sent as voxel
    maps, those whose handle falls at +x get the wrong end far more often than the rest. A flip
    leaves the network the shape alone to tell the handle by. A reflection keeps every distance,
    so the cached neighbourhoods stay valid. E30 and E31 in ``docs/experiments.md``
    fine-tuned with 0.5.
    """
    if p <= 0.0 or rng.random() >= p:
        return np.asarray(points, dtype=np.float32)
    return (np.asarray(points) * np.array([-1.0, 1.0, 1.0])).astype(np.float32)


def augment(points: np.ndarray, rng: np.random.Generator, config: dict) -> np.ndarray:
    """The training augmentation named by a config block (see ``configs/``)."""
    out = points
    if config.get("mirror", False):
        out = mirror(out, rng)
    if config.get("rotation"):
        out = rotate(out, random_rotation(rng, config["rotation"]))
    if config.get("tilt_deg", 0.0) > 0:
        out = rotate(out, small_tilt(rng, config["tilt_deg"]))
    if config.get("scale_translate", True):
        out = translate_scale(out, rng, config.get("shift", 0.1), tuple(config.get("scale_range", (0.8, 1.2))))
    sigma = jitter_sigma(config.get("jitter", 0.0), rng)
    if sigma > 0:
        out = jitter(out, rng, sigma)
    return out


def jitter_sigma(setting: float | list[float], rng: np.random.Generator) -> float:
    """The jitter for one visit: a fixed sigma, or one drawn uniformly from ``[low, high]``.

    A fixed sigma puts the same noise on every cloud the network sees, so it never sees a clean
    one, though the clean split is what it is judged on; a range shows it clean clouds and noisy
    ones. A fixed sigma draws nothing from ``rng``, so configs written before the range replay
    the same augmentations.
    """
    if isinstance(setting, (int, float)):
        return float(setting)
    low, high = (float(v) for v in setting)
    if not 0.0 <= low <= high:
        raise ValueError(f"jitter range {list(setting)} must be [low, high] with 0 <= low <= high")
    return float(rng.uniform(low, high))


def density_weights(points: np.ndarray, rng: np.random.Generator, floor: float = 0.08) -> np.ndarray:
    """A smooth random keep-probability field in [floor, 1] made of a few Gaussian bumps.

    With floor 0.08 the sparsest regions keep under a fifth of their points relative to the
    densest, the uneven-density case the mesh neighbourhoods are meant to survive.
    """
    centres = points[rng.choice(len(points), size=3, replace=False)]
    width = 0.35
    field = np.zeros(len(points))
    for c in centres:
        field += np.exp(-np.sum((points - c) ** 2, axis=1) / (2 * width**2))
    field = (field - field.min()) / (np.ptp(field) + 1e-12)
    return floor + (1.0 - floor) * field


def thin_by_density(points: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``count`` points drawn without replacement with the density field as weights."""
    weights = density_weights(points, rng)
    return np.sort(rng.choice(len(points), size=count, replace=False, p=weights / weights.sum()))


def visible_from(points: np.ndarray, camera: np.ndarray, radius_factor: float = 100.0) -> np.ndarray:
    """Hidden-point removal (Katz, Tal and Basri 2007): indices of points seen from ``camera``.

    A single depth camera sees one side of an object; this makes that scan from a full sample.
    """
    rel = points - camera
    norms = np.linalg.norm(rel, axis=1, keepdims=True)
    radius = norms.max() * radius_factor
    flipped = rel + 2.0 * (radius - norms) * rel / np.maximum(norms, 1e-12)
    hull = ConvexHull(np.vstack([flipped, np.zeros((1, 3))]))
    visible = hull.vertices[hull.vertices < len(points)]
    return np.sort(visible)


def random_camera(rng: np.random.Generator, distance: float = 3.0) -> np.ndarray:
    direction = rng.normal(size=3)
    return distance * direction / np.linalg.norm(direction)
