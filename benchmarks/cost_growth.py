"""Per-speed cost of a Campbell sweep against element count, full vs reduced model.

    python benchmarks/cost_growth.py [--elements 24 48 96 200 400 800] [--speeds 1000]

Writes benchmarks/results/cost_growth.json and .png and prints the fitted exponents
(time per speed ~ elements^p). Per speed: the compiled sweep
alone on prebuilt factors; the reduced path's per-call setup (assembly, rest modes, basis,
error estimate) is reported apart. The full model is only timed up to --full-max elements (its dense
eigenproblem grows as N^3).
"""

from __future__ import annotations

import argparse
import json
import os
import time
import tomllib
from pathlib import Path

# BLAS single-threaded, as the ROSS side and the `rotorjax` command: on 2 shared cores
# OpenBLAS threads slow the small solves of these models by 10-100x (set before numpy loads)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

HERE = Path(__file__).resolve().parent


def acww(n):
    import rotorjax as rj
    from rotorjax.examples import EXAMPLES

    d = tomllib.loads(EXAMPLES["acww1000"].read_text())
    d["shaft"][0]["elements"] = n
    return rj.rotor_from_dict(d)


def _best(fn, *args, repeats=3):
    import jax

    jax.block_until_ready(fn(*args))  # compiles
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - t)
    return best


def per_speed(rotor, speeds, reduction, repeats=3):
    """(time per speed, time per call that does not depend on the speeds, method).

    Per speed: the compiled sweep alone (`_campbell_core`: one eigendecomposition per speed
    and the MAC tracking) on factors built beforehand, over `speeds` speeds. Setup: a whole
    `rotorjax.campbell` call (assembly, rest modes, basis, error estimate, sweep) less that.
    Both after compilation, best of `repeats`.
    """
    from functools import partial

    import jax
    import jax.numpy as jnp

    import rotorjax as rj
    from rotorjax.analyses._campbell import _campbell_core
    from rotorjax.eigen import prepare
    from rotorjax.reduction import basis_of_method, reduced_factors

    rpm = jnp.linspace(0, 10000, speeds)
    c = rj.campbell(rotor, rpm, reduction=reduction)
    method = c.method
    if method == "full":
        f = jax.jit(prepare, static_argnums=1)(rotor, c.solver)
    else:
        f = jax.jit(reduced_factors, static_argnums=(1, 2))(rotor, c.solver, basis_of_method(method))
    core = jax.jit(partial(_campbell_core, count=6))
    sweep = _best(core, f, rpm, repeats=repeats)
    whole = _best(lambda r: rj.campbell(rotor, r, reduction=reduction).frequency_hz, rpm, repeats=repeats)
    return sweep / speeds, max(whole - sweep, 0.0), method


def main():
    import jax

    jax.config.update("jax_enable_x64", True)  # the benchmark's own process: float64 in its own jit too
    ap = argparse.ArgumentParser()
    ap.add_argument("--elements", type=int, nargs="+", default=[24, 48, 96, 200, 400, 800])
    ap.add_argument("--speeds", type=int, default=1000)
    ap.add_argument("--full-max", type=int, default=400)
    ap.add_argument("--replot", action="store_true", help="redraw the figure from results/cost_growth.json")
    args = ap.parse_args()
    path = HERE / "results" / "cost_growth.json"
    if args.replot:
        plot(json.loads(path.read_text()))
        return
    rows = []
    for n in args.elements:
        r = acww(n)
        if not rows:  # warm-up: the first measurement of a process runs slow (24 el.: 36 vs 25 us)
            per_speed(r, args.speeds, "reduced")
        red, setup, method = per_speed(r, args.speeds, "reduced")
        full = None
        if n <= args.full_max:
            full, _, _ = per_speed(r, max(4, args.speeds // (1 + n // 25)), "full", 3 if n < 200 else 1)
        rows.append(
            dict(
                elements=n,
                dof=r.n_dof,
                reduced_per_speed_s=red,
                reduced_setup_s=setup,
                reduced_method=method,
                full_per_speed_s=full,
            )
        )
        print(json.dumps(rows[-1]), flush=True)
    n, red, setup, full, fm = _columns(rows)
    p_red = float(np.polyfit(np.log(n), np.log(red), 1)[0])
    big = n >= 96  # the setup's dense rest-mode eigendecomposition dominates from here
    p_setup = float(np.polyfit(np.log(n[big]), np.log(np.maximum(setup[big], 1e-9)), 1)[0]) if big.sum() >= 2 else None
    p_full = float(np.polyfit(np.log(n[fm]), np.log(full[fm]), 1)[0]) if fm.sum() >= 2 else None
    out = dict(
        rows=rows,
        exponent_reduced=p_red,
        exponent_reduced_setup=p_setup,
        exponent_full=p_full,
        cpus=os.cpu_count(),
        loadavg=os.getloadavg(),
        date=time.strftime("%Y-%m-%d %H:%M"),
    )
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    plot(out)
    print(f"exponents: reduced per speed {p_red:.2f}, reduced setup {p_setup}, full per speed {p_full}")


def _columns(rows):
    n = np.array([r["elements"] for r in rows], float)
    red = np.array([r["reduced_per_speed_s"] for r in rows])
    setup = np.array([r["reduced_setup_s"] for r in rows])
    full = np.array([r["full_per_speed_s"] or np.nan for r in rows])
    return n, red, setup, full, np.isfinite(full)


def plot(out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    n, red, setup, full, fm = _columns(out["rows"])
    p_red, p_setup, p_full = out["exponent_reduced"], out["exponent_reduced_setup"], out["exponent_full"]
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=110)
    ax.loglog(n, red * 1e6, "o-", label=f"reduced, per speed (slope {p_red:.2f})")
    ax.loglog(
        n,
        np.maximum(setup, 1e-9) * 1e6,
        "^--",
        label="reduced, once per call" + (f" (slope {p_setup:.2f} from 96 el.)" if p_setup else ""),
    )
    if p_full is not None:
        ax.loglog(n[fm], full[fm] * 1e6, "s-", label=f"full, per speed (slope {p_full:.2f})")
    ax.set_xticks(n)
    ax.set_xticklabels([str(int(v)) for v in n])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("shaft elements")
    ax.set_ylabel("time [us]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title("Campbell sweep cost against model size (ACWW model)")
    fig.tight_layout()
    fig.savefig(HERE / "results" / "cost_growth.png")


if __name__ == "__main__":
    main()
