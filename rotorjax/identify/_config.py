"""Identification studies as TOML files: loading and validation.

Every problem is reported as one line naming the file, the field and the value, raised as
`ConfigError` (a `rotorjax.RotorjaxError`, so the CLI exits with code 2). The format is
documented in the README ("Identification config format").
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from .._errors import RotorjaxError
from ..model import Rotor, check_path, field_of_path, load_model
from ._fit import OPTIMIZERS, FitOptions
from ._parameters import SCALES, UNBALANCE, UNBALANCE_FIELDS, Parameter, base_value, unbalance_path
from ._prior import PRIOR_FORMAT, SAMPLERS, PosteriorOptions, parse_prior
from ._tables import ConfigError, Context, integer, keys, num, on_node, read_toml, string
from .kinds import KINDS, REGISTRY, allowed_keys, check_table_keys

_TOP = ("title", "description", "model", "fit", "measurement", "parameter", "unbalance", "posterior")
_FIT = ("optimizer", "starts", "candidates", "seed", "tolerance", "max_iterations", "accept_sigma", "family")
_UNBALANCE = ("name", "at", "kg_m", "phase_deg", "note")
_PARAM = ("path", "lower", "upper", "scale", "initial", "prior_sigma", "prior", "link", "note")
_POSTERIOR = ("sampler", "chains", "warmup", "samples", "seed")


@dataclasses.dataclass(frozen=True)
class Study:
    """A loaded identification study.

    Fields:
        source: the config file (for messages).
        rotor: the model (`Rotor`).
        model: the `model` entry as written.
        measurements, parameters: tuples of `Measurement` / `Parameter`.
        options: `FitOptions` (quiet is set by the caller).
        starts: local fits (the initial values plus the best distinct screened candidates);
            None: `default_starts` for the number of parameters.
        candidates: size of the space-filling screen over the bounds; None:
            `default_candidates`; 0: no screen (starts spread at random, the initial values first).
        seed: seed of the screen's design (and of random starts).
        accept_sigma: a target counts as reached when |predicted - measured| <= this x sigma.
        family: explore the family of acceptable fits where the data leave directions free
            (`rotorjax.identify.solution_family`; default true).
        title: optional title.
        unbalances: the [[unbalance]] entries, ((name, at m, kg_m kg m, phase_deg), ...);
            they act in every response measurement (run-up curves, and response peaks
            without their own unbalance).
        posterior: the `[posterior]` table (`PosteriorOptions`), None without one.
    """

    source: str
    rotor: Rotor
    model: str
    measurements: tuple
    parameters: tuple
    options: FitOptions
    starts: int | None = None
    seed: int = 0
    candidates: int | None = None
    accept_sigma: float = 3.0
    family: bool = True
    title: str = ""
    unbalances: tuple = ()
    posterior: PosteriorOptions | None = None


_keys = keys
_num = num
_int = integer
_str = string


def _path(rotor, value, where, unbalances=()):
    if not isinstance(value, str):
        raise ConfigError(f"{where}: expected a model value path (a string), got {value!r}")
    hit = unbalance_path(value) if value.startswith(UNBALANCE + ".") else None
    if value.startswith(UNBALANCE + "."):
        names = [u[0] for u in unbalances]
        if hit is None or hit[0] not in names:
            name = value.split(".")[1] if value.count(".") >= 1 else value
            have = ", ".join(names) if names else "none: add [[unbalance]] name, at, kg_m, phase_deg"
            raise ConfigError(f"{where}: no unbalance named {name!r} for {value!r} (unbalances: {have})")
        if hit[1] not in UNBALANCE_FIELDS:
            raise ConfigError(
                f"{where}: {value!r}: an unbalance has the values {', '.join(UNBALANCE_FIELDS)}, got {hit[1]!r}"
            )
        return value
    try:
        return check_path(rotor, value)
    except RotorjaxError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def _unbalances(data, w, rotor) -> tuple:
    """The study's [[unbalance]] entries: ((name, at, kg_m, phase_deg), ...)."""
    ub = data.get("unbalance", [])
    if isinstance(ub, dict):
        ub = [ub]
    if not isinstance(ub, list):
        raise ConfigError(f"{w}.unbalance: expected an array of tables [[unbalance]], got {ub!r}")
    out = []
    positions = rotor.node_positions()
    for i, t in enumerate(ub):
        where = f"{w}.unbalance[{i}]"
        _keys(t, _UNBALANCE, where)
        name = _str(t, "name", where, default=f"u{i + 1}")
        if "." in name or not name:
            raise ConfigError(f"{where}.name: must be a non-empty name without dots, got {name!r}")
        if name in [u[0] for u in out]:
            raise ConfigError(f"{where}.name: two unbalances named {name!r}")
        at = _num(t, "at", where, required=True)
        on_node(positions, at, f"{where}.at")
        kg = _num(t, "kg_m", where, required=True, positive=True)
        ph = _num(t, "phase_deg", where, default=0.0)
        out.append((name, at, kg, ph))
    return tuple(out)


