"""Reading TOML tables of an identification config: the error class and the field helpers that
every measurement kind and the config loader share (each raises one line naming the field and
the value)."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

from .._errors import RotorjaxError
from .._validate import check_keys, number
from ..analyses import node_index


class ConfigError(RotorjaxError):
    """An identification config is malformed (one line naming the field and value)."""


@dataclasses.dataclass(frozen=True)
class Context:
    """What a measurement table is read against.

    Fields:
        rotor: the study's model.
        base: directory that relative file names are resolved against (None: the working one).
        unbalances: the study's `[[unbalance]]` entries ((name, at m, kg_m kg m, phase_deg), ...).
    """

    rotor: object
    base: Path | None = None
    unbalances: tuple = ()


def keys(table, allowed, where):
    check_keys(table, allowed, where, ConfigError)


def num(table, key, where, *, required=False, **kw):
    return number(table, key, where, ConfigError, required=required, **kw)


def integer(table, key, where, *, default, low=1, high=None):
    if key not in table:
        return default
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, int) or v < low or (high is not None and v > high):
        rng = f"from {low} to {high}" if high is not None else f">= {low}"
        raise ConfigError(f"{where}.{key}: must be an integer {rng}, got {v!r}")
    return v


def string(table, key, where, *, choices=None, default=None, required=False):
    if key not in table:
        if required:
            raise ConfigError(f"{where}.{key}: missing required key")
        return default
    v = table[key]
    if not isinstance(v, str):
        raise ConfigError(f"{where}.{key}: expected a string, got {v!r}")
    if choices is not None and v not in choices:
        raise ConfigError(f"{where}.{key}: must be one of {', '.join(choices)}, got {v!r}")
    return v


def on_node(positions, value, where):
    try:
        return node_index(positions, value, where)
    except RotorjaxError as exc:
        raise ConfigError(str(exc)) from None


def number_pair(table, key, where, what):
    """`[low, high]` of finite numbers with low < high, or None when absent."""
    if key not in table:
        return None
    v = table[key]
    if (
        not isinstance(v, list)
        or len(v) != 2
        or any(isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) for x in v)
    ):
        raise ConfigError(f"{where}.{key}: expected [low, high] ({what}, finite numbers), got {v!r}")
    lo, hi = float(v[0]), float(v[1])
    if not lo < hi:
        raise ConfigError(f"{where}.{key}: must satisfy low < high, got [{lo:g}, {hi:g}]")
    return lo, hi


def resolve(base, name, where):
    """A file name from the config, relative to the config's directory."""
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{where}: expected a file name (a string), got {name!r}")
    p = Path(name)
    if not p.is_absolute() and base is not None:
        p = Path(base) / p
    return p


__all__ = ["ConfigError", "Context"]


def read_toml(path, what: str) -> tuple:
    """(table, file name, folder) of a TOML file; a missing, non-TOML or non-UTF-8 file is one
    `ConfigError` line (`what` names the file's role: "config", "candidates")."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{what}: no such file: {str(path)!r}")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p.name}: not a valid TOML file: {exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p.name}: not a valid TOML file: not UTF-8 text") from None
    return data, p.name, p.resolve().parent
