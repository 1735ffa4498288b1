"""Figures of the response measurements: measured against predicted Bode plots (amplitude and
phase against speed), before (starting model) and after (fitted model)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

BODE_FILE = "bode_before_after.png"
FRF_FILE = "frf_before_after.png"
FILES = (BODE_FILE, FRF_FILE)


def plots(result, directory) -> list:
    """Write `bode_before_after.png` (run-up curves) and `frf_before_after.png` (transfer
    functions) when the study has them; returns the paths."""
    plan = result.problem.plan
    if plan.response is None:
        return []
    out = []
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
