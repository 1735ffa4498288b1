"""The band condition of response peaks that name a `band_hz` (`band_check`): the measured
peaks of one curve naming one band must be the curve's largest peaks in it, clearly marked;
and the start reported as the best when exact fits differ only in it (`best_in_band`)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax.numpy as jnp
import numpy as np

from . import kinds
from ._fit import CONVERGED_REASONS
from ._peaks import QUANTITIES, band_peaks
from ._problem import Problem
from .kinds.response_peak import peak_spec

#: a fitted response peak is one of a band's peaks when they agree to this fraction of its sigma
BAND_MATCH_SIGMA = 0.1
#: and it is "clearly marked" only when it reaches this fraction of the band's largest peak (on
#: a linear resonance curve a maximum below a tenth of the largest is hardly seen)...
BAND_MIN_RELATIVE = 0.1
#: ...and stands out of its own valleys by this ratio (`prominence_ratio`): sqrt(2), the
#: half-power level, so that the peak is a resolved resonance and not the top of a nearly flat
#: stretch of the curve (exact fits of two peak speeds can otherwise put a "maximum" of a few
#: per cent on a flat curve, which no one reading a resonance curve would call a peak)
BAND_MIN_PROMINENCE = math.sqrt(2.0)


def band_check(problem: Problem, z: Any, predicted: Any) -> list:
    """The band condition of the response peaks that name a `band_hz`: the measured peaks of
    one curve (probe, of, quantity, unbalance) naming one band must be the curve's largest
    peaks in it, at the model at natural coordinates z with predicted rows `predicted`.

    Returns one dict per (curve, band): "band" (low, high) Hz, "curve" (a description),
    "measurements" (their names), "peaks" [(Hz, amplitude), ...] largest first (the
    quantity's unit), "unit", "ok" (each fitted peak is one of the n largest, n the number
    of measurements, at least `BAND_MIN_RELATIVE` of the largest and `BAND_MIN_PROMINENCE`
    above its valleys; a fitted peak matches a band peak within `BAND_MATCH_SIGMA` x its
    sigma), "text" (one line)."""
    groups = {}
    for i, m in enumerate(problem.measurements):
        if m.kind != "response_peak" or m.band_hz is None:
            continue
        sp = peak_spec(m)
        key = (dataclasses.replace(sp, window_hz=(0.0, 0.0), near_hz=0.0), m.band_hz)
        groups.setdefault(key, []).append(i)
    if not groups:
        return []
    z = jnp.asarray(z)
    rotor, unbalance = problem.rotor_at(z), problem.unbalance_at(z)
    pred = np.asarray(predicted)
    out = []
    for (sp, band), idx in groups.items():
        hz, amp, prom = band_peaks(rotor, sp, band, unbalance if sp.study_unbalance else None, prominence=True)
        n = len(idx)
        top = hz[:n]
        ok = len(top) == n
        for i in idx:
            p = pred[problem.plan.slices[i]][0]
            tol = BAND_MATCH_SIGMA * problem.measurements[i].sigma_hz
            ok = ok and bool(np.isfinite(p) and np.any(np.abs(top - p) <= tol))
        weak = ok and bool(amp[n - 1] < BAND_MIN_RELATIVE * amp[0])
        flat = ok and not weak and bool(np.min(prom[:n]) < BAND_MIN_PROMINENCE)
        ok = ok and not weak and not flat
        ms = [problem.measurements[i] for i in idx]
        unit = QUANTITIES[sp.quantity][0]
        scale, shown = (1e3, "mm/s") if unit == "m/s" else (1e6, "um") if unit == "m" else (1.0, unit)
        listed = ", ".join(f"{h:.2f} Hz ({scale * a:.3g} {shown})" for h, a in zip(hz, amp)) or "none"
        curve = f"{sp.quantity} {sp.of} at z = {sp.probe:g} m"
        if ok:
            verdict = f"the measured peaks are its {n} largest"
        elif weak:
            verdict = (
                f"its {n} largest, but the smallest of them is under {BAND_MIN_RELATIVE:g} of the largest "
                "(not clearly marked)"
            )
        elif flat:
            verdict = (
                f"its {n} largest, but one rises only {np.min(prom[:n]):.3g} x above its valleys, under "
                f"{BAND_MIN_PROMINENCE:.3g} (the half-power level: not clearly marked)"
            )
        else:
            verdict = f"NOT its {n} largest (the measured peaks must be the largest in the band)"
        out.append(
            {
                "band": tuple(band),
                "curve": curve,
                "measurements": [m.name for m in ms],
                "peaks": [(float(h), float(a)) for h, a in zip(hz, amp)],
                "unit": unit,
                "ok": bool(ok),
                "text": f"{band[0]:g}-{band[1]:g} Hz, {curve}: peaks {listed}; {verdict}",
            }
        )
    return out


def best_in_band(problem: Problem, study, res, best: int, threshold: float) -> int:
    """The start reported as the best: `best` (the lowest loss), unless the study has response
    peaks with a band condition (`band_check`) that `best` fails while another start that fits
    acceptably (converged, chi-square <= threshold, every measurement within accept_sigma)
    meets it: then the lowest-loss such start. Exact fits differ in loss by rounding (~1e-23),
    so which of them is lowest must not decide whether the study succeeds."""
    if not any(m.kind == "response_peak" and m.band_hz is not None for m in problem.measurements):
        return best
    losses = np.asarray(res.loss)
    rows = np.asarray(res.residuals)[:, : problem.n_data]
    acceptable = [
        int(i)
        for i in np.argsort(np.where(np.isfinite(losses), losses, np.inf), kind="stable")
        if losses[i] <= threshold
        and int(np.asarray(res.reason)[i]) in CONVERGED_REASONS
        and np.all(kinds.within(problem.plan, rows[i], study.accept_sigma))
    ]
    if best not in acceptable:
        return best
    sigma, measured = np.asarray(problem.sigma), np.asarray(problem.measured)
    param = problem.parameterisation
    for i in [best] + [j for j in acceptable if j != best]:
        # predicted rows from the fit's residuals (the band reads peak rows in Hz: no wrapping)
        z = param.natural_from_u(jnp.asarray(res.u[i]))
        if all(b["ok"] for b in band_check(problem, z, measured + sigma * rows[i])):
            return i
    return best


__all__ = [
    "BAND_MATCH_SIGMA",
    "BAND_MIN_PROMINENCE",
    "BAND_MIN_RELATIVE",
    "band_check",
    "best_in_band",
]
