"""Figures of the response measurements: measured against predicted Bode plots (amplitude and
phase against speed), before (starting model) and after (fitted model); the run-up curves of
the response peaks with the measured peaks marked."""

from __future__ import annotations

from pathlib import Path

import numpy as np

BODE_FILE = "bode_before_after.png"
FRF_FILE = "frf_before_after.png"
RUNUP_PEAKS_FILE = "runup_peaks_before_after.png"
FILES = (BODE_FILE, FRF_FILE, RUNUP_PEAKS_FILE)
#: speeds per Hz of rotation on the drawn run-up curves of the response peaks
CURVE_POINTS_PER_HZ = 100


def plots(result, directory) -> list:
    """Write `bode_before_after.png` (run-up curves) and `frf_before_after.png` (transfer
    functions) when the study has them, and `runup_peaks_before_after.png` when it has
    response peaks; returns the paths."""
    plan = result.problem.plan
    out = []
    if any(m.kind == "response_peak" for m in result.problem.measurements):
        out.append(_peaks_figure(result, directory))
    if plan.response is None:
        return out
    if plan.response.curves:
        out.append(_figure(result, directory, plan.response.curves, plan.response_slices, "rpm", BODE_FILE))
    if plan.response.frfs:
        k = len(plan.response.curves)
        out.append(_figure(result, directory, plan.response.frfs, plan.response_slices[k:], "hz", FRF_FILE))
    return out


def _figure(result, directory, curves, slices, x, filename):
    import matplotlib.pyplot as plt  # the user's backend; figures are saved and closed

    n = len(curves)
    phased = [c.phase_deg is not None for c in curves]
    cols = 2 if any(phased) else 1
    fig, axes = plt.subplots(n, cols, figsize=(6.5 * cols, 3.2 * n), dpi=100, squeeze=False)
    for k, (c, s) in enumerate(zip(curves, slices)):
        m = c.points
        xs = getattr(c, x)
        start = np.asarray(result.predicted_start)[s]
        fit = np.asarray(result.predicted)[s]
        ax = axes[k, 0]
        ax.semilogy(xs, c.amplitude, ".", color="k", ms=3, label="measured")
        ax.semilogy(xs, np.exp(start[:m]), "--", color="0.5", lw=1.2, label="before (starting model)")
        ax.semilogy(xs, np.exp(fit[:m]), "-", color="tab:blue", lw=1.5, label="after (fitted model)")
        ax.set_ylabel(f"{c.quantity} [{c.unit}]")
        ax.set_title(f"{c.name}: {c.describe()}", fontsize=8)
        ax.grid(alpha=0.3, which="both")
        if k == 0:
            ax.legend(fontsize=8)
        if cols == 2:
            ax = axes[k, 1]
            if c.phase_deg is not None:
                wrap = lambda a: (np.degrees(a) + 180.0) % 360.0 - 180.0
                ax.plot(xs, c.phase_deg, ".", color="k", ms=3)
                ax.plot(xs, wrap(start[m:]), "--", color="0.5", lw=1.2)
                ax.plot(xs, wrap(fit[m:]), "-", color="tab:blue", lw=1.5)
                ax.set_ylim(-180, 180)
                ax.set_yticks(range(-180, 181, 90))
                ax.set_ylabel("phase [deg]")
                ax.set_title(f"{c.name}: phase", fontsize=9)
                ax.grid(alpha=0.3)
            else:
                ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("speed [rpm]" if x == "rpm" else "frequency [Hz]")
    what = "run-up curves" if x == "rpm" else "frequency response functions"
    fig.suptitle(f"{result.study.title or result.study.source}: measured and predicted {what}")
    fig.tight_layout()
    path = Path(directory) / filename
    fig.savefig(path)
    plt.close(fig)
    return str(path)


