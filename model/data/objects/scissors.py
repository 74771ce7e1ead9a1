"""Scissors: two extruded blades about a pivot and two ring handles (graspable) behind it.

A ``style`` sets the proportions first: paper scissors, kitchen shears (heavy blades, large
and unequal loops), hair scissors (long thin blades, small loops, a finger rest on one), children's
(short blunt blades, round loops in thick plastic) and office scissors with one long loop for
several fingers. A quarter are drawn closed (blades open by under 3 degrees).
"""

from __future__ import annotations

import numpy as np
from shapely.affinity import rotate as rotate2d
from shapely.geometry import Polygon

from model.data.primitives import Part, extrude_polygon, power, superellipse


def _blade(p: dict, sign: float) -> Polygon:
    length, width = p["blade_length"], p["blade_width"]
    x = np.linspace(-0.008, length, 20)
    u = np.clip(x / length, 0.0, 1.0)
    tip = 0.15 if p["tip"] == "blunt" else 0.0
    half = width * (1.0 - (1.0 - tip) * power(u, 1.5))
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


# style: (blade length, blade width, ring radius, ring ellipticity, ring asymmetry, ring band,
# blade thickness) ranges in metres, tips, handle thickness against the blade's, how often drawn
STYLES = {
    "paper": ((0.05, 0.12), (0.008, 0.018), (0.011, 0.02), (1.0, 1.8), (1.0, 1.5), (0.003, 0.005), (0.0015, 0.003), ("pointed", "blunt"), 1.6, 0.35),
    "kitchen": ((0.07, 0.11), (0.012, 0.02), (0.013, 0.02), (1.3, 2.0), (1.3, 1.8), (0.004, 0.006), (0.0025, 0.0035), ("pointed",), 1.8, 0.2),
    "hair": ((0.06, 0.09), (0.006, 0.01), (0.009, 0.013), (1.0, 1.3), (1.0, 1.15), (0.0025, 0.0035), (0.0015, 0.0025), ("pointed",), 1.4, 0.15),
    "children": ((0.035, 0.055), (0.008, 0.012), (0.011, 0.016), (1.0, 1.2), (1.0, 1.2), (0.005, 0.007), (0.0012, 0.002), ("blunt",), 3.0, 0.15),
    "long_loop": ((0.07, 0.12), (0.01, 0.016), (0.011, 0.016), (1.1, 1.5), (1.6, 2.2), (0.003, 0.005), (0.0015, 0.003), ("pointed", "blunt"), 1.8, 0.15),
}
CLOSED_SHARE = 0.25
FINGER_REST = 0.012  # metres a hair scissors' finger rest reaches out of its loop


def _finger_rest(p: dict) -> Polygon:
    """A short spur below the smaller loop of hair scissors, where the little finger rests."""
    r = p["ring_radius"]
    cx = -p["shank_length"] - r * p["ring_ellipticity"]
    y = -0.7 * r - r + 0.5 * p["ring_band"]
    return Polygon([[cx + 0.2 * r, y + 0.002], [cx - 0.4 * r, y + 0.002], [cx - 0.9 * r, y - FINGER_REST], [cx - 0.6 * r, y - FINGER_REST]]).buffer(0)


def build(rng: np.random.Generator) -> tuple[list[Part], dict]:
    style = str(rng.choice(list(STYLES), p=[s[-1] for s in STYLES.values()]))
    lengths, widths, radii, ellipticities, asymmetries, bands, thicknesses, tips, handle_thickness, _ = STYLES[style]
    p = {
        "style": style,
        "blade_length": float(rng.uniform(*lengths)),
        "blade_width": float(rng.uniform(*widths)),
        "tip": str(rng.choice(tips)),
        "opening_deg": float(rng.uniform(0.0, 3.0) if rng.random() < CLOSED_SHARE else rng.uniform(3.0, 40.0)),
        "ring_radius": float(rng.uniform(*radii)),
        "ring_ellipticity": float(rng.uniform(*ellipticities)),
        "ring_asymmetry": float(rng.uniform(*asymmetries)),
        "ring_band": float(rng.uniform(*bands)),
        "shank_length": float(rng.uniform(0.006, 0.025)),
        "thickness": float(rng.uniform(*thicknesses)),
        "handle_thickness": handle_thickness,
    }
    t = p["thickness"]
    half = 0.5 * p["opening_deg"]
    parts: list[Part] = []
    for sign, scale, z in ((1.0, 1.0, 0.0), (-1.0, p["ring_asymmetry"], t)):
        angle = sign * half
        blade = rotate2d(_blade(p, sign), angle, origin=(0, 0))
        handle = _ring(p, scale, sign)
        if style == "hair" and sign > 0:
            handle = handle.union(_finger_rest(p)).buffer(0)
        ring = rotate2d(handle, angle, origin=(0, 0))
        parts.append(Part(extrude_polygon(blade, t, z), 0))
        parts.append(Part(extrude_polygon(ring, t * handle_thickness, z), 1))
    return parts, p