def _measurement(table, where, i, ctx) -> list:
    """The measurements of one [[measurement]] table (a kind may give several: a response
    peak with its amplitude gives the speed, then the amplitude named "<name> amplitude")."""
    _keys(table, allowed_keys(), where)
    kind = REGISTRY[_str(table, "kind", where, choices=KINDS, required=True)]
    check_table_keys(kind, table, where)
    table = dict(table, name=_str(table, "name", where, default=f"measurement {i + 1}"))
    return kind.from_table(table, where, ctx)


def _check_physical(path, value, where, what):
    """The bound must lie in the model's range for the field (`rotorjax.model.FIELDS`)."""
    f = field_of_path(path)
    if f is not None and np.any(f.violations(value)):
        raise ConfigError(f"{where}.{what}: {f.name} must be {f.describe()}, got {value:g}")


def _parameter(table, where, rotor, unbalances=()) -> Parameter:
    _keys(table, _PARAM, where)
    if "path" not in table:
        raise ConfigError(f"{where}.path: missing required key")
    path = _path(rotor, table["path"], f"{where}.path", unbalances)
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
        initial = base_value(rotor, unbalances, path)
        what = f"initial (the model's value of {path})"
    if not lower < initial < upper:
        raise ConfigError(
            f"{where}.{what}: must be strictly between lower ({lower:g}) and upper ({upper:g}), got {initial:g}"
        )
    prior = _num(table, "prior_sigma", where, positive=True)
    shape = table.get("prior", "uniform")
    spec = parse_prior(shape)
    if spec is None:
        raise ConfigError(f"{where}.prior: must be {PRIOR_FORMAT}, got {shape!r}")
    if spec[0] != "uniform" and prior is not None:
        raise ConfigError(f"{where}.prior: use prior_sigma or a non-uniform prior, not both, got ({shape!r})")
    if spec[0] == "lognormal" and scale == "linear" and lower < 0:
        raise ConfigError(f"{where}.prior: a lognormal prior needs lower >= 0, got lower = {lower:g} ({shape!r})")
    link = table.get("link", [])
    if isinstance(link, str):
        link = [link]
    if not isinstance(link, list):
        raise ConfigError(f"{where}.link: expected a list of model value paths, got {link!r}")
    seen = {path}
    for j, other in enumerate(link):
        _path(rotor, other, f"{where}.link[{j}]", unbalances)
        if other == path:
            raise ConfigError(f"{where}.link[{j}]: a parameter cannot be linked to itself, got {other!r}")
        if other in seen:
            raise ConfigError(f"{where}.link[{j}]: {other!r} is listed twice")
        seen.add(other)
    return Parameter(path, lower, upper, scale, initial, prior, tuple(link), shape.strip())


def _posterior(data, w) -> PosteriorOptions | None:
    """The `[posterior]` table, None when the study has none."""
    if "posterior" not in data:
        return None
    t = data["posterior"]
    where = f"{w}.posterior"
    if not isinstance(t, dict):
        raise ConfigError(f"{where}: expected a table [posterior], got {t!r}")
    _keys(t, _POSTERIOR, where)
    d = PosteriorOptions()
    return PosteriorOptions(
        sampler=_str(t, "sampler", where, choices=SAMPLERS, default=d.sampler),
        chains=_int(t, "chains", where, default=d.chains, high=64),
        warmup=_int(t, "warmup", where, default=d.warmup, low=10, high=100000),
        samples=_int(t, "samples", where, default=d.samples, low=10, high=1000000),
        seed=_int(t, "seed", where, default=d.seed, low=0),
    )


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
    starts = _int(fit_in, "starts", f"{w}.fit", default=None, high=1024)
    candidates = _int(fit_in, "candidates", f"{w}.fit", default=None, low=0, high=100000)
    seed = _int(fit_in, "seed", f"{w}.fit", default=0, low=0)
    accept = _num(fit_in, "accept_sigma", f"{w}.fit", default=3.0, positive=True)
    family = fit_in.get("family", True)
    if not isinstance(family, bool):
        raise ConfigError(f"{w}.fit.family: expected true or false, got {family!r}")

    meas_in = data.get("measurement")
    if not meas_in:
        raise ConfigError(f"{w}.measurement: missing required array of tables [[measurement]] (at least one)")
    if not isinstance(meas_in, list):
        raise ConfigError(f"{w}.measurement: expected an array of tables [[measurement]], got {meas_in!r}")
    unbalances = _unbalances(data, w, rotor)
    ctx = Context(rotor=rotor, base=base, unbalances=unbalances)
    rows = [(i, m) for i, t in enumerate(meas_in) for m in _measurement(t, f"{w}.measurement[{i}]", i, ctx)]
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
        p = _parameter(t, where, rotor, unbalances)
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
        candidates=candidates,
        accept_sigma=accept,
        family=family,
        title=title,
        unbalances=unbalances,
        posterior=_posterior(data, w),
    )


def load_study(path: str | Path) -> Study:
    """Load and validate an identification config (TOML file)."""
    data, name, base = read_toml(path, "config")
    return study_from_dict(data, source=name, base=base)


__all__ = ["ConfigError", "Study", "load_study", "study_from_dict"]
