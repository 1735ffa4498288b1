"""Reports of an `Identification`: a readable text, the JSON of the CLI contract, figures."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._family import family_json, family_lines
from ._study import ACCEPT_PROBABILITY
from .kinds import describe_pairing, kind_of

if TYPE_CHECKING:
    from ._study import Identification

PLOT_FILES = ("campbell_before_after.png", "convergence.png", "posterior.png")


def _num(x):
    """JSON number, or None for inf/NaN (JSON has neither)."""
    x = float(x)
    return x if math.isfinite(x) else None


def to_json(result: Identification, posterior: Any = None) -> dict:
    """The `--json` document of `rotorjax identify` (keys as in docs/identification.md).

    `std` is the first-order standard deviation in the parameter's units (x * std(ln x)
    for log-scale parameters) and `null` where the data and priors cannot determine it;
    `condition_number` is `null` when infinite; correlations are `null` where undefined.
    `solutions` lists the distinct solutions whose fit is acceptable (chi-square below
    `acceptance.chi_square_below`, the `ACCEPT_PROBABILITY` quantile with M - P degrees of
    freedom, and every measurement within accept_sigma), best first; the first is always
    the best one (`parameters`), acceptable or not. `predicted_hz` follows `measurements`.
    `paired_mode` is the 1-based position of the paired mode at the fitted model, in the
    ascending list `rotorjax modes` (at that rpm) or `rotorjax critical` (that order) prints
    (a response peak: among the peaks in its window). A response amplitude's entry holds
    its unit (m, m/s or m/s^2) in the `*_hz` fields and says so with `"unit"`. `band_check`
    (only when a response peak names a `band_hz`): per band, its peaks and whether the
    measured ones are its largest (`rotorjax.identify.band_check`).
    """
    prob = result.problem
    paths = prob.parameterisation.paths
    std = result.std_values
    params = {}
    for i, path in enumerate(paths):
        params[path] = {
            "value": float(result.values[i]),
            "std": _num(std[i]),
            "initial": float(result.initial[i]),
            "at_bound": result.at_bound[i] is not None,
        }
    meas = []
    r_fit = prob.weighted_rows(result.predicted)
    for m, sl, k in zip(prob.measurements, prob.plan.slices, result.position):
        if m.size != 1:
            rr = r_fit[sl]
            meas.append(
                {
                    "name": m.name,
                    "kind": m.kind,
                    "unit": m.unit,
                    "points": int(m.points),
                    "rows": int(m.size),
                    "rms_residual_sigma": _num(np.sqrt(np.mean(rr**2))),
                    "worst_residual_sigma": _num(np.max(np.abs(rr))),
                }
            )
            continue
        p = result.predicted[sl][0]
        entry = {
            "name": m.name,
            "measured_hz": float(m.value),
            "predicted_hz": _num(p),
            "residual_hz": _num(p - m.value),
            "paired_mode": int(k) + 1,
        }
        if m.unit != "Hz":  # a response amplitude
            entry["unit"] = m.unit
        meas.append(entry)
    unc = result.uncertainty
    corr = {a: {b: _num(unc.correlation[i, j]) for j, b in enumerate(paths)} for i, a in enumerate(paths)}
    solutions = [
        {
            "parameters": {path: float(s["values"][i]) for i, path in enumerate(paths)},
            "loss": _num(s["loss"]),
            "converged": bool(s["converged"]),
            "acceptable": bool(s["acceptable"]),
            "predicted_hz": [_num(v) for v in s["predicted"]],
            "note": s["note"],
        }
        for s in result.solutions
    ]
    doc = {
        "converged": bool(result.converged),
        "message": result.message,
        "loss": _num(result.loss),
        "iterations": int(result.iterations),
        "parameters": params,
        "measurements": meas,
        "identifiability": {
            "singular_values": [float(s) for s in unc.singular_values],
            "condition_number": _num(unc.condition_number),
            "poorly_determined": [paths[i] for i in unc.poorly_determined],
        },
        "correlations": corr,
        "solutions": solutions,
        "acceptance": {
            "chi_square_below": _num(result.threshold),
            "probability": ACCEPT_PROBABILITY,
            "accept_sigma": float(result.study.accept_sigma),
        },
        "global_search": {
            "candidates": int(result.candidates),
            "starts": len(result.start_losses),
            "converged_starts": int(np.sum(result.start_converged)),
            "abandoned_starts": result.abandoned_starts,
        },
    }
    if result.family is not None:  # only where the data leave directions free
        doc["family"] = family_json(result.family, prob)
    if result.band:  # only when a response peak names a band_hz
        doc["band_check"] = [
            {
                "band_hz": list(b["band"]),
                "curve": b["curve"],
                "measurements": b["measurements"],
                "peaks": [{"hz": h, "amplitude": a} for h, a in b["peaks"]],
                "unit": b["unit"],
                "ok": b["ok"],
            }
            for b in result.band
        ]
    if posterior is not None:
        from ._posterior_report import posterior_json

        doc["posterior"] = posterior_json(posterior, prob)
    return doc


def _interval(p, x, s):
    """95 % interval in physical units (log scale: x exp(+-1.96 s))."""
    if not math.isfinite(s):
        return "undetermined"
    if p.scale == "log":
        return f"[{x * math.exp(-1.96 * s):.4g}, {x * math.exp(1.96 * s):.4g}]"
    return f"[{x - 1.96 * s:.4g}, {x + 1.96 * s:.4g}]"


def text(result: Identification, posterior: Any = None) -> str:
    """A readable report (with the posterior's section when a `Posterior` is given)."""
    st = result.study
    prob = result.problem
    par = prob.parameterisation
    unc = result.uncertainty
    L = []
    L.append(
        f"Identification: {st.title or st.source} (model: {st.model}, solver: {prob.rotor_at(result.z).structure})"
    )
    L.append(f"{'CONVERGED' if result.converged else 'NOT CONVERGED'}: {result.message}")
    n_abandoned = result.abandoned_starts
    abandoned = f", {n_abandoned} abandoned above a better one" if n_abandoned else ""
    L.append(
        f"loss (chi-square) {result.loss:.6g} for {prob.n_data} measurements; {result.iterations} iterations "
        f"(best of {len(result.start_losses)} starts: start {result.best_start}; "
        f"{int(np.sum(result.start_converged))} stopped on tolerance{abandoned}); {result.wall_s:.2f} s"
    )
    if result.candidates:
        L.append(
            f"global search: {result.candidates} candidates screened over the bounds ({result.screen_s:.2f} s), "
            + (
                result.search
                or f"local fits from the initial values and the {len(result.start_losses) - 1} best distinct ones"
            )
        )
    L.append("")
    L.append("Measurements (predicted at the start and at the fit; pairing at the fit):")
    rows = []
    r_start = prob.weighted_rows(result.predicted_start)
    r_fit = prob.weighted_rows(result.predicted)
    for i, m in enumerate(prob.measurements):
        sl = prob.plan.slices[i]
        if m.size != 1:
            rms = lambda r, sl=sl: f"rms {np.sqrt(np.mean(r[sl] ** 2)):.3g} sigma"
            rows.append(
                [
                    m.name,
                    m.describe(),
                    f"{m.file} ({m.sigma_text})",
                    rms(r_start),
                    rms(r_fit),
                    f"worst {np.max(np.abs(r_fit[sl])):.3g} sigma",
                    "-",
                ]
            )
            continue
        r = result.predicted[sl][0] - m.value
        # Hz, or micro-units for a response amplitude (marked "um", "um/s", "um/s^2")
        f, u = (1e6, " u" + m.unit) if m.unit != "Hz" else (1.0, "")
        rows.append(
            [
                m.name,
                m.describe(),
                f"{f * m.value:.4f} +- {f * m.sigma:g}{u}",
                f"{f * result.predicted_start[sl][0]:.4f}{u}",
                f"{f * result.predicted[sl][0]:.4f}{u}",
                f"{f * r:+.4f}{u} ({r / m.sigma:+.2f} sigma)",
                describe_pairing(m, int(result.position[i]), result.whirl[i]),
            ]
        )
    L.append(
        _table(["name", "kind", "measured [Hz]", "start [Hz]", "fitted [Hz]", "residual [Hz]", "paired with"], rows)
    )
    if result.repaired:
        L.append("Refits: " + "; ".join(result.repaired))
    for b in result.band:
        L.append("Band check: " + b["text"])
    L.append("")
    fam = result.family
    if fam is not None:
        L.append(
            "Parameters (std first order; 95 % interval; log-scale intervals are multiplicative; where the family "
            "leaves a parameter undetermined its value is one member's, and its range over the family is given):"
        )
    else:
        L.append("Parameters (std first order; 95 % interval; log-scale intervals are multiplicative):")
    rows = []
    std = result.std_values
    for i, p in enumerate(par.parameters):
        s = unc.std[i]
        links = f" (= {', '.join(p.link)})" if p.link else ""
        b = result.at_bound[i]
        rows.append(
            [
                p.path + links,
                f"{result.initial[i]:.6g}",
                f"{result.values[i]:.6g}",
                f"{std[i]:.3g}" if math.isfinite(std[i]) else "undetermined",
                _interval(p, result.values[i], s),
                f"[{p.lower:g}, {p.upper:g}] {p.scale}" + (f"  AT {b.upper()} BOUND" if b else ""),
            ]
        )
        if fam is not None:
            explored = [r for r in fam.readings if r.explored]
            if fam.determined[i]:
                rows[-1].append("determined")
            else:
                lo = min(r.lower[i] for r in explored)
                hi = max(r.upper[i] for r in explored)
                rows[-1].append(f"NOT determined: {lo:.4g} .. {hi:.4g}")
    headers = ["parameter", "initial", "fitted" if fam is None else "member", "std", "95 % interval", "bounds"]
    L.append(_table(headers + ([] if fam is None else ["over the family"]), rows))
    L.append("")
    sv = ", ".join(f"{s:.3g}" for s in unc.singular_values)
    cond = "infinite" if not math.isfinite(unc.condition_number) else f"{unc.condition_number:.3g}"
    L.append(
        "Identifiability: singular values of the weighted sensitivity "
        f"(per ln-unit / bound width): {sv}; condition number {cond}"
    )
    weak = [
        k for k, s in enumerate(unc.singular_values) if s < 1.0 or s <= 1e-10 * max(unc.singular_values.max(), 1e-300)
    ]
    for k in weak:
        v = unc.directions[:, k]
        comp = " ".join(f"{v[i]:+.2f} {par.paths[i]}" for i in np.argsort(-np.abs(v)) if abs(v[i]) >= 0.1)
        L.append(f"  poorly determined direction (singular value {unc.singular_values[k]:.3g}): {comp}")
    n_sol = len(result.solutions)
    if unc.poorly_determined:
        L.append("  the data cannot pin down: " + ", ".join(par.paths[i] for i in unc.poorly_determined))
    elif n_sol > 1:
        L.append(
            f"  the parameters are NOT determined: the data admit {n_sol} solutions (below); "
            "around each one the data fix every parameter"
        )
    elif result.solutions and not result.solutions[0]["acceptable"]:
        L.append(
            "  no acceptable solution was found, so nothing is determined; around the best fit the "
            "sensitivities would fix every parameter"
        )
    elif result.candidates:
        L.append(
            "  every parameter is determined by the data around this solution, "
            "and the global search found no other acceptable one"
        )
    else:
        L.append("  every parameter is determined by the data around this solution (no global search was run)")
    P = par.size
    if P > 1:
        pairs = [
            (abs(unc.correlation[i, j]), i, j)
            for i in range(P)
            for j in range(i + 1, P)
            if np.isfinite(unc.correlation[i, j])
        ]
        strong = [
            f"{par.paths[i]} ~ {par.paths[j]}: {unc.correlation[i, j]:+.3f}"
            for c, i, j in sorted(pairs, reverse=True)
            if c >= 0.5
        ]
        if strong:
            L.append("Strong correlations: " + "; ".join(strong))
    L.append("")
    if result.family is not None:
        L.extend(family_lines(result.family, prob))
    else:
        L.extend(_solutions_text(result))
    if result.binding:
        L.append("")
        L.append("Bounds that bind:")
        for path, b, w in result.binding:
            L.append(f"  {path} sits at its {b} bound; the data want it {w}")
    if result.helpers:
        L.append("")
        L.append("Model values not fitted, ranked by the loss sensitivity at the optimum (dloss/dln x):")
        for path, g, factor in result.helpers[:5]:
            L.append(f"  {path:32s} {g:+.4g}   (alone, to first order: x {factor:.3g})")
    if posterior is not None:
        from ._posterior_report import posterior_text

        L.extend(["", posterior_text(posterior, prob)])
    return "\n".join(L)


def _solutions_text(result) -> list:
    par = result.problem.parameterisation
    sols = result.solutions
    ok = [s for s in sols if s["acceptable"]]
    head = (
        f"Solutions: the data admit {len(ok)} ({'acceptable: ' if ok else ''}chi-square <= {result.threshold:.4g}, "
        f"the {100 * ACCEPT_PROBABILITY:g} % quantile for {max(result.problem.n_data - par.size, 1)} degrees of "
        f"freedom, and every measurement within {result.study.accept_sigma:g} sigma)"
    )
    if not ok:
        head = (
            f"Solutions: none fits acceptably (chi-square <= {result.threshold:.4g}, the "
            f"{100 * ACCEPT_PROBABILITY:g} % quantile, and every measurement within "
            f"{result.study.accept_sigma:g} sigma); the best is shown"
        )
    rows = []
    for k, s in enumerate(sols):
        rows.append(
            [f"{k + 1}", f"{s['loss']:.4g}", "yes" if s["converged"] else "no"] + [f"{v:.6g}" for v in s["values"]]
        )
    out = [head, _table(["#", "loss", "converged", *par.paths], rows)]
    for k, s in enumerate(sols):
        out.append(f"  {k + 1}: {s['note']}")
    return out


def _table(headers, rows):
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    line = lambda r: "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip()
    return "\n".join([line(cells[0]), "  ".join("-" * w for w in widths)] + [line(r) for r in cells[1:]])


def plot_files(directory: str | Path) -> list[Path]:
    """Every figure `plots` may write into `directory` (the kinds' figures too)."""
    from ._posterior_report import CORNER_FILE
    from .kinds import FIGURE_FILES

    return [Path(directory) / name for name in (*PLOT_FILES, *FIGURE_FILES, CORNER_FILE)]


def plots(
    result: Identification,
    directory: str | Path,
    *,
    max_rpm: float | None = None,
    count: int = 6,
    posterior: Any = None,
) -> list[str]:
    """Write the three figures into `directory`; returns their paths.

    * campbell_before_after.png: Campbell diagrams of the starting and the fitted model with
      the measured points (natural frequencies at their rpm, critical speeds on the order
      line) and their 2-sigma bars;
    * convergence.png: loss of every start against iteration (log scale);
    * posterior.png: every parameter's initial value, fit and 95 % interval within its bounds
      (natural coordinates, ln for log scale);
    * posterior_corner.png (given a `Posterior`): pairs and marginals of its draws.
    """
    import jax.numpy as jnp
    import matplotlib.pyplot as plt  # the user's backend; figures are saved and closed

    from ..analyses import campbell, critical_speeds
    from ..plots import plot_campbell

    prob = result.problem
    par = prob.parameterisation
    # speeds and frequencies only (the curves have their own figures)
    points = [(m, kind_of(m).campbell_point(m)) for m in prob.measurements]
    points = [(m, p) for m, p in points if p is not None]
    ms = [m for m, _ in points]
    top = max([p[0] for _, p in points] + [float(np.max(m.rpm)) for m in prob.measurements if m.size != 1] + [100.0])
    max_rpm = max_rpm or 1.25 * top
    rpm = np.linspace(0.0, max_rpm, 121)
    out = plot_files(directory)[: len(PLOT_FILES)]
    z0 = np.asarray(par.natural_from_u(par.init()))
    fig, axes = plt.subplots(1, 2, figsize=(14, 5.5), dpi=100, sharey=True)
    fmax = 0.0
    for ax, z, title in ((axes[0], z0, "before (starting model)"), (axes[1], result.z, "after (fitted model)")):
        rotor = prob.rotor_at(jnp.asarray(z))
        c = campbell(rotor, rpm, count=count)
        cs = critical_speeds(rotor, max_rpm=max_rpm)
        plot_campbell(c, cs, ax=ax, title=title)
        fmax = max(fmax, float(np.nanmax(np.asarray(c.frequency_hz))))
        for m, (x, y) in points:
            ax.errorbar(
                [x],
                [y],
                yerr=[2 * m.sigma],
                fmt="s",
                color="k",
                ms=6,
                capsize=3,
            )
        ax.plot([], [], "s", color="k", label="measured (2 sigma)")
        ax.legend(loc="upper left", fontsize=8)
    top_hz = max([fmax] + [m.value for m in ms]) * 1.1
    for ax in axes:
        ax.set_ylim(0, min(top_hz, 3 * max([m.value for m in ms] + [fmax / 3]) + 10))
    fig.suptitle(f"{result.study.title or result.study.source}: {'converged' if result.converged else 'NOT converged'}")
    fig.tight_layout()
    fig.savefig(out[0])
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=100)
    h = np.asarray(result.history)
    it = np.arange(h.shape[0])
    for j in range(h.shape[1]):
        ax.semilogy(
            it,
            np.maximum(h[:, j], 1e-30),
            "-",
            lw=2.2 if j == result.best_start else 0.9,
            color="tab:blue" if j == result.best_start else "0.6",
            label="best start"
            if j == result.best_start
            else ("other starts" if j == (1 if result.best_start == 0 else 0) else None),
        )
    ax.set_xlabel("iteration")
    ax.set_ylabel("loss (chi-square)")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    ax.set_title("convergence")
    fig.tight_layout()
    fig.savefig(out[1])
    plt.close(fig)

    P = par.size
    fig, ax = plt.subplots(figsize=(8, 0.6 * P + 1.8), dpi=100)
    for i, p in enumerate(par.parameters):
        zlo, zhi = p.natural_bounds
        norm = lambda v, zlo=zlo, zhi=zhi: (v - zlo) / (zhi - zlo)
        s = result.uncertainty.std[i]
        zf = result.z[i]
        y = P - 1 - i
        ax.plot([0, 1], [y, y], color="0.85", lw=6, solid_capstyle="butt")
        if math.isfinite(s):
            ax.plot([norm(zf - 1.96 * s), norm(zf + 1.96 * s)], [y, y], color="tab:blue", lw=3)
        else:
            ax.plot([0, 1], [y, y], color="tab:red", lw=1.5, ls=":")
        ax.plot([norm(zf)], [y], "o", color="tab:blue")
        ax.plot([norm(z0[i])], [y], "x", color="k")
    ax.set_yticks(range(P))
    ax.set_yticklabels([p.path for p in reversed(par.parameters)], fontsize=8)
    ax.set_xlim(-0.05, 1.05)
    ax.set_xlabel("position within bounds (natural coordinate: ln for log scale)")
    ax.plot([], [], "o-", color="tab:blue", label="fit, 95 % interval")
    ax.plot([], [], "x", color="k", label="initial")
    ax.plot([], [], ":", color="tab:red", label="undetermined")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("parameters: posterior (Laplace) within bounds")
    fig.tight_layout()
    fig.savefig(out[2])
    plt.close(fig)
    from .kinds import figures

    extra = []
    if posterior is not None:
        from ._posterior_report import CORNER_FILE, corner_plot

        extra.append(corner_plot(posterior, Path(directory) / CORNER_FILE))
    return [str(p) for p in out] + figures(result, directory) + extra


__all__ = ["PLOT_FILES", "plot_files", "plots", "text", "to_json"]
