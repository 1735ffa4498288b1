"""Measurement kinds: one module per kind and a registry.

Each kind (a `Kind`, see `_base`) reads its [[measurement]] table (`from_table`), describes
itself for reports (`describe`, `describe_pairing`, `unit`) and belongs to a family that
predicts it:

* "spectral": natural frequencies, critical speeds, run-up peaks (and their amplitudes), one
  number each, batched across measurements (`spectral`, which lists its kinds);
* "response": run-up curves, from one forced-response solve over all their speeds, and
  transfer functions (FRFs), one solve each (`_response`);
* "direct": a measurement that predicts its own rows (`m.predict_rows(rotor)`: mode shapes).

Every measurement contributes residual *rows*: `size` of them, with measured values, standard
deviations and a flag for rows that are angles (their difference is wrapped). `make_plan`
lays the rows of a list of measurements out once; `predict` gives the predicted rows and the
paired positions. The config loader, the fit and the reports iterate over these; adding a
kind means one module here and one line in `REGISTRY` (a spectral kind: in `spectral.KINDS`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._tables import ConfigError
from . import _response, _search, frf, mode_shape, response_curve
from . import spectral as _spectral
from ._base import COMMON_KEYS, Kind
from ._plan import Plan, predict, weighted, within
from ._plots import FILES as FIGURE_FILES
from ._plots import plots as figures

REGISTRY = {
    k.name: k
    for k in (
        *_spectral.KINDS,
        response_curve.KIND,
        frf.KIND,
        mode_shape.KIND,
    )
}
#: the kinds a config can name
KINDS = tuple(name for name, k in REGISTRY.items() if getattr(k, "loadable", True))


def kind_of(m) -> Kind:
    return REGISTRY[m.kind]


def check_table_keys(kind: Kind, table, where):
    """Every key of `table` belongs to `kind` (a key of another kind says which)."""
    own = set(COMMON_KEYS) | set(kind.keys)
    for key in table:
        if key in own:
            continue
        owner = next((k.name for k in REGISTRY.values() if key in k.keys and getattr(k, "loadable", True)), None)
        if owner is not None:
            raise ConfigError(f'{where}.{key}: only for kind = "{owner}", got {table[key]!r}')


def allowed_keys() -> tuple:
    out = list(COMMON_KEYS)
    for k in REGISTRY.values():
        out += [key for key in k.keys if key not in out]
    return tuple(out)


def describe_pairing(measurement: Any, position: int, whirl_code: int | None = None) -> str:
    """'mode 3 (forward) at 1800 rpm' / 'critical speed 2 (backward), 1X' for reports."""
    return kind_of(measurement).describe_pairing(measurement, position, whirl_code)


def rows_of(m):
    """(measured, sigma, wrap) rows of one measurement."""
    if hasattr(m, "rows_measured"):
        return m.rows_measured, m.rows_sigma, m.rows_wrap
    return np.array([m.value]), np.array([m.sigma]), np.array([False])


def make_plan(measurements, rotor, unbalances=()) -> Plan:
    ms = tuple(measurements)
    slices, parts, start = [], [], 0
    for m in ms:
        meas, sig, wrap = rows_of(m)
        slices.append(slice(start, start + meas.shape[0]))
        parts.append((meas, sig, wrap))
        start += meas.shape[0]
    fam = [kind_of(m).family for m in ms]
    si = tuple(i for i, f in enumerate(fam) if f == "spectral")
    # the unbalance-driven curves first, then the transfer functions (`_response.plan`)
    ri = tuple(sorted((i for i, f in enumerate(fam) if f == "response"), key=lambda i: ms[i].excitation != "unbalance"))
    spectral = tuple(ms[i] for i in si)
    cat = lambda k, dtype: np.concatenate([p[k] for p in parts]).astype(dtype) if parts else np.zeros(0, dtype)
    return Plan(
        measurements=ms,
        slices=tuple(slices),
        spectral_index=si,
        layout=_spectral.layout(spectral, rotor.n_dof),
        response_index=ri,
        response=_response.plan([ms[i] for i in ri], rotor, unbalances) if ri else None,
        direct_index=tuple(i for i, f in enumerate(fam) if f == "direct"),
        measured=cat(0, float),
        sigma=cat(1, float),
        wrap=cat(2, bool),
    )


def screened(problem) -> int:
    """Candidates the kinds' own search screens for `problem` (0 when it does not apply)."""
    return _search.screen_size(problem)


def search_starts(problem, data, make_problem, *, seed=0, quiet=True):
    """Starting points (K, P) that the kinds' own search proposes for `problem` (best first),
    or None: run-up curves eliminate the unbalance, screen and fit locally (`_search`)."""
    return _search.starts(problem, data, make_problem, seed=seed, quiet=quiet)


__all__ = [
    "FIGURE_FILES",
    "KINDS",
    "REGISTRY",
    "Kind",
    "Plan",
    "allowed_keys",
    "check_table_keys",
    "figures",
    "kind_of",
    "make_plan",
    "predict",
    "weighted",
    "within",
]
