"""Eyeglasses: rims, lenses and a bridge (the front) and two temples (graspable).

A ``style`` sets the front first, since the front is what the temples have to be told from:
full-rim frames (lenses or none), sunglasses (large lenses, heavy rims and temples), half-rim
frames (a rim over the top of each lens only) and rimless ones (lenses alone, with the bridge and
the hinges fixed to them). A quarter of the frames of every style have straight temples (sports
and reading glasses), and temples may be folded.
"""

from __future__ import annotations

import numpy as np

from model.data.primitives import Part, extrude, rotation, superellipse, tube

# metres from the front's plane back to the hinges: more than a rim's radius plus a temple's
HINGE_SETBACK = 0.008
# style: (lens width, lens height, rim radius, temple radius) ranges in metres, rim ("full",
# "top" or "none"), share with lenses, and how often it is drawn
STYLES = {
    "full_rim": ((0.042, 0.058), (0.026, 0.048), (0.0012, 0.0028), (0.0012, 0.0025), "full", 0.6, 0.45),
    "sunglasses": ((0.05, 0.066), (0.04, 0.056), (0.002, 0.0035), (0.0018, 0.003), "full", 1.0, 0.2),
    "half_rim": ((0.044, 0.058), (0.026, 0.042), (0.0012, 0.0024), (0.0012, 0.0022), "top", 1.0, 0.15),
    "rimless": ((0.042, 0.056), (0.026, 0.044), (0.0012, 0.0018), (0.0011, 0.002), "none", 1.0, 0.2),
}
STRAIGHT_TEMPLE_SHARE = 0.25
# a half rim runs over the outline from this share of the lens height below its centre upwards
HALF_RIM_LOW = -0.15
FOLDED_CLEARANCE = 0.012  # metres between a folded temple's tip and the far hinge
LENS_THICKNESS = {"full": 0.0015, "top": 0.002, "none": 0.0025}


def _top_arc(outline: np.ndarray, low: float) -> np.ndarray:
    """The run of a closed outline's points above ``low``, in order (the outline starts on the
    right at mid-height, so the run wraps around its first point)."""
    keep = outline[:, 1] > low
    start = int(np.flatnonzero(~keep)[-1]) + 1  # the first kept point after the last dropped one
    rolled = np.roll(outline, -start, axis=0)
    return rolled[: int(keep.sum())]


def build(rng: np.random.Generator) -> tuple[list[Part], dict]:
    style = str(rng.choice(list(STYLES), p=[s[-1] for s in STYLES.values()]))
    widths, heights, rims, temples, rim, lens_share, _ = STYLES[style]
    p = {
        "style": style,
        "rim": rim,
        "lens_width": float(rng.uniform(*widths)),
        "lens_height": float(rng.uniform(*heights)),
        "lens_exponent": float(rng.uniform(2.0, 5.0)),
        "bridge_width": float(rng.uniform(0.014, 0.024)),
        "rim_radius": float(rng.uniform(*rims)),
        "temple_length": float(rng.uniform(0.12, 0.15)),
        "temple_radius": float(rng.uniform(*temples)),
        "fold_deg": float(rng.choice([0.0, 0.0, rng.uniform(0.0, 90.0), 90.0])),
        "end_bend_deg": float(rng.uniform(0.0, 35.0)),
        "lenses": bool(rng.random() < lens_share),
    }
    if rng.random() < STRAIGHT_TEMPLE_SHARE:
        p["end_bend_deg"] = 0.0
    lw, lh = p["lens_width"], p["lens_height"]
    parts: list[Part] = []
    outline = superellipse(lw, lh, p["lens_exponent"], 48)
    centre_x = 0.5 * p["bridge_width"] + 0.5 * lw
    for side in (-1.0, 1.0):
        # The front lies in the x-z plane; temples run back along -y.
        if rim != "none":
            arc = outline if rim == "full" else _top_arc(outline, HALF_RIM_LOW * lh)
            path = np.stack([arc[:, 0] + side * centre_x, np.zeros(len(arc)), arc[:, 1]], axis=1)
            parts.append(Part(tube(path, p["rim_radius"], closed=rim == "full", sides=8), 0))
        if p["lenses"]:
            # Inside a full rim the lens sits in the rim's groove; a rimless lens is the front.
            lens = extrude(outline * (0.97 if rim == "full" else 1.0), LENS_THICKNESS[rim])
            lens.apply_transform(rotation("x", 0.5 * np.pi))
            lens.apply_translation([side * centre_x, 0.0, 0.0])
            parts.append(Part(lens, 0))
    t = np.linspace(0.0, 1.0, 9)
    bridge = np.stack(
        [(t - 0.5) * (p["bridge_width"] + 0.004), np.zeros_like(t), 0.25 * lh + 0.004 * np.sin(np.pi * t)], axis=1
    )
    parts.append(Part(tube(bridge, p["rim_radius"] * 1.1, sides=8), 0))

    hinge_x = centre_x + 0.5 * lw + 0.002
    if p["fold_deg"] > 60.0:
        # A folded temple ends inside the frame's width: running on past the far hinge it would
        # cut through that hinge's end piece (real tips bend down and tuck in behind it).
        p["temple_length"] = min(p["temple_length"], 2.0 * hinge_x - FOLDED_CLEARANCE)
    length = p["temple_length"]
    s = np.linspace(0.0, 1.0, 24)
    straight = 0.72
    bend = np.radians(p["end_bend_deg"])
    y = -length * np.minimum(s, straight) - length * np.maximum(s - straight, 0) * np.cos(bend)
    z = -length * np.maximum(s - straight, 0) * np.sin(bend)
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
