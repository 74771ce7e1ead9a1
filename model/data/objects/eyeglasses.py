"""Eyeglasses: rims, optional lenses and a bridge (the front) and two temples (graspable)."""

from __future__ import annotations

import numpy as np

from model.data.primitives import Part, extrude, rotation, superellipse, tube

# metres from the front's plane back to the hinges: more than a rim's radius plus a temple's
HINGE_SETBACK = 0.008


def build(rng: np.random.Generator) -> tuple[list[Part], dict]:
    p = {
        "lens_width": float(rng.uniform(0.042, 0.058)),
        "lens_height": float(rng.uniform(0.026, 0.048)),
        "lens_exponent": float(rng.uniform(2.0, 5.0)),
        "bridge_width": float(rng.uniform(0.014, 0.024)),
        "rim_radius": float(rng.uniform(0.0012, 0.0028)),
        "temple_length": float(rng.uniform(0.12, 0.15)),
        "temple_radius": float(rng.uniform(0.0012, 0.0025)),
        "fold_deg": float(rng.choice([0.0, 0.0, rng.uniform(0.0, 90.0), 90.0])),
        "end_bend_deg": float(rng.uniform(0.0, 35.0)),
        "lenses": bool(rng.random() < 0.6),
    }
    lw, lh = p["lens_width"], p["lens_height"]
    parts: list[Part] = []
    outline = superellipse(lw, lh, p["lens_exponent"], 48)
    centre_x = 0.5 * p["bridge_width"] + 0.5 * lw
    for side in (-1.0, 1.0):
        # The front lies in the x-z plane; temples run back along -y.
        rim = np.stack([outline[:, 0] + side * centre_x, np.zeros(len(outline)), outline[:, 1]], axis=1)
        parts.append(Part(tube(rim, p["rim_radius"], closed=True, sides=8), 0))
        if p["lenses"]:
            lens = extrude(outline * 0.97, 0.0015)
            lens.apply_transform(rotation("x", 0.5 * np.pi))
            lens.apply_translation([side * centre_x, 0.0, 0.0])
            parts.append(Part(lens, 0))
    t = np.linspace(0.0, 1.0, 9)
    bridge = np.stack(
        [(t - 0.5) * (p["bridge_width"] + 0.004), np.zeros_like(t), 0.25 * lh + 0.004 * np.sin(np.pi * t)], axis=1
    )
    parts.append(Part(tube(bridge, p["rim_radius"] * 1.1, sides=8), 0))

    length = p["temple_length"]
    s = np.linspace(0.0, 1.0, 24)
    straight = 0.72
    bend = np.radians(p["end_bend_deg"])
    y = -length * np.minimum(s, straight) - length * np.maximum(s - straight, 0) * np.cos(bend)
    z = -length * np.maximum(s - straight, 0) * np.sin(bend)
    hinge_x = centre_x + 0.5 * lw + 0.002
    for side in (-1.0, 1.0):
        # The hinge sits behind the front, as on real frames, so a folded temple rests behind the
        # lens with a gap instead of passing through it (at 2 mm back it cut through rim and lens).
        hinge = np.array([side * hinge_x, -HINGE_SETBACK, 0.3 * lh])
        fold = -np.radians(p["fold_deg"]) * side
        # A short end piece joins the rim to the hinge; it belongs to the front.
        piece = np.array([[side * (centre_x + 0.48 * lw), 0.0, 0.3 * lh], hinge])
        parts.append(Part(tube(piece, p["rim_radius"] * 1.2, sides=8), 0))
        local = np.stack([np.zeros_like(y), y, z], axis=1)
        c, sn = np.cos(fold), np.sin(fold)
        rotated = local @ np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1]]).T
        dz = 0.0 if side > 0 else -2.5 * p["temple_radius"] * (p["fold_deg"] > 60)
        path = rotated + hinge + [0, 0, dz]
        parts.append(Part(tube(path, p["temple_radius"], sides=8), 1))
    return parts, p