def _peaks_figure(result, directory):
    """The run-up curve of every response-peak curve (probe, of, quantity, unbalance) at the
    starting and the fitted model against the rotation frequency (Hz), from 0 to the top of
    its windows and band, with the measured peaks (2 sigma) and the fitted ones marked and
    the band shaded."""
    import dataclasses

    import jax.numpy as jnp
    import matplotlib.pyplot as plt  # the user's backend; figures are saved and closed

    from .._peaks import QUANTITIES, band_peaks, curve_on_grid
    from .response_peak import peak_spec

    prob = result.problem
    par = prob.parameterisation
    groups = {}
    for i, m in enumerate(prob.measurements):
        if m.kind == "response_peak":
            key = dataclasses.replace(peak_spec(m), window_hz=(0.0, 0.0), near_hz=0.0)
            groups.setdefault(key, []).append(i)
    z0 = np.asarray(par.natural_from_u(par.init()))
    n = len(groups)
    fig, axes = plt.subplots(n, 1, figsize=(7.5, 3.6 * n), dpi=100, squeeze=False)
    for ax, (spec, idx) in zip(axes[:, 0], groups.items()):
        ms = [prob.measurements[i] for i in idx]
        bands = {m.band_hz for m in ms if m.band_hz is not None}
        top = max([m.window_hz[1] for m in ms] + [b[1] for b in bands])
        lo = 0.02 * top
        unit = QUANTITIES[spec.quantity][0]
        scale, shown = {"m/s": (1e3, "mm/s"), "m": (1e6, "um"), "m/s^2": (1.0, "m/s^2")}[unit]
        for z, style, label in (
            (z0, dict(ls="--", color="0.5", lw=1.2), "before (starting model)"),
            (result.z, dict(ls="-", color="tab:blue", lw=1.6), "after (fitted model)"),
        ):
            zz = jnp.asarray(z)
            rotor, ub = prob.rotor_at(zz), prob.unbalance_at(zz)
            ub = ub if spec.study_unbalance else None
            hz, v = curve_on_grid(rotor, spec, (lo, top), int(CURVE_POINTS_PER_HZ * (top - lo)) + 1, ub)
            ax.semilogy(hz, scale * v, label=label, **style)
        for b in bands:
            ax.axvspan(b[0], b[1], color="tab:orange", alpha=0.12, lw=0)
            ax.plot([], [], "s", color="tab:orange", alpha=0.3, label=f"band {b[0]:g}-{b[1]:g} Hz")
        for k, (m, i) in enumerate(zip(ms, idx)):
            ax.axvspan(m.hz - 2 * m.sigma_hz, m.hz + 2 * m.sigma_hz, color="k", alpha=0.12, lw=0)
            ax.axvline(m.hz, color="k", lw=0.8, label="measured peak (2 sigma)" if k == 0 else None)
            p = float(np.asarray(result.predicted)[prob.plan.slices[i]][0])
            if np.isfinite(p):
                rotor = prob.rotor_at(jnp.asarray(result.z))
                ub = prob.unbalance_at(jnp.asarray(result.z)) if spec.study_unbalance else None
                hz, amp = band_peaks(rotor, spec, (max(lo, p - 0.5), p + 0.5), ub)
                j = int(np.argmin(np.abs(hz - p))) if hz.size else None
                if j is not None:
                    ax.plot([p], [scale * amp[j]], "o", color="tab:red", ms=6, label="fitted peak" if k == 0 else None)
        ax.set_xlim(0, top)
        ax.set_xlabel("rotation frequency [Hz]")
        ax.set_ylabel(f"{spec.quantity} {spec.of} at z = {spec.probe:g} m [{shown}]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8, loc="lower right")
    state = "converged" if result.converged else "NOT converged"
    fig.suptitle(f"{result.study.title or result.study.source}: run-up, {state}", fontsize=9)
    fig.tight_layout()
    path = Path(directory) / RUNUP_PEAKS_FILE
    fig.savefig(path)
    plt.close(fig)
    return str(path)
