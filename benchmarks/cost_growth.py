"""Per-speed cost of a Campbell sweep against element count, full vs reduced model.

    python benchmarks/cost_growth.py [--elements 24 48 96 200 400 800] [--speeds 200]

Writes benchmarks/results/cost_growth.json and .png and prints the fitted exponents
(time per speed ~ elements^p). The full model is only timed up to --full-max elements (its
dense eigenproblem grows as N^3).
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


def per_speed(rotor, speeds, reduction):
    import jax.numpy as jnp

    import rotorjax as rj

    rpm = jnp.linspace(0, 10000, speeds)
    c = rj.campbell(rotor, rpm, reduction=reduction)
    c.frequency_hz.block_until_ready()
    best = float("inf")
    for _ in range(2):
        t = time.perf_counter()
        c = rj.campbell(rotor, rpm, reduction=reduction)
        c.frequency_hz.block_until_ready()
        best = min(best, time.perf_counter() - t)
    return best / speeds, c.method


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--elements", type=int, nargs="+", default=[24, 48, 96, 200, 400, 800])
    ap.add_argument("--speeds", type=int, default=200)
    ap.add_argument("--full-max", type=int, default=400)
    args = ap.parse_args()
    rows = []
    for n in args.elements:
        r = acww(n)
        red, method = per_speed(r, args.speeds, "reduced")
        full = per_speed(r, max(5, args.speeds // (1 + n // 50)), "full")[0] if n <= args.full_max else None
        rows.append(dict(elements=n, dof=r.n_dof, reduced_per_speed_s=red, reduced_method=method, full_per_speed_s=full))
        print(json.dumps(rows[-1]), flush=True)
    n = np.array([r["elements"] for r in rows], float)
    red = np.array([r["reduced_per_speed_s"] for r in rows])
    fm = np.array([r["full_per_speed_s"] is not None for r in rows])
    full = np.array([r["full_per_speed_s"] or np.nan for r in rows])
    p_red = float(np.polyfit(np.log(n), np.log(red), 1)[0])
    p_full = float(np.polyfit(np.log(n[fm]), np.log(full[fm]), 1)[0]) if fm.sum() >= 2 else None
    out = dict(rows=rows, exponent_reduced=p_red, exponent_full=p_full, cpus=os.cpu_count(), loadavg=os.getloadavg())
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "cost_growth.json").write_text(json.dumps(out, indent=2) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
    ax.loglog(n, red * 1e6, "o-", label=f"reduced (slope {p_red:.2f})")
    if p_full is not None:
        ax.loglog(n[fm], full[fm] * 1e6, "s-", label=f"full (slope {p_full:.2f})")
    ax.set_xlabel("shaft elements")
    ax.set_ylabel("time per speed [us]")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    ax.set_title("Campbell sweep cost per speed (ACWW model)")
    fig.tight_layout()
    fig.savefig(HERE / "results" / "cost_growth.png")
    print(f"exponent: reduced {p_red:.2f}, full {p_full}")


if __name__ == "__main__":
    main()
