"""One builder per class: ``build(rng) -> (parts, params)``, indexed by class id.

Each builder draws its shape parameters from ranges of real objects (metres, z up) and returns
separately labelled sub-meshes, so labels come from construction, never from a heuristic.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from model.data.objects import bottle, eyeglasses, headphones, knife, mug, scissors
from model.data.primitives import Part

Builder = Callable[[np.random.Generator], tuple[list[Part], dict]]

BUILDERS: tuple[Builder, ...] = (
    bottle.build,
    eyeglasses.build,
    headphones.build,
    knife.build,
    mug.build,
    scissors.build,
)
