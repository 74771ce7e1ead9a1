"""The class table: the one place that says which objects exist and what is graspable on each.

Every other module (generator, network head masking, metrics, the HTTP schemas) reads ids,
names and colours from here so that they can never drift apart.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass

NUM_CLASSES = 6
NUM_PARTS = 2 * NUM_CLASSES  # graspable / non-graspable per class

GRASPABLE_RGB: tuple[int, int, int] = (220, 30, 30)  # red
NON_GRASPABLE_RGB: tuple[int, int, int] = (240, 200, 30)  # yellow


@dataclass(frozen=True)
class ObjectClass:
    """One object class and the part a person holds to carry it."""

    id: int
    name: str
    graspable_part: str
    non_graspable_part: str
    # how many separate pieces a gripper can take (two rings, two temples): grasp regions
    # that touch (rings at the pivot, folded temples) are split until there are this many
    grasp_regions: int = 1


CLASSES: tuple[ObjectClass, ...] = (
    ObjectClass(0, "bottle", "cap (closure)", "body, shoulder and neck"),
    ObjectClass(1, "eyeglasses", "temples (the two arms)", "front: rims, lenses and bridge", grasp_regions=2),
    ObjectClass(2, "headphones", "headband", "ear cups, pads and yokes"),
    ObjectClass(3, "knife", "handle", "blade, including bolster or guard"),
    ObjectClass(4, "mug", "handle", "body"),
    ObjectClass(5, "scissors", "ring handles (finger loops)", "blades and pivot", grasp_regions=2),
)

_BY_NAME = {c.name: c for c in CLASSES}


class UnknownClassError(ValueError):
    """Raised for a class id or name that is not in the table."""


def resolve_class(value: int | str) -> ObjectClass:
    """Accept an id (0..5, as int or digit string) or a case-insensitive name.

    Clients send whichever they have at hand (curl users type names, planners send ids), so
    both forms are resolved here once.
    """
    if isinstance(value, bool):
        raise UnknownClassError(f"class {value!r} is not a class id or name")
    if isinstance(value, int):
        if 0 <= value < NUM_CLASSES:
            return CLASSES[value]
        raise UnknownClassError(f"class id {value} is out of range; use 0..{NUM_CLASSES - 1} or one of {class_names()}")
    text = str(value).strip().lower()
    # ASCII digits only: str.isdigit() also accepts '¹' or '٣', which int() refuses or reads
    # as a class the client did not type.
    if re.fullmatch(r"-?[0-9]{1,11}", text):
        return resolve_class(int(text))
    if text in _BY_NAME:
        return _BY_NAME[text]
    shown = text if len(text) <= 40 else text[:40] + "..."
    raise UnknownClassError(f"unknown class {shown!r}; use an id 0..{NUM_CLASSES - 1} or one of {class_names()}")


def class_names() -> list[str]:
    """Names in id order."""
    return [c.name for c in CLASSES]


def require_class_names(names: Iterable[str], rule: str) -> None:
    """Refuse a post-processing rule (``rule``, as the message names it) for classes that do not
    exist: a card or a command line naming one would otherwise serve nothing, silently."""
    unknown = sorted(set(names) - set(class_names()))
    if unknown:
        raise ValueError(f"{rule} for unknown classes {unknown}: use {sorted(class_names())}")


def parse_class_names(text: str) -> list[str]:
    """``knife`` or ``knife,4`` (class names or ids) as class names, in order, each once: the
    form the class-list rules take on a command line; UnknownClassError names a bad item."""
    return list(dict.fromkeys(resolve_class(item.strip()).name for item in text.split(",") if item.strip()))


def parse_class_values(text: str, value: str) -> dict[str, float]:
    """``mug=1,bottle=0.5`` (class names or ids) as {class name: number}, the form the per-class
    rules take on a command line; ValueError names the item that is not ``NAME=<value>``."""
    values: dict[str, float] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        name, sep, number = item.partition("=")
        if not sep:
            raise ValueError(f"{item!r} is not NAME={value}")
        values[resolve_class(name.strip()).name] = float(number)
    return values


def part_id(class_id: int, graspable: int) -> int:
    """The 12-way part id: 2 * class_id + graspable flag."""
    return 2 * class_id + graspable


def label_rgb(graspable: int) -> tuple[int, int, int]:
    """Display colour for a graspable flag, shared by the preview, PLY output and reports."""
    return GRASPABLE_RGB if graspable else NON_GRASPABLE_RGB
