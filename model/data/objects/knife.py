"""Knives: an extruded blade outline, an optional bolster or guard (blade side) and a handle.

A knife is first given a ``style`` (kitchen, dagger, paring, butter, steak, cleaver, long
handle, table), which sets the ranges of its blade and handle: real knives differ most in how long
the handle is against the blade, and a network that has only seen handles shorter than the blade
puts the handle on the wrong end of a paring knife or a dagger.

Real knives also have handles as wide and as flat as their blades (one-piece table knives, thin
scales on a full tang; in a coarse voxel map the handle is then no thicker than the blade), so the
handle's width is often drawn relative to the blade's and some handles are flat slabs: a network
that has only seen thick handles reads thickness as "handle" and finds no handle on those.
"""

from __future__ import annotations

import numpy as np

from model.data.primitives import Part, extrude, power, superellipse

TIPS = ("chef", "drop", "santoku", "cleaver", "bread", "dagger", "round")
# style: (blade length, blade width, tips, handle length as a share of the blade, guards)
STYLES: dict[str, tuple[tuple[float, float], tuple[float, float], tuple[str, ...], tuple[float, float], tuple[str, ...]]] = {
    "kitchen": ((0.10, 0.22), (0.02, 0.05), ("chef", "drop", "santoku", "bread"), (0.45, 0.9), ("none", "bolster", "guard")),
    "dagger": ((0.09, 0.2), (0.02, 0.04), ("dagger",), (0.55, 0.9), ("cross", "guard")),
    "paring": ((0.05, 0.09), (0.012, 0.022), ("chef", "drop"), (1.0, 1.6), ("none", "bolster")),
    "butter": ((0.08, 0.12), (0.014, 0.022), ("round",), (0.7, 1.1), ("none",)),
    "steak": ((0.09, 0.13), (0.014, 0.022), ("drop", "bread"), (0.6, 1.0), ("none", "bolster")),
    "cleaver": ((0.12, 0.2), (0.06, 0.1), ("cleaver",), (0.55, 0.9), ("none", "bolster")),
    "long_handle": ((0.06, 0.12), (0.014, 0.03), ("chef", "drop", "santoku"), (1.1, 1.5), ("none", "bolster", "guard")),
    "table": ((0.08, 0.12), (0.014, 0.024), ("round", "drop"), (0.9, 1.3), ("none",)),
}
# how often each style is drawn: kitchen knives are the most common in kitchens and in collections
STYLE_WEIGHTS = {"kitchen": 0.38, "dagger": 0.08, "paring": 0.08, "butter": 0.06, "steak": 0.08, "cleaver": 0.08, "long_handle": 0.12, "table": 0.12}
HANDLES = ("oval", "round", "square", "tapered")
# share of knives (other than table knives, whose handles are always flat) whose handle width is
# drawn relative to the blade's, and share whose handle is a flat slab
RELATIVE_WIDTH_SHARE = 0.5
FLAT_HANDLE_SHARE = 0.2


def _blade_outline(p: dict) -> np.ndarray:
    """Spine on top (y > 0), cutting edge below, tip at x = blade_length."""
    length, width = p["blade_length"], p["blade_width"]
    x = np.linspace(0.0, length, 24)
    u = x / length
    tip = p["tip"]
    if tip == "chef":
        spine = np.full_like(u, 0.35 * width)
        edge = -0.65 * width * np.sqrt(np.clip(1.0 - power(u, 3), 0.0, 1.0))
    elif tip == "drop":
        spine = 0.35 * width - 0.4 * width * np.clip((u - 0.7) / 0.3, 0, 1) ** 2
        edge = -0.65 * width * np.sqrt(np.clip(1.0 - power(u, 4), 0.0, 1.0))
    elif tip == "santoku":
        spine = 0.35 * width * np.sqrt(np.clip(1.0 - power(u, 4), 0.0, 1.0)) - 0.3 * width * power(u, 6)
        edge = np.full_like(u, -0.65 * width)
        edge[-1] = spine[-1]
    elif tip == "cleaver":
        spine = np.full_like(u, 0.3 * width)
        edge = np.full_like(u, -0.7 * width)
    elif tip == "dagger":  # symmetric, double-edged, tapering straight to the point
        half = 0.5 * width * power(1.0 - u, 0.9) + 1e-4
        spine, edge = half, -half
    elif tip == "round":  # a butter knife: parallel edges ending in a round end
        end = np.sqrt(np.clip(1.0 - np.clip((u - 0.8) / 0.2, 0, 1) ** 2, 0.0, 1.0))
        spine, edge = 0.5 * width * end + 1e-4, -0.5 * width * end - 1e-4
    else:
        spine = np.full_like(u, 0.4 * width)
        edge = -0.4 * width * np.sqrt(np.clip(1.0 - power(u, 8), 0.0, 1.0)) - 0.2 * width
        spine = np.minimum(spine, 0.4 * width * np.sqrt(np.clip(1.0 - power(u, 8), 0.0, 1.0)) + 0.05 * width)
    top = np.stack([x, spine], axis=1)
    bottom = np.stack([x, edge], axis=1)[::-1]
    return np.vstack([top, bottom[1:]])


