"""Training configs: read a TOML file and check it before any work starts.

A mistake in a config used to surface late or not at all: a backwards jitter range failed at the
first batch, after minutes of building resample caches; a misspelt key (``jiter``) or an
optimiser other than Adam was silently ignored, so a run trained on something other than what
its file said. Every field the training code reads is checked here, when the file is loaded, and
the error names the file, the field and what to write instead.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from model.classes import class_names
from model.data.augment import ROTATIONS
from model.data.dataset import SENSOR_KINDS, VARIANTS
from model.geometry.neighbourhood import GRAPHS, METHODS
from model.network.build import ARCHITECTURES


class ConfigError(ValueError):
    """A training config that cannot be trained as written; the message says how to fix it."""


Check = Callable[[Any], str | None]  # None when the value is fine, else what it must be


def _number(low: float, *, above: bool = False) -> Check:
    def check(value: Any) -> str | None:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if ok and (value > low if above else value >= low):
            return None
        return f"a number {'>' if above else '>='} {low:g}"

    return check


def _integer(low: int) -> Check:
    def check(value: Any) -> str | None:
        return None if isinstance(value, int) and not isinstance(value, bool) and value >= low else f"a whole number >= {low}"

    return check


def _probability(*, one: bool) -> Check:
    """A number in [0, 1], or in [0, 1) where ``one`` is False."""
    want = f"a probability in [0, 1{']' if one else ')'}"
    return lambda value: None if _number(0.0)(value) is None and (value <= 1 if one else value < 1) else want


def _one_of(*options: Any) -> Check:
    return lambda value: None if value in options else f"one of {list(options)}"


def _of_type(kind: type, label: str) -> Check:
    return lambda value: None if isinstance(value, kind) else label


def _range(low: float, *, above: bool = False) -> Check:
    """A ``[low, high]`` pair with ``low <= high``, both at least (or over) ``low``."""

    def check(value: Any) -> str | None:
        want = f"[low, high] with {low:g} {'<' if above else '<='} low <= high"
        if not isinstance(value, list) or len(value) != 2 or any(_number(low, above=above)(v) for v in value):
            return want
        return None if value[0] <= value[1] else want

    return check


def _jitter(value: Any) -> str | None:
    if _number(0.0)(value) is None or _range(0.0)(value) is None:
        return None
    return "a sigma >= 0 or a range [low, high] with 0 <= low <= high"


def _existing_file(value: Any) -> str | None:
    if isinstance(value, str) and Path(value).is_file():
        return None
    return "the path of a checkpoint that exists (relative to the repository root)"


def _class_repeat(value: Any) -> str | None:
    want = f"a table of class name = visits per epoch (a whole number >= 1), names from {list(class_names())}"
    if not isinstance(value, dict):
        return want
    return None if all(n in class_names() and _integer(1)(v) is None for n, v in value.items()) else want


def _resample(value: Any) -> str | None:
    kinds = ("resample", *VARIANTS, *SENSOR_KINDS)
    return None if isinstance(value, list) and all(v in kinds for v in value) else f"a list of kinds from {list(kinds)}"


def _sensor_kinds(value: Any) -> str | None:
    return None if isinstance(value, list) and all(v in SENSOR_KINDS for v in value) else f"a list of kinds from {list(SENSOR_KINDS)}"


# field: (required, check). Optional fields have their defaults in the code that reads them.
TOP: dict[str, tuple[bool, Check]] = {
    "name": (True, _of_type(str, "a run name (a string)")),
    "seed": (True, _integer(0)),
    "dataset_seed": (True, _integer(0)),
    "k": (True, _integer(1)),
    "neighbourhood": (True, _one_of(*METHODS)),
    "graph": (False, _one_of(*GRAPHS)),
    "weighted_loss": (True, _of_type(bool, "true or false")),
    "lr": (True, _number(0.0, above=True)),
    "phases": (True, _of_type(list, "a list of [[phases]] tables")),
    "augmentation": (True, _of_type(dict, "an [augmentation] table")),
    "architecture": (False, _one_of(*sorted(ARCHITECTURES))),
    "network": (False, _of_type(dict, "a [network] table of keyword arguments for the architecture")),
    "optimizer": (False, _one_of("adam")),
    "schedule": (False, _one_of("cosine", "constant")),
    "min_lr": (False, _number(0.0)),
    "weight_decay": (False, _number(0.0)),
    "dropout": (False, _probability(one=False)),
    "threads": (False, _integer(1)),
    "init_from": (False, _existing_file),
    "class_repeat": (False, _class_repeat),
    "val_points": (False, _integer(1)),
    "val_kinds": (False, _sensor_kinds),
}
PHASE: dict[str, tuple[bool, Check]] = {
    "points": (True, _integer(1)),
    "epochs": (True, _integer(1)),
    "batch": (True, _integer(1)),
    "subsets": (True, _integer(1)),
}
AUGMENTATION: dict[str, tuple[bool, Check]] = {
    "mirror": (False, _of_type(bool, "true or false")),
    "rotation": (False, _one_of(*ROTATIONS)),
    "tilt_deg": (False, _number(0.0)),
    "frame_yaw_deg": (False, _number(0.0)),
    "frame_flip": (False, _probability(one=True)),
    "scale_translate": (False, _of_type(bool, "true or false")),
    "scale_range": (False, _range(0.0, above=True)),
    "shift": (False, _number(0.0)),
    "jitter": (False, _jitter),
    "resample": (False, _resample),
}


def _check_table(table: dict, fields: dict[str, tuple[bool, Check]], where: str) -> list[str]:
    problems = [f"{where}{key} is missing" for key, (required, _) in fields.items() if required and key not in table]
    for key, value in table.items():
        if key not in fields:
            problems.append(f"{where}{key} is not a setting the training reads (known: {', '.join(fields)})")
        elif (want := fields[key][1](value)) is not None:
            problems.append(f"{where}{key} = {value!r} must be {want}")
    return problems


def check_config(config: dict, source: str = "the config") -> None:
    """Raise :class:`ConfigError` listing every problem in ``config`` at once, so that one edit
    fixes a file instead of one failed start per mistake."""
    problems = _check_table({k: v for k, v in config.items() if k != "config_file"}, TOP, "")
    for i, phase in enumerate(config.get("phases") or []):
        problems += _check_table(phase, PHASE, f"phases[{i}].") if isinstance(phase, dict) else [f"phases[{i}] must be a table"]
    if isinstance(config.get("phases"), list) and not config["phases"]:
        problems.append("phases is empty: add at least one [[phases]] table with points, epochs, batch and subsets")
    if isinstance(config.get("augmentation"), dict):
        problems += _check_table(config["augmentation"], AUGMENTATION, "augmentation.")
    lr, min_lr = config.get("lr"), config.get("min_lr")
    if _number(0.0)(lr) is None and _number(0.0)(min_lr) is None and min_lr > lr:
        problems.append(f"min_lr = {min_lr!r} must not exceed lr = {lr!r} (the cosine schedule runs from lr down to min_lr)")
    if problems:
        raise ConfigError(f"{source} cannot be trained as written:\n  " + "\n  ".join(problems))


def _read_toml(path: Path) -> dict:
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise ConfigError(f"{path} does not exist: name a file under configs/") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path} is not valid TOML: {error}") from error


def merged(base: dict, override: dict) -> dict:
    """``override`` over ``base``: tables merge key by key, anything else is replaced."""
    out = dict(base)
    for key, value in override.items():
        out[key] = merged(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def _resolved(path: Path, seen: tuple[Path, ...] = ()) -> dict:
    """A config with its ``extends`` chain applied (a path relative to the file), so every
    artefact's config states only what differs from the shared base."""
    if path.resolve() in seen:
        raise ConfigError(f"{path} extends itself through {' -> '.join(map(str, seen))}")
    config = _read_toml(path)
    parent = config.pop("extends", None)
    if parent is None:
        return config
    if not isinstance(parent, str):
        raise ConfigError(f"{path}: extends = {parent!r} must be the path of another config (a string)")
    return merged(_resolved(path.parent / parent, (*seen, path.resolve())), config)


def load_config(path: Path) -> dict:
    """A checked training config; ``config_file`` records where it came from for the weights card."""
    path = Path(path)
    config = _resolved(path)
    check_config(config, str(path))
    config["config_file"] = str(path)
    return config
