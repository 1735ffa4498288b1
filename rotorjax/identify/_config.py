"""Identification studies as TOML files: loading and validation.

Every problem is reported as one line naming the file, the field and the value, raised as
`ConfigError` (a `rotorjax.RotorjaxError`, so the CLI exits with code 2). The format is
documented in the README ("Identification config format").
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np

from .._errors import RotorjaxError
from .._validate import check_keys, number
from ..analyses import node_index
from ..model import Rotor, check_path, field_of_path, get_value, load_model
from ._fit import OPTIMIZERS, FitOptions
from ._measurements import KINDS, WHIRLS, Measurement, peak_amplitude
from ._parameters import SCALES, Parameter
from ._peaks import DEFAULT_WINDOW, OFS


class ConfigError(RotorjaxError):
    """An identification config is malformed (one line naming the field and value)."""


_TOP = ("title", "description", "model", "fit", "measurement", "parameter")
_FIT = ("optimizer", "starts", "seed", "tolerance", "max_iterations", "accept_sigma")
_MEAS = (
    "name",
    "kind",
    "hz",
    "sigma_hz",
    "rpm",
    "order",
    "whirl",
    "mode",
    "unbalance",
    "probe",
    "of",
    "window_hz",
    "amplitude",
    "sigma_amplitude",
    "note",
)
_FREQ_ONLY = ("rpm", "mode")
_CRIT_ONLY = ("order",)
_PEAK_ONLY = ("unbalance", "probe", "of", "window_hz", "amplitude", "sigma_amplitude")
_UNBALANCE = ("at", "kg_m", "phase_deg")
_PARAM = ("path", "lower", "upper", "scale", "initial", "prior_sigma", "link", "note")


@dataclasses.dataclass(frozen=True)
class Study:
    """A loaded identification study.

    Fields:
        source: the config file (for messages).
        rotor: the model (`Rotor`).
        model: the `model` entry as written.
        measurements, parameters: tuples of `Measurement` / `Parameter`.
        options: `FitOptions` (quiet is set by the caller).
        starts, seed: multi-start count and seed.
        accept_sigma: a target counts as reached when |predicted - measured| <= this x sigma.
        title: optional title.
    """

    source: str
    rotor: Rotor
    model: str
    measurements: tuple
    parameters: tuple
    options: FitOptions
    starts: int = 4
    seed: int = 0
    accept_sigma: float = 3.0
    title: str = ""


def _keys(table, allowed, where):
    check_keys(table, allowed, where, ConfigError)


def _num(table, key, where, *, required=False, **kw):
    return number(table, key, where, ConfigError, required=required, **kw)


def _int(table, key, where, *, default, low=1, high=None):
    if key not in table:
        return default
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, int) or v < low or (high is not None and v > high):
        rng = f"from {low} to {high}" if high is not None else f">= {low}"
        raise ConfigError(f"{where}.{key}: must be an integer {rng}, got {v!r}")
    return v


def _str(table, key, where, *, choices=None, default=None, required=False):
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


def _path(rotor, value, where):
    if not isinstance(value, str):
        raise ConfigError(f"{where}: expected a model value path (a string), got {value!r}")
    try:
        return check_path(rotor, value)
    except RotorjaxError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def _only(table, where, keys, kind):
    for key in keys:
        if key in table:
            raise ConfigError(f'{where}.{key}: only for kind = "{kind}", got {table[key]!r}')


def _on_node(positions, value, where):
    try:
        node_index(positions, value, where)
    except RotorjaxError as exc:
        raise ConfigError(str(exc)) from None


def _response_peak(table, where, name, hz, sigma, rotor) -> list:
    _only(table, where, _FREQ_ONLY, "natural_frequency")
    _only(table, where, _CRIT_ONLY, "critical_speed")
    if "whirl" in table:
        raise ConfigError(
            f'{where}.whirl: not for kind = "response_peak" (the peak '
            f"nearest hz in window_hz is used), got {table['whirl']!r}"
        )
    positions = rotor.node_positions()
    if "unbalance" not in table:
        raise ConfigError(
            f'{where}.unbalance: missing required key (kind = "response_peak" needs at least one '
            f"{{at = m, kg_m = kg m, phase_deg = deg}})"
        )
    ub = table["unbalance"]
    if isinstance(ub, dict):
        ub = [ub]
    if not isinstance(ub, list) or not ub:
        raise ConfigError(
            f"{where}.unbalance: expected a list of tables {{at, kg_m[, phase_deg]}} (at least one), got {ub!r}"
        )
    unbalance = []
    for j, u in enumerate(ub):
        w = f"{where}.unbalance[{j}]"
        _keys(u, _UNBALANCE, w)
        at = _num(u, "at", w, required=True)
        _on_node(positions, at, f"{w}.at")
        kg = _num(u, "kg_m", w, required=True, positive=True)
        ph = _num(u, "phase_deg", w, default=0.0)
        unbalance.append((at, kg, ph))
    probe = _num(table, "probe", where, required=True)
    _on_node(positions, probe, f"{where}.probe")
    of = _str(table, "of", where, choices=OFS, default="major")
    if "window_hz" in table:
        win = table["window_hz"]
        if (
            not isinstance(win, list)
            or len(win) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in win)
        ):
            raise ConfigError(f"{where}.window_hz: expected [low, high] (Hz of rotation, finite numbers), got {win!r}")
        lo, hi = float(win[0]), float(win[1])
        if not 0 < lo < hz < hi:
            raise ConfigError(f"{where}.window_hz: must satisfy 0 < low < hz ({hz:g}) < high, got [{lo:g}, {hi:g}]")
    else:
        lo, hi = hz * (1.0 - DEFAULT_WINDOW), hz * (1.0 + DEFAULT_WINDOW)
    peak = Measurement(
        "response_peak", hz, sigma, name, unbalance=tuple(unbalance), probe=probe, of=of, window_hz=(lo, hi)
    )
    amp = _num(table, "amplitude", where, positive=True)
    sig = _num(table, "sigma_amplitude", where, positive=True)
    if (amp is None) != (sig is None):
        have, need = ("amplitude", "sigma_amplitude") if sig is None else ("sigma_amplitude", "amplitude")
        raise ConfigError(f"{where}.{need}: missing required key (given {have} = {table[have]!r}; both or neither)")
    if amp is None:
        return [peak]
    return [peak, peak_amplitude(peak, amp, sig)]


def _measurement(table, where, i, rotor) -> list:
    """The measurements of one [[measurement]] table (two for a response peak with its
    amplitude: the speed, then the amplitude named "<name> amplitude")."""
    _keys(table, _MEAS, where)
    kind = _str(table, "kind", where, choices=KINDS, required=True)
    hz = _num(table, "hz", where, required=True, positive=True)
    sigma = _num(table, "sigma_hz", where, required=True, positive=True)
    name = _str(table, "name", where, default=f"measurement {i + 1}")
    if kind == "response_peak":
        return _response_peak(table, where, name, hz, sigma, rotor)
    _only(table, where, _PEAK_ONLY, "response_peak")
    whirl = _str(table, "whirl", where, choices=tuple(WHIRLS))
    if kind == "natural_frequency":
        _only(table, where, _CRIT_ONLY, "critical_speed")
        rpm = _num(table, "rpm", where, default=0.0, nonnegative=True)
        mode = _int(table, "mode", where, default=None)
        if whirl is not None and rpm == 0.0:
            raise ConfigError(f"{where}.whirl: a mode at rest (rpm = 0) has no whirl direction, got {whirl!r}")
        return [Measurement(kind, hz, sigma, name, rpm=rpm, whirl=whirl, mode=mode)]
    _only(table, where, _FREQ_ONLY, "natural_frequency")
    order = _num(table, "order", where, default=1.0, positive=True)
    return [Measurement(kind, hz, sigma, name, order=order, whirl=whirl)]


def _check_physical(path, value, where, what):
    """The bound must lie in the model's range for the field (`rotorjax.model.FIELDS`)."""
    f = field_of_path(path)
    if f is not None and np.any(f.violations(value)):
        raise ConfigError(f"{where}.{what}: {f.name} must be {f.describe()}, got {value:g}")


