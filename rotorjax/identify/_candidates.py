"""Candidate files of `rotorjax design` (TOML): what could be measured next.

Each `[[candidate]]` is a measurement template of a study file's `[[measurement]]` kind, without
its measured value (and file); every list-valued key expands to one candidate per combination
(a run-up curve's `rpm`, its speed points, excepted). `cost` (optional, > 0, default 1) is the
relative cost of each expanded candidate. Kinds: "natural_frequency" (a rap test at rest or a
frequency at speed; `mode` is required: a candidate is paired by its position, there is no
measured value to pair by) and "response_curve" (`rpm` = "START:STOP:NUM" or a list of speeds;
the phase is measured when `sigma_phase_deg` is given; a relative amplitude error `sigma_rel`).
`[[trial_weight]]` (`at` m, `kg_m` kg m, `phase_deg` deg, default 0; list-valued keys expand; optional
`cost`, default 1): a run with that known unbalance added to the study's; every response_curve
candidate gets a twin measured in that run (`trial_weight = {at, kg_m, phase_deg}` in its
[[measurement]] table), at the curve's cost plus the trial weight's (each twin pays for its
weight: costs add per candidate, a run shared by several pickups is not discounted).
Every problem is one line naming the field and value (`ConfigError`, exit code 2 in the CLI).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np

from ._peaks import QUANTITIES
from ._tables import ConfigError, Context, keys, num, on_node, read_toml, string
from .kinds import COMMON_KEYS, REGISTRY, check_table_keys
from .kinds.response_curve import DIRECTIONS, TRIAL_KEYS, Curve, phase_sigma, relative_sigma, trial_weight

#: the kinds a candidate may be
CANDIDATE_KINDS = ("natural_frequency", "response_curve")
#: a candidate's own key besides its kind's
CANDIDATE_KEYS = ("cost",)
_TOP = ("candidate", "trial_weight")
#: keys a candidate must not have: the measured value, the data file
_MEASURED = {"natural_frequency": ("hz",), "response_curve": ("file", "sigma", "rpm_range")}


@dataclasses.dataclass(frozen=True)
class Candidate:
    """One expanded candidate.

    Fields:
        entry: its `[[measurement]]` table as a user would paste it into the study file
            (every key but the measured value and file).
        measurement: the measurement (placeholder measured values: only its rows' sigmas and
            its pairing matter for the information).
        cost: relative cost.
        source: "candidate[i]" of the file, for messages.
    """

    entry: dict
    measurement: object
    cost: float
    source: str


def _speeds(value, where):
    """A run-up's speeds: "START:STOP:NUM" (rpm) or a list of speeds (rpm), >= 2 of them, > 0."""
    if isinstance(value, str):
        parts = value.split(":")
        try:
            if len(parts) != 3:
                raise ValueError
            start, stop, n = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise ConfigError(f'{where}.rpm: expected "START:STOP:NUM" (rpm), got {value!r}') from None
        if not (math.isfinite(start) and math.isfinite(stop) and 0 < start < stop and n >= 2):
            raise ConfigError(f'{where}.rpm: expected "START:STOP:NUM" with 0 < START < STOP, NUM >= 2, got {value!r}')
        return np.linspace(start, stop, n)
    ok = isinstance(value, list) and len(value) >= 2
    ok = ok and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    if not ok or min(value) <= 0:
        raise ConfigError(f'{where}.rpm: expected "START:STOP:NUM" or a list of >= 2 speeds > 0 (rpm), got {value!r}')
    return np.asarray(value, dtype=float)


def _curve(table, where, ctx):
    if not ctx.unbalances:
        raise ConfigError(
            f'{where}.kind: "response_curve" needs the study\'s [[unbalance]] (name, at, kg_m, phase_deg), which '
            "drives it; none is given"
        )
    if "rpm" not in table:
        raise ConfigError(f'{where}.rpm: missing required key ("START:STOP:NUM" or a list of speeds, rpm)')
    rpm = _speeds(table["rpm"], where)
    probe = num(table, "probe", where, required=True)
    on_node(ctx.rotor.node_positions(), probe, f"{where}.probe")
    direction = string(table, "direction", where, choices=DIRECTIONS, required=True)
    quantity = string(table, "quantity", where, choices=tuple(QUANTITIES), default="displacement")
    rel = relative_sigma(table, where)
    phased = "sigma_phase_deg" in table
    sph = phase_sigma(table, where)
    if phased and direction == "major":
        raise ConfigError(
            f'{where}.sigma_phase_deg: direction "major" (the orbit\'s major semi-axis) has no phase, got {sph:g}'
        )
    n = rpm.shape[0]
    text = f"{100 * rel:g} %" + (f", {sph:g} deg" if phased else "")
    ones = np.ones(n)
    return Curve(
        "response_curve",
        table["name"],
        "",
        probe,
        direction,
        quantity,
        rpm,
        ones,
        np.zeros(n) if phased else None,
        np.full(n, rel),
        sph,
        text,
        trial_weight(table, where, ctx),
    )


