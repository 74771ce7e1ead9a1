"""Bottles: a closed revolved body (base, wall, shoulder, neck) and a revolved cap (graspable).

A ``style`` (water, wine, beer, short) sets the proportions first, since what tells a cap from a
neck is the body's shape around it: a wine bottle's long neck, a short wide jar-like bottle, a
pump dispenser's tall cap.
"""

from __future__ import annotations

import numpy as np

from model.data.primitives import Part, revolve

PROFILES = ("cylinder", "tapered", "waisted", "rounded")
CAPS = ("screw", "sport", "dome", "pump")
# style: (height, radius, neck height, neck ratio, cap height) ranges in metres, caps, how often drawn
STYLES = {
    "water": ((0.15, 0.32), (0.026, 0.05), (0.008, 0.04), (0.3, 0.55), (0.012, 0.03), ("screw", "sport", "dome"), 0.5),
    "wine": ((0.26, 0.34), (0.034, 0.045), (0.06, 0.1), (0.3, 0.4), (0.015, 0.035), ("screw", "dome"), 0.15),
    "beer": ((0.18, 0.26), (0.028, 0.035), (0.04, 0.07), (0.35, 0.5), (0.008, 0.014), ("screw",), 0.15),
    "short": ((0.1, 0.16), (0.04, 0.056), (0.008, 0.025), (0.35, 0.6), (0.015, 0.03), ("screw", "dome", "pump"), 0.2),
}


def build(rng: np.random.Generator) -> tuple[list[Part], dict]:
    style = str(rng.choice(list(STYLES), p=[s[-1] for s in STYLES.values()]))
    heights, radii, necks, neck_ratios, caps, cap_styles, _ = STYLES[style]
    p = {
        "style": style,
        "height": float(rng.uniform(*heights)),
        "radius": float(rng.uniform(*radii)),
        "profile": str(rng.choice(PROFILES)),
        "shoulder_fraction": float(rng.uniform(0.08, 0.28)),
        "neck_ratio": float(rng.uniform(*neck_ratios)),
        "neck_height": float(rng.uniform(*necks)),
        "cap_style": str(rng.choice(cap_styles)),
        "cap_height": float(rng.uniform(*caps)),
        "cap_flare": float(rng.uniform(1.08, 1.3)),
    }
    if p["cap_style"] == "pump":  # collar, stem and head: a tall cap
        p["cap_height"] = float(rng.uniform(0.035, 0.06))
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
    elif p["cap_style"] == "pump":
        collar = body_top + 0.35 * cap_h
        stem_r, head_r = max(0.3 * cap_r, 0.003), max(0.8 * cap_r, 0.008)
        cap = [
            [neck_r, body_top], [cap_r, body_top], [cap_r, collar], [stem_r, collar + 0.001],
            [stem_r, top - 0.008], [head_r, top - 0.008], [head_r, top], [0.0, top],
        ]
    else:
        a = np.linspace(0.0, 0.5 * np.pi, 8)
        dome_base = body_top + 0.45 * cap_h
        dome = np.stack([cap_r * np.cos(a), dome_base + 0.55 * cap_h * np.sin(a)], axis=1)
        cap = np.vstack([[[neck_r, body_top], [cap_r, body_top]], dome])
    parts = [Part(revolve(body), 0), Part(revolve(np.asarray(cap, dtype=float)), 1)]
    return parts, p
