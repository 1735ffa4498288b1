"""`rotorjax design STUDY --candidates FILE [--budget N] [--json FILE] [--plot FILE.png] [--verify N] [--quiet]
[--force]`.

Exit codes: 0 the chosen measurements determine every fitted parameter; 1 they do not (within
the budget, or no candidate set does: the report says which and why); 2 bad input (one line
naming the field and value).
"""

from __future__ import annotations

import math

import numpy as np

from ._io import add_force, check_writable, finite_float, out, positive_int, table, write_json


def register(sub):
    p = sub.add_parser(
        "design",
        help="choose what to measure next so that a study's fitted values become determined (test design)",
        description="Greedy D-optimal test design: from a candidate file of measurement templates (the study file's "
        "kinds, without measured values), choose the measurements that make the study's fitted parameters "
        "determined, with each choice's gain (the predicted std of every parameter before and after).",
    )
    p.add_argument("config", help="identification study (TOML), e.g. identify/acww1000.toml")
    p.add_argument("--candidates", metavar="FILE", required=True, help="candidate file (TOML, [[candidate]] tables)")
    p.add_argument(
        "--budget",
        metavar="N",
        type=finite_float("budget", positive=True),
        help="total cost allowed (default: the smallest greedy set that determines every parameter)",
    )
    p.add_argument("--json", metavar="FILE", help="write the design as JSON ('-' for stdout)")
    p.add_argument(
        "--plot",
        metavar="FILE.png",
        help="plot every parameter's predicted std against the cumulative cost of the chosen measurements",
    )
    p.add_argument(
        "--verify",
        metavar="N",
        type=positive_int,
        help="simulate the existing and chosen measurements N times from the estimate (seeded) and fit them, "
        "started at the estimate: how often the truth lies inside the predicted 90 %% interval",
    )
    p.add_argument("--quiet", action="store_true", help="no progress of the study's fit")
    add_force(p)
    p.set_defaults(func=run_design)


def _num(x):
    return float(x) if math.isfinite(x) else None


def to_json(d, checked=None) -> dict:
    """The design as the JSON document of `rotorjax design --json`."""
    paths = d.paths
    doc = {
        "chosen": [dict(e) for e in d.entries],
        "cost": d.cost,
        "budget": d.budget,
        "message": d.message,
        "determined": {p: bool(v) for p, v in zip(paths, d.determined)},
        "determined_before": {p: bool(v) for p, v in zip(paths, d.determined_before)},
        "estimate": {p: float(v) for p, v in zip(paths, d.values)},
        "std_before": {p: _num(v) for p, v in zip(paths, d.std_before)},
        "std_after": {p: _num(v) for p, v in zip(paths, d.std_after)},
        "interval_90_after": {p: [_num(a), _num(b)] for p, (a, b) in zip(paths, d.interval_90_after)},
        "undeterminable": {p: why for p, why in d.undeterminable},
        "steps": [
            {
                "measurement": dict(s.entry),
                "cost": s.cost,
                "total_cost": s.total_cost,
                "log_det_gain": s.gain,
                "std_before": {p: _num(v) for p, v in zip(paths, s.std_before)},
                "std_after": {p: _num(v) for p, v in zip(paths, s.std_after)},
                "determined": list(s.determined),
            }
            for s in d.steps
        ],
        "candidates": len(d.candidates),
    }
    if checked is not None:
        doc["verify"] = checked
    return {"design": doc}


def _g(x):
    return f"{x:.3g}" if math.isfinite(x) else "undetermined"


def text(d, checked=None) -> str:
    L = [f"design: {d.message}", f"candidates: {len(d.candidates)}; chosen: {len(d.chosen)} (cost {d.cost:g})", ""]
    if d.steps:
        rows = []
        for n, s in enumerate(d.steps):
            m = d.candidates[s.index].measurement
            rows.append([n + 1, m.name, m.describe(), f"{s.cost:g}", f"{s.total_cost:g}", f"{s.gain:.3g}",
                         ", ".join(s.determined) or "-"])  # fmt: skip
        L.append(table(["step", "name", "measurement", "cost", "total", "log det gain", "now determined"], rows))
        L.append("")
    rows = []
    for i, p in enumerate(d.paths):
        lo, hi = d.interval_90_after[i]
        rows.append([p, f"{d.values[i]:.4g}", _g(d.std_before[i]), _g(d.std_after[i]),
                     f"[{lo:.4g}, {hi:.4g}]" if np.isfinite([lo, hi]).all() else "-",
                     "yes" if d.determined[i] else "no"])  # fmt: skip
    L.append(table(["parameter", "estimate", "std before", "std after", "90 % interval after", "determined"], rows))
    if checked is not None:
        n = checked["runs"]
        cov = ", ".join(f"{p} {c}/{n}" for p, c in checked["covered"].items())
        L += [
            "",
            f"verify ({n} simulated data sets from the estimate, seed {checked['seed']}, fits started at the "
            f"{checked['start']}): the truth inside the "
            f"predicted 90 % interval: {cov}; all at once {checked['all_covered']}/{n}; fits converged "
            f"{checked['converged']}/{n}",
        ]
    return "\n".join(L)


def run_design(args):
    from ..identify import design, load_candidates, load_study, verify

    check_writable(args.json, args.force, "--json")
    check_writable(args.plot, args.force, "--plot")
    study = load_study(args.config)
    candidates = load_candidates(args.candidates, study)
    d = design(study, candidates, budget=args.budget, quiet=args.quiet)
    checked = verify(d, args.verify) if args.verify else None
    if args.json:
        write_json(to_json(d, checked), args.json)
    if args.plot:
        from ..identify import plot_design

        plot_design(d, args.plot)
    if args.json != "-":
        out(text(d, checked))
    return 0 if bool(np.all(d.determined)) else 1