def _trial_weights(data, source, ctx):
    """The expanded [[trial_weight]] entries: [(table {at, kg_m, phase_deg}, cost, where)]."""
    tables = data.get("trial_weight", [])
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise ConfigError(f"{source}.trial_weight: expected an array of tables [[trial_weight]], got {tables!r}")
    out = []
    for i, t in enumerate(tables):
        where = f"{source}.trial_weight[{i}]"
        keys(t, (*TRIAL_KEYS, "cost"), where)
        cost = num(t, "cost", where, default=1.0, positive=True)
        for key in TRIAL_KEYS:
            if isinstance(t.get(key), list) and not t[key]:
                raise ConfigError(f"{where}.{key}: an empty list expands to no trial weight, got []")
        listed = [k for k in TRIAL_KEYS if isinstance(t.get(k), list)]
        for combo in itertools.product(*(t[k] for k in listed)):
            one = {k: t[k] for k in TRIAL_KEYS if k in t and k not in listed}
            one.update(zip(listed, combo))
            trial_weight({"trial_weight": one}, where, ctx)  # checked: one line naming the field
            out.append(({"at": one["at"], "kg_m": one["kg_m"], "phase_deg": one.get("phase_deg", 0.0)}, cost, where))
    return out


def _one(table, where, ctx):
    kind = table["kind"]
    if kind == "natural_frequency":
        if "mode" not in table:
            raise ConfigError(
                f"{where}.mode: missing required key for a candidate (a candidate is paired by its mode: "
                "there is no measured value to pair by)"
            )
        return REGISTRY[kind].from_table(dict(table, hz=1.0), where, ctx)[0]
    return _curve(table, where, ctx)


def _expand(table, kind, where):
    """Tables of every combination of the list-valued keys (a run-up curve's rpm excepted)."""
    fixed = {"rpm"} if kind == "response_curve" else set()
    listed = [k for k, v in table.items() if isinstance(v, list) and k not in fixed]
    if not listed:
        return [dict(table)]
    for k in listed:
        if not table[k]:
            raise ConfigError(f"{where}.{k}: an empty list expands to no candidate, got []")
    return [dict(table, **dict(zip(listed, combo))) for combo in itertools.product(*(table[k] for k in listed))]


def candidates_from_dict(data: dict, study: Any, *, source: str = "candidates", base: Path | None = None) -> tuple:
    """The expanded candidates (`Candidate`) of a parsed candidate file, read against `study`."""
    keys(data, _TOP, source)
    tables = data.get("candidate")
    if not tables:
        raise ConfigError(f"{source}.candidate: missing required array of tables [[candidate]] (at least one)")
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise ConfigError(f"{source}.candidate: expected an array of tables [[candidate]], got {tables!r}")
    ctx = Context(rotor=study.rotor, base=base, unbalances=tuple(getattr(study, "unbalances", ())))
    trials = _trial_weights(data, source, ctx)
    if trials and not any(t.get("kind") == "response_curve" for t in tables):
        raise ConfigError(
            f"{source}.trial_weight: a trial weight acts on response_curve candidates (a run's 1X response); "
            f"none is given, got {data['trial_weight']!r}"
        )
    out = []
    for i, t in enumerate(tables):
        where = f"{source}.candidate[{i}]"
        kind = string(t, "kind", where, choices=CANDIDATE_KINDS, required=True)
        for key in _MEASURED[kind]:
            if key in t:
                raise ConfigError(f"{where}.{key}: a candidate has no measured value or file, got {t[key]!r}")
        own = (*COMMON_KEYS, *CANDIDATE_KEYS, *REGISTRY[kind].keys, *(("rpm",) if kind == "response_curve" else ()))
        check_table_keys(REGISTRY[kind], {k: v for k, v in t.items() if k not in own}, where)
        keys(t, own, where)
        cost = num(t, "cost", where, default=1.0, positive=True)
        string(t, "name", where)
        tables_i = _expand({k: v for k, v in t.items() if k != "cost"}, kind, where)
        for j, table in enumerate(tables_i):
            name = table.get("name")
            if not isinstance(name, str) or not name:
                name = f"candidate {len(out) + 1}"
            elif len(tables_i) > 1:
                name = f"{name} {j + 1}"
            table = dict(table, name=name)
            out.append(Candidate(table, _one(table, where, ctx), float(cost), where))
            if kind != "response_curve" or "trial_weight" in table:
                continue
            for n, (tw, tcost, twhere) in enumerate(trials):
                twin = dict(table, name=f"{name} + trial weight {n + 1}", trial_weight=dict(tw))
                out.append(Candidate(twin, _one(twin, twhere, ctx), float(cost + tcost), f"{where} with {twhere}"))
    seen = {}
    for c in out:  # one measurement per mode and speed: the candidates are paired one-to-one
        m = c.measurement
        if m.kind == "natural_frequency":
            key = (m.rpm, m.mode, m.whirl)
            if key in seen:
                raise ConfigError(
                    f"{c.source}.mode: mode {m.mode} at {m.rpm:g} rpm is already a candidate ({seen[key]}), "
                    f"got {m.mode!r}"
                )
            seen[key] = c.source
    names = [c.measurement.name for c in out]
    for k, c in enumerate(out):
        if c.measurement.name in names[:k]:
            raise ConfigError(f"{c.source}.name: two candidates named {c.measurement.name!r}")
    return tuple(out)


def load_candidates(path: str | Path, study: Any) -> tuple:
    """Load and validate a candidate file (TOML) against `study`: the expanded `Candidate`s."""
    data, name, base = read_toml(path, "candidates")
    return candidates_from_dict(data, study, source=name, base=base)


__all__ = ["CANDIDATE_KINDS", "Candidate", "candidates_from_dict", "load_candidates"]
