"""Figures of the response measurements: measured against predicted Bode plots (amplitude and
phase against speed), before (starting model) and after (fitted model)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

BODE_FILE = "bode_before_after.png"


def plots(result, directory) -> list:
    """Write `bode_before_after.png` when the study has run-up curves; returns the paths."""
    prob = result.problem
    plan = prob.plan
    if plan.response is None:
        return []
    import matplotlib.pyplot as plt  # the user's backend; figures are saved and closed

    curves = plan.response.curves
    n = len(curves)
    phased = [c.phase_deg is not None for c in curves]
    cols = 2 if any(phased) else 1
    fig, axes = plt.subplots(n, cols, figsize=(6.5 * cols, 3.2 * n), dpi=100, squeeze=False)
    for k, (c, s) in enumerate(zip(curves, plan.response_slices)):
        m = c.points
        start = np.asarray(result.predicted_start)[s]
        fit = np.asarray(result.predicted)[s]
        ax = axes[k, 0]
        ax.semilogy(c.rpm, c.amplitude, ".", color="k", ms=3, label="measured")
        ax.semilogy(c.rpm, np.exp(start[:m]), "--", color="0.5", lw=1.2, label="before (starting model)")
        ax.semilogy(c.rpm, np.exp(fit[:m]), "-", color="tab:blue", lw=1.5, label="after (fitted model)")
        ax.set_ylabel(f"{c.quantity} {c.direction} [{c.unit}]")
        ax.set_title(f"{c.name}: amplitude at z = {c.probe:g} m", fontsize=9)
        ax.grid(alpha=0.3, which="both")
        if k == 0:
            ax.legend(fontsize=8)
        if cols == 2:
            ax = axes[k, 1]
            if c.phase_deg is not None:
                wrap = lambda a: (np.degrees(a) + 180.0) % 360.0 - 180.0
                ax.plot(c.rpm, c.phase_deg, ".", color="k", ms=3)
                ax.plot(c.rpm, wrap(start[m:]), "--", color="0.5", lw=1.2)
                ax.plot(c.rpm, wrap(fit[m:]), "-", color="tab:blue", lw=1.5)
                ax.set_ylim(-180, 180)
                ax.set_yticks(range(-180, 181, 90))
                ax.set_ylabel("phase [deg]")
                ax.set_title(f"{c.name}: phase", fontsize=9)
                ax.grid(alpha=0.3)
            else:
                ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("speed [rpm]")
    fig.suptitle(f"{result.study.title or result.study.source}: measured and predicted run-up curves")
    fig.tight_layout()
    path = Path(directory) / BODE_FILE
    fig.savefig(path)
    plt.close(fig)
    return [str(path)]