def _parameter(table, where, rotor) -> Parameter:
    _keys(table, _PARAM, where)
    if "path" not in table:
        raise ConfigError(f"{where}.path: missing required key")
    path = _path(rotor, table["path"], f"{where}.path")
    lower = _num(table, "lower", where, required=True)
    upper = _num(table, "upper", where, required=True)
    if not lower < upper:
        raise ConfigError(f"{where}.lower: must be < upper ({upper:g}), got {lower:g}")
    scale = _str(table, "scale", where, choices=SCALES, default="log")
    if scale == "log" and lower <= 0:
        raise ConfigError(f'{where}.lower: must be > 0 for scale = "log", got {lower:g}')
    _check_physical(path, lower, where, "lower")
    _check_physical(path, upper, where, "upper")
    if "initial" in table:
        initial = _num(table, "initial", where)
        what = "initial"
    else:
        initial = float(get_value(rotor, path))
        what = f"initial (the model's value of {path})"
    if not lower < initial < upper:
        raise ConfigError(
            f"{where}.{what}: must be strictly between lower ({lower:g}) and upper ({upper:g}), got {initial:g}"
        )
    prior = _num(table, "prior_sigma", where, positive=True)
    link = table.get("link", [])
    if isinstance(link, str):
        link = [link]
    if not isinstance(link, list):
        raise ConfigError(f"{where}.link: expected a list of model value paths, got {link!r}")
    seen = {path}
    for j, other in enumerate(link):
        _path(rotor, other, f"{where}.link[{j}]")
        if other == path:
            raise ConfigError(f"{where}.link[{j}]: a parameter cannot be linked to itself, got {other!r}")
        if other in seen:
            raise ConfigError(f"{where}.link[{j}]: {other!r} is listed twice")
        seen.add(other)
    return Parameter(path, lower, upper, scale, initial, prior, tuple(link))


