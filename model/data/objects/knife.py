"""Knives: an extruded blade outline, an optional bolster/guard (blade side) and a handle."""

from __future__ import annotations

import numpy as np

from model.data.primitives import Part, extrude, superellipse

TIPS = ("chef", "drop", "santoku", "cleaver", "bread")


def _blade_outline(p: dict) -> np.ndarray:
    """Spine on top (y > 0), cutting edge below, tip at x = blade_length."""
    length, width = p["blade_length"], p["blade_width"]
    x = np.linspace(0.0, length, 24)
    u = x / length
    tip = p["tip"]
    if tip == "chef":
        spine = np.full_like(u, 0.35 * width)
        edge = -0.65 * width * np.sqrt(np.clip(1.0 - u**3, 0.0, 1.0))
    elif tip == "drop":
        spine = 0.35 * width - 0.4 * width * np.clip((u - 0.7) / 0.3, 0, 1) ** 2
        edge = -0.65 * width * np.sqrt(np.clip(1.0 - u**4, 0.0, 1.0))
    elif tip == "santoku":
        spine = 0.35 * width * np.sqrt(np.clip(1.0 - u**4, 0.0, 1.0)) - 0.3 * width * u**6
        edge = np.full_like(u, -0.65 * width)
        edge[-1] = spine[-1]
    elif tip == "cleaver":
        spine = np.full_like(u, 0.3 * width)
        edge = np.full_like(u, -0.7 * width)
    else:
        spine = np.full_like(u, 0.4 * width)
        edge = -0.4 * width * np.sqrt(np.clip(1.0 - u**8, 0.0, 1.0)) - 0.2 * width
        spine = np.minimum(spine, 0.4 * width * np.sqrt(np.clip(1.0 - u**8, 0.0, 1.0)) + 0.05 * width)
    top = np.stack([x, spine], axis=1)
    bottom = np.stack([x, edge], axis=1)[::-1]
    return np.vstack([top, bottom[1:]])


def build(rng: np.random.Generator) -> tuple[list[Part], dict]:
    p = {
        "blade_length": float(rng.uniform(0.08, 0.22)),
        "blade_width": float(rng.uniform(0.016, 0.05)),
        "blade_thickness": float(rng.uniform(0.0015, 0.003)),
        "tip": str(rng.choice(TIPS)),
        "handle_length": float(rng.uniform(0.08, 0.13)),
        "handle_width": float(rng.uniform(0.016, 0.028)),
        "handle_thickness": float(rng.uniform(0.011, 0.022)),
        "handle_roundness": float(rng.uniform(2.5, 8.0)),
        "guard": str(rng.choice(("none", "bolster", "guard"))),
    }
    if p["tip"] == "cleaver":
        p["blade_width"] = max(p["blade_width"], 0.04)
    width = p["blade_width"]
    blade_outline = _blade_outline(p)
    # Overlap the blade into the handle slightly so the parts touch, like a real tang.
    blade_outline[:, 0] -= 0.002
    parts = [Part(extrude(blade_outline, p["blade_thickness"]), 0)]
    handle_y = 0.35 * width - 0.5 * p["handle_width"]
    if p["tip"] in ("cleaver",):
        handle_y = 0.3 * width - 0.5 * p["handle_width"]
    guard_len = 0.0
    if p["guard"] != "none":
        guard_len = 0.012 if p["guard"] == "bolster" else 0.006
        guard_h = p["handle_width"] * (1.05 if p["guard"] == "bolster" else 1.6)
        outline = superellipse(guard_len, guard_h, 6.0, 32) + [-guard_len / 2, handle_y]
        parts.append(Part(extrude(outline, p["handle_thickness"] * 1.05), 0))
    outline = superellipse(p["handle_length"], p["handle_width"], p["handle_roundness"], 64)
    outline[:, 0] -= p["handle_length"] / 2 + guard_len
    # A gentle belly along the handle, as most kitchen knives have.
    belly = 0.08 * p["handle_width"] * np.sin(np.pi * (outline[:, 0] + guard_len) / -p["handle_length"])
    outline[:, 1] += handle_y + np.where(outline[:, 1] < 0, -belly, 0.0)
    parts.append(Part(extrude(outline, p["handle_thickness"]), 1))
    return parts, p
