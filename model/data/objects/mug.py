"""Mugs: a hollow revolved body (wall thickness, open top) and a swept handle (graspable).

A ``style`` (mug, teacup, stein) sets the body's proportions first: a teacup is short and wide
with a small handle near the rim, a stein tall with a long handle, and the handle's size against
the body is what the network has to find.
"""

from __future__ import annotations

import numpy as np

from model.data.primitives import Part, power, revolve, tube

PROFILES = ("straight", "conical", "barrel", "tulip")
HANDLES = ("c", "d", "ear", "angular")
# style: (height, radius, wall, handle reach) ranges in metres, and how often it is drawn
STYLES = {
    "mug": ((0.08, 0.12), (0.034, 0.05), (0.003, 0.007), (0.012, 0.038), 0.6),
    "teacup": ((0.05, 0.075), (0.035, 0.052), (0.002, 0.004), (0.01, 0.022), 0.2),
    "stein": ((0.12, 0.17), (0.035, 0.05), (0.004, 0.008), (0.02, 0.04), 0.2),
}


def _wall_radius(z: np.ndarray, p: dict) -> np.ndarray:
    u = z / p["height"]
    r0 = p["radius"]
    if p["profile"] == "straight":
        return np.full_like(u, r0)
    if p["profile"] == "conical":
        return r0 * (1.0 + (p["taper"] - 1.0) * u)
    if p["profile"] == "barrel":
        return r0 * (1.0 + 0.12 * np.sin(np.pi * u))
    return r0 * (0.9 + 0.1 * u + 0.08 * np.sin(np.pi * u) * (p["taper"] - 0.85))


def build(rng: np.random.Generator) -> tuple[list[Part], dict]:
    style = str(rng.choice(list(STYLES), p=[s[-1] for s in STYLES.values()]))
    heights, radii, walls, reaches, _ = STYLES[style]
    p = {
        "style": style,
        "height": float(rng.uniform(*heights)),
        "radius": float(rng.uniform(*radii)),
        "profile": str(rng.choice(PROFILES)),
        "taper": float(rng.uniform(1.0, 1.35) if style == "teacup" else rng.uniform(0.85, 1.25)),
        "wall": float(rng.uniform(*walls)),
        "handle_shape": str(rng.choice(HANDLES)),
        "handle_span": float(rng.uniform(0.45, 0.8)),
        "handle_centre": float(rng.uniform(0.5, 0.65) if style == "teacup" else rng.uniform(0.42, 0.58)),
        "handle_reach": float(rng.uniform(*reaches)),
        "handle_radius": float(rng.uniform(0.004, 0.008)),
        "handle_flatten": float(rng.uniform(0.5, 1.0)),
    }
    height, wall = p["height"], p["wall"]
    zs = np.linspace(0.0, height, 16)
    outer = _wall_radius(zs, p)
    bottom = max(wall, 0.006)
    zin = np.linspace(height, bottom, 16)
    inner = _wall_radius(zin, p) - wall
    profile = np.vstack(
        [
            [[0.0, 0.0]],
            np.stack([outer, zs], axis=1),
            np.stack([inner, zin], axis=1),
            [[0.0, bottom]],
        ]
    )
    body = revolve(profile)

    span = p["handle_span"] * height
    zc = p["handle_centre"] * height
    zc = float(np.clip(zc, span / 2 + 0.004, height - span / 2 - 0.004))
    if p["handle_shape"] == "ear":
        span *= 0.7
    theta = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 28)
    exponent = {"c": 2.0, "d": 5.0, "ear": 1.6, "angular": 12.0}[p["handle_shape"]]
    c, s = np.cos(theta), np.sin(theta)
    reach = p["handle_reach"] * power(np.abs(c), 2.0 / exponent)
    z = zc + 0.5 * span * np.sign(s) * power(np.abs(s), 2.0 / exponent)
    x = _wall_radius(z, p) - 0.5 * wall + reach
    path = np.stack([x, np.zeros_like(x), z], axis=1)
    handle = tube(path, p["handle_radius"], sides=12, aspect=p["handle_flatten"])
    return [Part(body, 0), Part(handle, 1)], p