def _spine_offset(p: dict) -> float:
    """Where the handle's centre line sits on the blade's y axis: level with the spine's side for
    kitchen blades, on the centre line for symmetric ones."""
    if p["tip"] in ("dagger", "round"):
        return 0.0
    top = 0.3 if p["tip"] == "cleaver" else 0.35
    return top * p["blade_width"] - 0.5 * p["handle_width"]


def build(rng: np.random.Generator) -> tuple[list[Part], dict]:
    style = str(rng.choice(list(STYLE_WEIGHTS), p=list(STYLE_WEIGHTS.values())))
    length_range, width_range, tips, handle_share, guards = STYLES[style]
    p = {
        "style": style,
        "blade_length": float(rng.uniform(*length_range)),
        "blade_width": float(rng.uniform(*width_range)),
        "blade_thickness": float(rng.uniform(0.0015, 0.003)),
        "tip": str(rng.choice(tips)),
        "handle_share": float(rng.uniform(*handle_share)),
        "handle_width": float(rng.uniform(0.014, 0.028)),
        "handle_thickness": float(rng.uniform(0.009, 0.022)),
        "handle_shape": str(rng.choice(HANDLES)),
        "handle_roundness": float(rng.uniform(2.5, 8.0)),
        "guard": str(rng.choice(guards)),
    }
    p["handle_length"] = float(np.clip(p["handle_share"] * p["blade_length"], 0.06, 0.16))
    # Flat and relative-width handles are drawn for every style, table knives always have both.
    relative_width, flat = rng.uniform(size=2) < (RELATIVE_WIDTH_SHARE, FLAT_HANDLE_SHARE)
    if style == "table" or relative_width:
        p["handle_width"] = float(np.clip(p["blade_width"] * rng.uniform(0.55, 1.5), 0.01, 0.04))
    if style == "table" or flat:
        p["handle_shape"] = "flat"
        p["handle_thickness"] = float(rng.uniform(1.5, 4.0) * p["blade_thickness"])
        p["handle_roundness"] = float(rng.uniform(3.0, 6.0))
    if p["handle_shape"] == "round":
        p["handle_roundness"] = 2.0
        p["handle_thickness"] = p["handle_width"] * 0.9
    elif p["handle_shape"] == "square":
        p["handle_roundness"] = 10.0
    width = p["blade_width"]
    blade_outline = _blade_outline(p)
    # Overlap the blade into the handle slightly so the parts touch, like a real tang.
    blade_outline[:, 0] -= 0.002
    parts = [Part(extrude(blade_outline, p["blade_thickness"]), 0)]
    handle_y = _spine_offset(p)
    guard_len = 0.0
    if p["guard"] != "none":
        guard_len = {"bolster": 0.012, "guard": 0.006, "cross": 0.007}[p["guard"]]
        height = {"bolster": 1.05, "guard": 1.6}.get(p["guard"], 0.0) * p["handle_width"]
        if p["guard"] == "cross":  # a cross-guard reaches well past blade and handle on both sides
            height = max(width, p["handle_width"]) * 2.6
        outline = superellipse(guard_len, height, 6.0, 32) + [-guard_len / 2, handle_y]
        parts.append(Part(extrude(outline, p["handle_thickness"] * 1.05), 0))
    outline = superellipse(p["handle_length"], p["handle_width"], p["handle_roundness"], 64)
    outline[:, 0] -= p["handle_length"] / 2 + guard_len
    along = (outline[:, 0] + guard_len) / -p["handle_length"]  # 0 at the guard, 1 at the butt
    if p["handle_shape"] == "tapered":  # narrower (or wider) towards the butt
        outline[:, 1] *= 1.0 + (float(rng.uniform(0.65, 1.25)) - 1.0) * along
    # A gentle belly along the handle, as most kitchen knives have.
    belly = 0.08 * p["handle_width"] * np.sin(np.pi * along)
    outline[:, 1] += handle_y + np.where(outline[:, 1] < 0, -belly, 0.0)
    parts.append(Part(extrude(outline, p["handle_thickness"]), 1))
    return parts, p
