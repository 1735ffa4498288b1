"""Reports of a `Posterior`: the text section (`posterior_text`), the JSON entry
(`posterior_json`, the `"posterior"` key of `rotorjax identify --json`) and the corner plot
(`corner_plot`: pairs and marginals of the draws)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ._posterior import DETERMINED_FRACTION, RESULTS, Posterior

#: the corner plot's file in `rotorjax identify --plot DIR`
CORNER_FILE = "posterior_corner.png"


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def _row_names(problem) -> list:
    names = []
    for m, s in zip(problem.measurements, problem.plan.slices):
        n = s.stop - s.start
        names += [m.name] if n == 1 else [f"{m.name} [{k}]" for k in range(n)]
    return names


def posterior_json(post: Posterior, problem=None) -> dict:
    """The `"posterior"` entry of the JSON report: sampler, chains, every draw per path (SI
    units, chains one after the other), median, 90 % interval, determined, R-hat, bulk ESS,
    divergences, and what else the text reports."""
    paths = post.paths
    flat = post.values.reshape(-1, len(paths))
    doc = {
        "sampler": post.sampler,
        "library": post.library,
        "chains": post.chains,
        "warmup": post.warmup,
        "draws_per_chain": post.samples,
        "seed": post.seed,
        "samples": {p: flat[:, i].tolist() for i, p in enumerate(paths)},
        "median": {p: float(post.median[i]) for i, p in enumerate(paths)},
        "interval_90": {p: [float(v) for v in post.interval_90[i]] for i, p in enumerate(paths)},
        "prior_interval_90": {p: [float(v) for v in post.prior_interval_90[i]] for i, p in enumerate(paths)},
        "width_ratio": {p: _num(post.width_ratio[i]) for i, p in enumerate(paths)},
        "determined": {p: bool(post.determined[i]) for i, p in enumerate(paths)},
        "rhat": {p: _num(post.rhat[i]) for i, p in enumerate(paths)},
        "ess": {p: _num(post.ess[i]) for i, p in enumerate(paths)},
        "divergences": int(post.divergences),
        "steps_per_draw": float(post.steps),
        "correlations": {
            a: {b: _num(post.correlation[i, j]) for j, b in enumerate(paths)} for i, a in enumerate(paths)
        },
        "determined_combinations": [
            {"weights_natural": {p: float(w[i]) for i, p in enumerate(paths)}, "width_ratio": float(r)}
            for w, r in post.combinations
        ],
        "pairing": {"checked_draws": post.pairing_checked, "changed": post.pairing_changed, "pairings": post.pairings},
        "mirror": post.mirror,
        "result": post.result.name,
        "message": post.message,
        "wall_s": float(post.wall_s),
    }
    names = _row_names(problem) if problem is not None else [f"row {k}" for k in range(len(post.predicted_median))]
    doc["predicted"] = [
        {"name": n, "median": _num(m), "interval_90": [_num(v) for v in b]}
        for n, m, b in zip(names, post.predicted_median, post.predicted_interval_90)
    ]
    return doc


def _coordinate(path, scale):
    return f"ln {path}" if scale == "log" else path


def posterior_text(post: Posterior, problem=None) -> str:
    """The posterior section of the text report."""
    ok = post.result is RESULTS.successful
    L = [
        f"Posterior ({post.library} {post.sampler.upper()}, prior per parameter, the fit's Gaussian likelihood; "
        f"{post.wall_s:.1f} s):",
        f"  {'OK' if ok else 'CHECK'}: {post.message}",
    ]
    if post.mirror:
        L.append(f"  {post.mirror}")
    rows = [("parameter", "median", "90 % interval", "prior 90 %", "width/prior", "determined", "R-hat", "ESS")]
    for i, p in enumerate(post.paths):
        lo, hi = post.interval_90[i]
        plo, phi = post.prior_interval_90[i]
        rows.append(
            (
                p,
                f"{post.median[i]:.4g}",
                f"[{lo:.4g}, {hi:.4g}]",
                f"[{plo:.3g}, {phi:.3g}]",
                f"{post.width_ratio[i]:.3f}",
                "yes" if post.determined[i] else "no",
                f"{post.rhat[i]:.3f}",
                f"{post.ess[i]:.0f}",
            )
        )
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    for j, r in enumerate(rows):
        L.append("  " + "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip())
        if j == 0:
            L.append("  " + "  ".join("-" * w for w in widths))
    L.append(
        f"  determined: the 90 % interval narrower than {DETERMINED_FRACTION:g} of the prior's, on the parameter's "
        "scale (ln x for log scale)"
    )
    if post.combinations:
        L.append("  Determined combinations (posterior 90 % width / the prior widths' scale):")
        for w, r in post.combinations:
            terms = " ".join(
                f"{'+' if c >= 0 else '-'} {abs(c):.2f} {_coordinate(p, s)}"
                for c, p, s in zip(w, post.paths, post.scales)
                if abs(c) >= 0.05
            )
            L.append(f"    {terms.lstrip('+ ')}   ({r:.3f})")
    P = len(post.paths)
    strong = [
        f"{post.paths[i]} ~ {post.paths[j]} {post.correlation[i, j]:+.2f}"
        for i in range(P)
        for j in range(i + 1, P)
        if abs(post.correlation[i, j]) >= 0.5
    ]
    if strong:
        L.append("  Posterior correlations |r| >= 0.5: " + "; ".join(strong))
    names = _row_names(problem) if problem is not None else [f"row {k}" for k in range(len(post.predicted_median))]
    measured = problem.measured if problem is not None else [float("nan")] * len(names)
    L.append("  Predicted measurements (posterior median, 90 % band; measured):")
    for n, m, (lo, hi), y in zip(names, post.predicted_median, post.predicted_interval_90, measured):
        L.append(f"    {n}: {m:.5g} [{lo:.5g}, {hi:.5g}]; measured {y:.5g}")
    return "\n".join(L)


def corner_plot(post: Posterior, path: str | Path) -> str:
    """Pairs and marginals of the draws (natural coordinates: ln x for log scale) into `path`;
    the medians and 90 % intervals marked."""
    import matplotlib.pyplot as plt  # the user's backend; the figure is saved and closed

    z = post.natural.reshape(-1, len(post.paths))
    P = z.shape[1]
    size = min(2.2 * P + 1.0, 16.0)
    fig, axes = plt.subplots(P, P, figsize=(size, size), dpi=100, squeeze=False)
    labels = [_coordinate(p, s) for p, s in zip(post.paths, post.scales)]
    for i in range(P):
        for j in range(P):
            ax = axes[i, j]
            if j > i:
                ax.axis("off")
                continue
            if i == j:
                ax.hist(z[:, i], bins=40, color="tab:blue", alpha=0.7)
                for q in np.quantile(z[:, i], [0.05, 0.5, 0.95]):
                    ax.axvline(q, color="k", lw=0.8, ls="--" if q != np.median(z[:, i]) else "-")
                ax.set_yticks([])
                colour = "tab:green" if post.determined[i] else "tab:red"
                ax.set_title("determined" if post.determined[i] else "undetermined", fontsize=8, color=colour)
            else:
                ax.plot(z[:, j], z[:, i], ",", color="tab:blue", alpha=0.3)
            if i == P - 1:
                ax.set_xlabel(labels[j], fontsize=7)
            else:
                ax.set_xticklabels([])
            if j == 0 and i > 0:
                ax.set_ylabel(labels[i], fontsize=7)
            elif j > 0:
                ax.set_yticklabels([])
            ax.tick_params(labelsize=6)
    fig.suptitle(f"posterior: {post.chains} chains x {post.samples} draws ({post.result.name})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return str(path)


__all__ = ["CORNER_FILE", "corner_plot", "posterior_json", "posterior_text"]
