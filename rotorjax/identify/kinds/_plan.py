"""The rows of a list of measurements (`Plan`, made by `rotorjax.identify.kinds.make_plan`):
their predictions by family (`predict`), weighted residuals (`weighted`) and whether each
measurement is reached (`within`)."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from . import _response
from . import spectral as _spectral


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
