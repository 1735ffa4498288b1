"""Per-speed cost of a Campbell sweep against element count, full vs reduced model.

    python benchmarks/cost_growth.py [--elements 24 48 96 200 400 800] [--speeds 200]

Writes benchmarks/results/cost_growth.json and .png and prints the fitted exponents
(time per speed ~ elements^p). Per-speed times are marginal
(from S and 2S speeds); the reduced path's per-call setup (assembly, rest modes, basis, error
estimate) is reported apart. The full model is only timed up to --full-max elements (its dense
eigenproblem grows as N^3).
"""

from __future__ import annotations

import argparse
import json
import os
import time
import tomllib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def acww(n):
    import rotorjax as rj
    from rotorjax.examples import EXAMPLES

    d = tomllib.loads(EXAMPLES["acww1000"].read_text())
    d["shaft"][0]["elements"] = n
    return rj.rotor_from_dict(d)


def _timed(rotor, rpm, reduction, repeats=3):
    import rotorjax as rj

    c = rj.campbell(rotor, rpm, reduction=reduction)  # compiles
    c.frequency_hz.block_until_ready()
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        c = rj.campbell(rotor, rpm, reduction=reduction)
        c.frequency_hz.block_until_ready()
        best = min(best, time.perf_counter() - t)
    return best, c.method


def per_speed(rotor, speeds, reduction, repeats=3):
    """(marginal time per speed, time per call that does not depend on the speeds, method):
    from whole calls over `speeds` and 2 x `speeds` speeds (after compilation, best of 3), so the
    per-model setup (assembly, rest modes, basis, error estimate) is not smeared over the
    speeds."""
    import jax.numpy as jnp

    t1, method = _timed(rotor, jnp.linspace(0, 10000, speeds), reduction, repeats)
    t2, _ = _timed(rotor, jnp.linspace(0, 10000, 2 * speeds), reduction, repeats)
    per = max(t2 - t1, 1e-12) / speeds
    return per, max(t1 - speeds * per, 0.0), method


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--elements", type=int, nargs="+", default=[24, 48, 96, 200, 400, 800])
    ap.add_argument("--speeds", type=int, default=200)
    ap.add_argument("--full-max", type=int, default=400)
    args = ap.parse_args()
    rows = []
    for n in args.elements:
        r = acww(n)
        red, setup, method = per_speed(r, args.speeds, "reduced")
        full = None
        if n <= args.full_max:
            full, _, _ = per_speed(r, max(4, args.speeds // (1 + n // 25)), "full", 3 if n < 200 else 1)
        rows.append(dict(elements=n, dof=r.n_dof, reduced_per_speed_s=red, reduced_setup_s=setup, reduced_method=method, full_per_speed_s=full))
        print(json.dumps(rows[-1]), flush=True)
    n = np.array([r["elements"] for r in rows], float)
    red = np.array([r["reduced_per_speed_s"] for r in rows])
    fm = np.array([r["full_per_speed_s"] is not None for r in rows])
    full = np.array([r["full_per_speed_s"] or np.nan for r in rows])
    setup = np.array([r["reduced_setup_s"] for r in rows])
    p_red = float(np.polyfit(np.log(n), np.log(red), 1)[0])
    big = n >= 96  # the setup's dense rest-mode eigendecomposition dominates from here
    p_setup = float(np.polyfit(np.log(n[big]), np.log(np.maximum(setup[big], 1e-9)), 1)[0]) if big.sum() >= 2 else None
    p_full = float(np.polyfit(np.log(n[fm]), np.log(full[fm]), 1)[0]) if fm.sum() >= 2 else None
    out = dict(rows=rows, exponent_reduced=p_red, exponent_reduced_setup=p_setup, exponent_full=p_full, cpus=os.cpu_count(), loadavg=os.getloadavg())
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "cost_growth.json").write_text(json.dumps(out, indent=2) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
    ax.loglog(n, red * 1e6, "o-", label=f"reduced, per speed (slope {p_red:.2f})")
    ax.loglog(n, np.maximum(setup, 1e-9) * 1e6, "^--", label="reduced, per call setup" + (f" (slope {p_setup:.2f} from 96 el.)" if p_setup else ""))
    if p_full is not None:
        ax.loglog(n[fm], full[fm] * 1e6, "s-", label=f"full, per speed (slope {p_full:.2f})")
    ax.set_xlabel("shaft elements")
    ax.set_ylabel("time [us]")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    ax.set_title("Campbell sweep cost per speed (ACWW model)")
    fig.tight_layout()
    fig.savefig(HERE / "results" / "cost_growth.png")
    print(f"exponents: reduced per speed {p_red:.2f}, reduced setup {p_setup}, full per speed {p_full}")


if __name__ == "__main__":
    main()
