"""The figure of `rotorjax design --plot`: how each greedy choice shrinks every parameter's
predicted std (`plot_design`)."""

from __future__ import annotations

import textwrap
from typing import Any

import numpy as np

#: where an undetermined (infinite) std is drawn, relative to the largest finite one (and to 1)
CEILING = 10.0


def dimensionless_std(d: Any, std: np.ndarray) -> np.ndarray:
    """(P,) std in the units of the identifiability report (`Design`'s std in the parameters'
    units -> std of ln x for log scale, std / bound width for linear): the "determined" test
    compares the data's singular values with 1 in these units."""
    param = d.existing.parameterisation
    log = np.array([p.scale == "log" for p in param.parameters])
    S = np.asarray(param.column_scales, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(log, np.asarray(std, dtype=float) / np.abs(d.values), np.asarray(std, dtype=float))
    return z / S


def design_curves(d: Any) -> tuple:
    """(cost (N + 1,), std (N + 1, P) dimensionless, determined (N + 1, P) bool) before the
    first choice and after each of the N chosen measurements."""
    cost = [0.0] + [s.total_cost for s in d.steps]
    std = [dimensionless_std(d, d.std_before)] + [dimensionless_std(d, s.std_after) for s in d.steps]
    det = [np.asarray(d.determined_before, dtype=bool)]
    for s in d.steps:
        det.append(det[-1] | np.isin(np.asarray(d.paths), s.determined))
    return np.asarray(cost), np.stack(std), np.stack(det)


def plot_design(d: Any, path: str | None = None, *, title: str = "") -> Any:
    """Step plot against the cumulative cost: every fitted parameter's predicted std (the
    report's dimensionless units, log axis) before and after each greedy choice; the line at 1
    is the singular value that decides "determined", a filled marker where a parameter becomes
    determined, and an undetermined (infinite) std drawn on the grey band at the top."""
    import matplotlib.pyplot as plt

    cost, std, det = design_curves(d)
    finite = std[np.isfinite(std)]
    top = CEILING * max(float(finite.max()) if finite.size else 1.0, 1.0)
    low = min(float(finite.min()) if finite.size else 1.0, 1.0) / CEILING
    end = cost[-1] + max(0.25 * cost[-1], 0.5)
    fig, ax = plt.subplots(figsize=(8.5, 5.0), dpi=110)
    ax.axhspan(top / np.sqrt(CEILING), top * np.sqrt(CEILING), color="0.9", zorder=0)
    ax.text(end, top, "undetermined (infinite std) ", ha="right", va="center", fontsize=8, color="0.35")
    ax.axhline(1.0, color="k", ls="--", lw=0.9)
    ax.text(end, 1.0, "determined below (singular value 1) ", ha="right", va="bottom", fontsize=8)
    for i, p in enumerate(d.paths):
        y = np.where(np.isfinite(std[:, i]), std[:, i], top)
        (line,) = ax.step(np.append(cost, end), np.append(y, y[-1]), where="post", lw=1.6, label=p)
        new = np.nonzero(det[:, i] & ~np.concatenate([[False], det[:-1, i]]))[0]
        ax.plot(cost[new], y[new], "o", color=line.get_color(), ms=6)
    for n, s in enumerate(d.steps):
        ax.axvline(s.total_cost, color="0.7", lw=0.6, zorder=0)
        ax.text(s.total_cost, low, f" {n + 1}", fontsize=7, color="0.4", va="bottom")
    ax.set_yscale("log")
    ax.set_ylim(low, top * np.sqrt(CEILING))
    ax.set_xlim(-0.02 * end, end)
    ax.set_xlabel("cumulative cost of the chosen measurements (step n: the n-th choice)")
    ax.set_ylabel("predicted std (log scale: of ln x; linear: / bound width)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper right", bbox_to_anchor=(1.0, 0.86))
    ax.set_title(textwrap.fill(title or f"test design: {d.message}", 110), fontsize=9)
    fig.tight_layout()
    if path:
        fig.savefig(path)
        plt.close(fig)
    return fig


__all__ = ["design_curves", "dimensionless_std", "plot_design"]
