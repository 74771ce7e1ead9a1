"""Scissors: two extruded blades about a pivot and two ring handles (graspable) behind it."""

from __future__ import annotations

import numpy as np
from shapely.affinity import rotate as rotate2d
from shapely.geometry import Polygon

from model.data.primitives import Part, extrude_polygon, superellipse


def _blade(p: dict, sign: float) -> Polygon:
    length, width = p["blade_length"], p["blade_width"]
    x = np.linspace(-0.008, length, 20)
    u = np.clip(x / length, 0.0, 1.0)
    tip = 0.15 if p["tip"] == "blunt" else 0.0
    half = width * (1.0 - (1.0 - tip) * u**1.5)
    top = np.stack([x, sign * 0.1 * half], axis=1)
    bottom = np.stack([x, -sign * half], axis=1)[::-1]
    return Polygon(np.vstack([top, bottom])).buffer(0)


def _ring(p: dict, scale: float, sign: float) -> Polygon:
    """A finger loop and its shank, running from the pivot back to the loop."""
    r = p["ring_radius"] * scale
    outer = superellipse(2 * r * p["ring_ellipticity"], 2 * r, 2.4, 48)
    inner = outer * (1.0 - p["ring_band"] / r)
    cx = -p["shank_length"] - r * p["ring_ellipticity"]
    cy = -sign * (r * 0.7)
    loop = Polygon(outer + [cx, cy], holes=[inner[::-1] + [cx, cy]])
    shank = Polygon(
        [[-0.004, 0.004 * sign], [-0.004, -0.006 * sign], [cx + 0.3 * r, cy - 0.2 * sign * r], [cx + 0.3 * r, cy + 0.6 * sign * r]]
    ).buffer(0)
    return loop.union(shank.difference(Polygon(inner + [cx, cy]))).buffer(0)


def build(rng: np.random.Generator) -> tuple[list[Part], dict]:
    p = {
        "blade_length": float(rng.uniform(0.05, 0.12)),
        "blade_width": float(rng.uniform(0.008, 0.018)),
        "tip": str(rng.choice(("pointed", "blunt"))),
        "opening_deg": float(rng.uniform(0.0, 40.0)),
        "ring_radius": float(rng.uniform(0.011, 0.02)),
        "ring_ellipticity": float(rng.uniform(1.0, 1.8)),
        "ring_asymmetry": float(rng.uniform(1.0, 1.5)),
        "ring_band": float(rng.uniform(0.003, 0.005)),
        "shank_length": float(rng.uniform(0.006, 0.025)),
        "thickness": float(rng.uniform(0.0015, 0.003)),
    }
    t = p["thickness"]
    half = 0.5 * p["opening_deg"]
    parts: list[Part] = []
    for sign, scale, z in ((1.0, 1.0, 0.0), (-1.0, p["ring_asymmetry"], t)):
        angle = sign * half
        blade = rotate2d(_blade(p, sign), angle, origin=(0, 0))
        ring = rotate2d(_ring(p, scale, sign), angle, origin=(0, 0))
        parts.append(Part(extrude_polygon(blade, t, z), 0))
        parts.append(Part(extrude_polygon(ring, t * 1.6, z), 1))
    return parts, p
