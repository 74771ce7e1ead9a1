"""Headphones: a swept headband (graspable), yokes, ear cups and pads.

A ``style`` sets the proportions first: over-ear headphones (large cups, bands from thin to
wide), on-ear ones (small shallow cups on a narrower band), wire-band ones (a thin metal or
plastic band, as on sports and studio sets) and folded ones (cups swivelled flat, as they lie in a
case or on a desk): the band's size against the cups is what the network has to find.
"""

from __future__ import annotations

import numpy as np
import trimesh

from model.data.primitives import Part, rotation, tube

# style: (half width, band height, band width, band thickness, cup radius, cup depth, pad depth)
# ranges in metres, and how often it is drawn
STYLES = {
    "over_ear": ((0.065, 0.09), (0.08, 0.115), (0.012, 0.04), (0.003, 0.009), (0.03, 0.048), (0.018, 0.035), (0.008, 0.02), 0.45),
    "on_ear": ((0.055, 0.075), (0.07, 0.1), (0.01, 0.028), (0.003, 0.007), (0.022, 0.032), (0.012, 0.022), (0.006, 0.012), 0.25),
    "wire_band": ((0.065, 0.09), (0.08, 0.11), (0.004, 0.009), (0.002, 0.004), (0.026, 0.045), (0.015, 0.03), (0.008, 0.018), 0.15),
    "folded": ((0.065, 0.09), (0.08, 0.115), (0.012, 0.035), (0.003, 0.009), (0.03, 0.045), (0.018, 0.03), (0.008, 0.018), 0.15),
}


def build(rng: np.random.Generator) -> tuple[list[Part], dict]:
    style = str(rng.choice(list(STYLES), p=[s[-1] for s in STYLES.values()]))
    half_widths, heights, widths, thicknesses, radii, depths, pads, _ = STYLES[style]
    p = {
        "style": style,
        "half_width": float(rng.uniform(*half_widths)),
        "band_height": float(rng.uniform(*heights)),
        "band_width": float(rng.uniform(*widths)),
        "band_thickness": float(rng.uniform(*thicknesses)),
        "band_sweep_deg": float(rng.uniform(150.0, 185.0)),
        "cup_radius": float(rng.uniform(*radii)),
        "cup_depth": float(rng.uniform(*depths)),
        "cup_oval": float(rng.uniform(1.0, 1.35)),
        "pad_depth": float(rng.uniform(*pads)),
        # a swivelled cup hangs from a stem: a fork would cut through it
        "yoke": "stem" if style == "folded" else str(rng.choice(("fork", "stem"))),
    }
    p["band_thickness"] = min(p["band_thickness"], p["band_width"])
    a, b = p["half_width"], p["band_height"]
    sweep = np.radians(p["band_sweep_deg"])
    theta = np.linspace(0.5 * np.pi - sweep / 2, 0.5 * np.pi + sweep / 2, 48)
    path = np.stack([a * np.cos(theta), np.zeros_like(theta), b * np.sin(theta)], axis=1)
    band = tube(path, 0.5 * p["band_width"], sides=14, aspect=p["band_thickness"] / p["band_width"])
    parts = [Part(band, 1)]

    cup_r, depth = p["cup_radius"], p["cup_depth"]
    for side in (-1.0, 1.0):
        end = path[0] if side > 0 else path[-1]
        cup_centre = np.array([end[0] + side * 0.004, 0.0, end[2] - 0.012 - cup_r * p["cup_oval"]])
        cup = trimesh.creation.cylinder(radius=cup_r, height=depth, sections=32)
        cup.apply_transform(rotation("y", 0.5 * np.pi))
        cup.apply_scale([1.0, 1.0, p["cup_oval"]])
        pad = trimesh.creation.cylinder(radius=cup_r * 0.92, height=p["pad_depth"], sections=32)
        pad.apply_transform(rotation("y", 0.5 * np.pi))
        pad.apply_scale([1.0, 1.0, p["cup_oval"]])
        pad.apply_translation([-side * (depth + p["pad_depth"]) / 2, 0, 0])
        if style == "folded":  # swivelled a quarter turn about the vertical, both pads facing one way
            cup.apply_transform(rotation("z", 0.5 * np.pi))
            pad.apply_transform(rotation("z", 0.5 * np.pi * side))
        cup.apply_translation(cup_centre)
        pad.apply_translation(cup_centre)
        top = cup_centre + [0, 0, cup_r * p["cup_oval"]]
        if p["yoke"] == "fork":
            yoke_path = np.array(
                [top + [0, -cup_r * 0.9, -0.3 * cup_r], top + [0, -cup_r * 0.5, 0.008], end + [0, 0, -0.002],
                 top + [0, cup_r * 0.5, 0.008], top + [0, cup_r * 0.9, -0.3 * cup_r]]
            )
        else:
            yoke_path = np.array([top - [0, 0, 0.004], (top + end) / 2, end + [0, 0, 0.004]])
        yoke = tube(yoke_path, 0.003, sides=8)
        parts += [Part(cup, 0), Part(pad, 0), Part(yoke, 0)]
    return parts, p
