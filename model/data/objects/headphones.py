"""Over-ear headphones: a swept headband (graspable), yokes, ear cups and pads."""

from __future__ import annotations

import numpy as np
import trimesh

from model.data.primitives import Part, rotation, tube


def build(rng: np.random.Generator) -> tuple[list[Part], dict]:
    p = {
        "half_width": float(rng.uniform(0.065, 0.09)),
        "band_height": float(rng.uniform(0.08, 0.115)),
        "band_width": float(rng.uniform(0.012, 0.035)),
        "band_thickness": float(rng.uniform(0.003, 0.009)),
        "band_sweep_deg": float(rng.uniform(150.0, 185.0)),
        "cup_radius": float(rng.uniform(0.03, 0.048)),
        "cup_depth": float(rng.uniform(0.018, 0.035)),
        "cup_oval": float(rng.uniform(1.0, 1.35)),
        "pad_depth": float(rng.uniform(0.008, 0.02)),
        "yoke": str(rng.choice(("fork", "stem"))),
    }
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
        cup.apply_translation(cup_centre)
        pad = trimesh.creation.cylinder(radius=cup_r * 0.92, height=p["pad_depth"], sections=32)
        pad.apply_transform(rotation("y", 0.5 * np.pi))
        pad.apply_scale([1.0, 1.0, p["cup_oval"]])
        pad.apply_translation(cup_centre - [side * (depth + p["pad_depth"]) / 2, 0, 0])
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
