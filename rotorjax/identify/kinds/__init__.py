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

import dataclasses
from typing import Any

import jax.numpy as jnp
import numpy as np

from .._tables import ConfigError
from . import _response, frf, mode_shape, response_curve
from . import spectral as _spectral
from ._base import COMMON_KEYS, Kind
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


@dataclasses.dataclass(frozen=True, eq=False)
class Plan:
    """The rows of a list of measurements (static).

    Fields:
        measurements: the measurements.
        slices: per measurement, its rows.
        spectral_index: positions of the spectral-family measurements; layout: their
            `Layout` (indices relative to that sub-list).
        response_index: positions of the response-family measurements; response: their
            `ResponsePlan` (None when there are none).
        measured, sigma, wrap: per row.
    """

    measurements: tuple
    slices: tuple
    spectral_index: tuple
    layout: object
    response_index: tuple
    response: object
    direct_index: tuple
    measured: np.ndarray
    sigma: np.ndarray
    wrap: np.ndarray

    @property
    def spectral(self) -> tuple:
        return tuple(self.measurements[i] for i in self.spectral_index)

    @property
    def response_slices(self) -> tuple:
        return tuple(self.slices[i] for i in self.response_index)

    @property
    def spectral_rows(self) -> np.ndarray:
        return np.array([self.slices[i].start for i in self.spectral_index], dtype=int)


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


def predict(plan: Plan, rotor, unbalance, pairing, reduction="full", *, spectral=True, bases=None, with_whirl=False):
    """Predicted rows (R,) and paired positions (M,: 0 where a kind pairs nothing); with
    `with_whirl` also the whirl code of each paired mode (M,: +1 / -1, 0 where none).

    Arguments:
        plan: from `make_plan`.
        rotor: the model (traced welcome).
        unbalance: (kg_m (U,), phase_deg (U,)) of the study's unbalances (traced welcome), or
            None when the study has none.
        pairing: arrays of `rotorjax.identify.pair` for the spectral measurements.
        reduction: of the modes and critical speeds ("full" or a basis size).
        spectral: False: the spectral rows are left at 0 (their caller fills them).
        bases: the run-up curves' `_response.bases` of `rotor` when the caller has them
            (not solved again).
    """
    R = plan.measured.shape[0]
    rows = jnp.zeros(R)
    pos = jnp.zeros(len(plan.measurements), jnp.int32)
    whirl = jnp.zeros(len(plan.measurements), jnp.int32)
    if plan.spectral_index and spectral:
        hz, p, w = _spectral.predict(
            rotor, plan.layout, pairing, unbalance=unbalance, reduction=reduction, with_whirl=True
        )
        rows = rows.at[plan.spectral_rows].set(hz)
        pos = pos.at[np.asarray(plan.spectral_index)].set(p)
        whirl = whirl.at[np.asarray(plan.spectral_index)].set(w)
    if plan.response is not None:
        rows = _response.predict_rows(plan.response, rotor, unbalance, rows, plan.response_slices, bs=bases)
    for i in plan.direct_index:
        rows = rows.at[plan.slices[i]].set(plan.measurements[i].predict_rows(rotor))
    return (rows, pos, whirl) if with_whirl else (rows, pos)


def weighted(plan: Plan, predicted_rows, measured_rows):
    """(predicted - measured) / sigma per row, angle rows wrapped into (-pi, pi]."""
    d = predicted_rows - measured_rows
    d = jnp.where(jnp.asarray(plan.wrap), jnp.angle(jnp.exp(1j * d)), d)
    return d / jnp.asarray(plan.sigma)


def within(plan: Plan, r, accept_sigma: float) -> np.ndarray:
    """Per row: is its measurement reached? A one-row measurement when |r| <= accept_sigma; a
    curve (n rows) when its chi-square is consistent with its rows, sum r^2 / n <= 1 +
    accept_sigma sqrt(2 / n) (accept_sigma standard deviations of the chi-square with n
    degrees of freedom: a per-point rule would fail a good fit of 500 points by chance)."""
    r = np.asarray(r)[: plan.measured.shape[0]]
    ok = np.abs(r) <= accept_sigma
    for s in plan.slices:
        n = s.stop - s.start
        if n > 1:
            ok[s] = np.mean(r[s] ** 2) <= 1.0 + accept_sigma * np.sqrt(2.0 / n)
    return ok


def screened(problem) -> int:
    """Candidates the kinds' own search screens for `problem` (0 when it does not apply)."""
    from ._search import screen_size

    return screen_size(problem)


def search_starts(problem, data, make_problem, *, seed=0, quiet=True):
    """Starting points (K, P) that the kinds' own search proposes for `problem` (best first),
    or None: run-up curves eliminate the unbalance, screen and fit locally (`_search`)."""
    from ._search import starts

    return starts(problem, data, make_problem, seed=seed, quiet=quiet)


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
]
