"""Bottles: a closed revolved body (base, wall, shoulder, neck) and a revolved cap (graspable)."""

from __future__ import annotations

import numpy as np

from model.data.primitives import Part, revolve

PROFILES = ("cylinder", "tapered", "waisted", "rounded")
CAPS = ("screw", "sport", "dome")


def build(rng: np.random.Generator) -> tuple[list[Part], dict]:
    p = {
        "height": float(rng.uniform(0.15, 0.32)),
        "radius": float(rng.uniform(0.026, 0.05)),
        "profile": str(rng.choice(PROFILES)),
        "shoulder_fraction": float(rng.uniform(0.08, 0.28)),
        "neck_ratio": float(rng.uniform(0.3, 0.55)),
        "neck_height": float(rng.uniform(0.008, 0.04)),
        "cap_style": str(rng.choice(CAPS)),
        "cap_height": float(rng.uniform(0.012, 0.03)),
        "cap_flare": float(rng.uniform(1.08, 1.3)),
    }
    height, radius = p["height"], p["radius"]
    neck_r = max(p["neck_ratio"] * radius, 0.011)
    cap_h = p["cap_height"]
    body_top = height - cap_h
    neck_base = body_top - p["neck_height"]
    shoulder_base = neck_base - p["shoulder_fraction"] * height

    zs = np.linspace(0.004, shoulder_base, 12)
    u = (zs - zs[0]) / (zs[-1] - zs[0])
    if p["profile"] == "cylinder":
        rs = np.full_like(zs, radius)
    elif p["profile"] == "tapered":
        rs = radius * (0.85 + 0.15 * u)
    elif p["profile"] == "waisted":
        rs = radius * (1.0 - 0.18 * np.sin(np.pi * u))
    else:
        rs = radius * (0.9 + 0.1 * np.sin(np.pi * u))
    t = np.linspace(0.0, 1.0, 10)[1:]
    shoulder_r = neck_r + (rs[-1] - neck_r) * np.cos(0.5 * np.pi * t)
    shoulder_z = shoulder_base + (neck_base - shoulder_base) * np.sin(0.5 * np.pi * t)
    body = np.vstack(
        [
            [[0.0, 0.0], [rs[0] - 0.004, 0.0]],
            np.stack([rs, zs], axis=1),
            np.stack([shoulder_r, shoulder_z], axis=1),
            [[neck_r, body_top]],
        ]
    )

    cap_r = neck_r * p["cap_flare"]
    top = height
    if p["cap_style"] == "screw":
        cap = [[neck_r, body_top], [cap_r, body_top], [cap_r, top - 0.002], [cap_r - 0.002, top], [0.0, top]]
    elif p["cap_style"] == "sport":
        nozzle_r = 0.45 * cap_r
        shoulder = body_top + 0.6 * cap_h
        cap = [
            [neck_r, body_top], [cap_r, body_top], [cap_r, shoulder], [nozzle_r, shoulder + 0.002],
            [nozzle_r, top], [0.0, top],
        ]
    else:
        a = np.linspace(0.0, 0.5 * np.pi, 8)
        dome_base = body_top + 0.45 * cap_h
        dome = np.stack([cap_r * np.cos(a), dome_base + 0.55 * cap_h * np.sin(a)], axis=1)
        cap = np.vstack([[[neck_r, body_top], [cap_r, body_top]], dome])
    parts = [Part(revolve(body), 0), Part(revolve(np.asarray(cap, dtype=float)), 1)]
    return parts, p