def study_from_dict(data: dict, *, source: str = "config", base: Path | None = None) -> Study:
    """Validate a parsed config (dict) and load its model.

    Arguments:
        data: the parsed TOML.
        source: a name for messages (the file name).
        base: directory that relative model paths are resolved against.

    Raises:
        ConfigError (or ModelError for the model file itself), one line naming the field.
    """
    w = source
    _keys(data, _TOP, w)
    model = _str(data, "model", w, required=True)
    from ..examples import EXAMPLES

    if model in EXAMPLES:
        rotor = load_model(model)
    else:
        p = Path(model)
        if not p.is_absolute() and base is not None:
            p = base / p
        if not p.is_file():
            raise ConfigError(
                f"{w}.model: no such model file or embedded example: {model!r} "
                f"(examples: {', '.join(EXAMPLES)}; paths are relative to the config file)"
            )
        rotor = load_model(str(p))

    fit_in = data.get("fit", {})
    _keys(fit_in, _FIT, f"{w}.fit")
    options = FitOptions(
        optimizer=_str(fit_in, "optimizer", f"{w}.fit", choices=OPTIMIZERS, default="levenberg-marquardt"),
        tolerance=_num(fit_in, "tolerance", f"{w}.fit", default=1e-10, positive=True),
        max_iterations=_int(fit_in, "max_iterations", f"{w}.fit", default=200, high=100000),
    )
    if not options.tolerance < 1:
        raise ConfigError(f"{w}.fit.tolerance: must be < 1, got {options.tolerance:g}")
    starts = _int(fit_in, "starts", f"{w}.fit", default=4, high=1024)
    seed = _int(fit_in, "seed", f"{w}.fit", default=0, low=0)
    accept = _num(fit_in, "accept_sigma", f"{w}.fit", default=3.0, positive=True)

    meas_in = data.get("measurement")
    if not meas_in:
        raise ConfigError(f"{w}.measurement: missing required array of tables [[measurement]] (at least one)")
    if not isinstance(meas_in, list):
        raise ConfigError(f"{w}.measurement: expected an array of tables [[measurement]], got {meas_in!r}")
    rows = [(i, m) for i, t in enumerate(meas_in) for m in _measurement(t, f"{w}.measurement[{i}]", i, rotor)]
    measurements = tuple(m for _, m in rows)
    names = [m.name for m in measurements]
    for k, (i, m) in enumerate(rows):
        if m.name in names[:k]:
            raise ConfigError(f"{w}.measurement[{i}].name: two measurements named {m.name!r}")

    par_in = data.get("parameter")
    if not par_in:
        raise ConfigError(f"{w}.parameter: missing required array of tables [[parameter]] (at least one)")
    if not isinstance(par_in, list):
        raise ConfigError(f"{w}.parameter: expected an array of tables [[parameter]], got {par_in!r}")
    parameters = []
    owner = {}
    for i, t in enumerate(par_in):
        where = f"{w}.parameter[{i}]"
        p = _parameter(t, where, rotor)
        for j, path in enumerate(p.paths):
            field = "path" if j == 0 else f"link[{j - 1}]"
            if path in owner:
                raise ConfigError(f"{where}.{field}: {path!r} is already fitted by {owner[path]}")
            owner[path] = f"parameter[{i}]" + ("" if j == 0 else f".link[{j - 1}]")
        parameters.append(p)
    title = _str(data, "title", w, default="")
    _str(data, "description", w, default="")
    return Study(
        source=source,
        rotor=rotor,
        model=model,
        measurements=measurements,
        parameters=tuple(parameters),
        options=options,
        starts=starts,
        seed=seed,
        accept_sigma=accept,
        title=title,
    )


def load_study(path: str | Path) -> Study:
    """Load and validate an identification config (TOML file)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config: no such file: {str(path)!r}")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p.name}: not a valid TOML file: {exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p.name}: not a valid TOML file: not UTF-8 text") from None
    return study_from_dict(data, source=p.name, base=p.resolve().parent)


__all__ = ["ConfigError", "Study", "load_study", "study_from_dict"]
