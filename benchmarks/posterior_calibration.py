"""Calibration of the posterior (`rotorjax.identify.posterior`) on seeded synthetic problems.

For each parameter class (1, 2 and 3 parameters of the acww1000 example at rest: the two bearing
stiffnesses on a log scale, the separator's diametral inertia on a linear one), `--problems`
problems: the truth drawn from the prior (uniform over the bounds on each parameter's scale), the
measured natural frequencies simulated with the model at the truth plus Gaussian noise of the
stated sigma, NUTS chains started from independent prior draws, and per parameter whether the 90 %
interval covers the truth; and the rank of the truth among (thinned) draws, which simulation-based
calibration (Talts et al. 2018) requires to be uniform. Every problem and chain of a class runs in
one vmapped program (`rotorjax.identify.posterior_draws`), compiled once per class.

    PYTHONPATH=$PWD python3 benchmarks/posterior_calibration.py --problems 12

writes benchmarks/results/posterior_calibration.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import rotorjax.identify as rid  # noqa: E402
from rotorjax.identify._posterior import diagnostics  # noqa: E402

LOWER = {"path": "bearing.lower.kxx", "link": ["bearing.lower.kyy"], "lower": 3e7, "upper": 3e8}
UPPER = {"path": "bearing.upper.kxx", "link": ["bearing.upper.kyy"], "lower": 3e7, "upper": 3e8}
ID = {"path": "disk.separator.Id", "lower": 15.96, "upper": 23.94, "scale": "linear"}
#: (class name, parameters, 1-based positions of the measured modes at rest, sigma in Hz)
CLASSES = (
    ("1 parameter (bearing.lower k, log)", (LOWER,), (1,), 0.05),
    ("2 parameters (both bearings' k, log)", (LOWER, UPPER), (1, 3), 0.05),
    ("3 parameters (both k, log; separator Id, linear)", (LOWER, UPPER, ID), (1, 3, 5), 0.05),
)


def run_class(name, parameters, modes, sigma, problems, chains, warmup, samples, seed):
    rng = np.random.default_rng(seed)
    study = rid.study_from_dict(
        {
            "model": "acww1000",
            "measurement": [{"kind": "natural_frequency", "hz": 10.0 * m, "sigma_hz": sigma, "mode": m} for m in modes],
            "parameter": [dict(p, initial=float(np.sqrt(p["lower"] * p["upper"]))) for p in parameters],
        }
    )
    param = rid.parameterise(study.parameters, study.rotor)
    problem = rid.make_problem(study.rotor, param, study.measurements)
    pairing, _ = problem.pair_at(param.init(), check=False)
    P = param.size
    zlo, zhi = (np.array(b) for b in zip(*[p.natural_bounds for p in param.parameters]))
    z_true = zlo + (zhi - zlo) * rng.uniform(size=(problems, P))
    data = problem.data(pairing)
    clean = np.asarray(jax.jit(jax.vmap(lambda z: problem.predict_z(z, data["pairing"])[0]))(jnp.asarray(z_true)))
    hz = clean + sigma * rng.standard_normal(clean.shape)
    # every chain of every problem: its own measured rows, starts at independent prior draws
    hz_b = np.repeat(hz, chains, axis=0)
    z0 = zlo + (zhi - zlo) * rng.uniform(size=(problems * chains, P))
    u0 = np.asarray(param.u_from_natural(jnp.asarray(z0)))
    stacked = jax.tree_util.tree_map(lambda *a: np.stack(a), *[problem.data(pairing, h) for h in hz_b])
    t0 = time.perf_counter()
    u, div, steps = rid.posterior_draws(
        problem, u0, stacked, warmup=warmup, samples=samples, seed=seed, dense_mass=True
    )
    wall = time.perf_counter() - t0
    z = np.asarray(param.natural_from_u(jnp.asarray(u))).reshape(problems, chains, samples, P)
    covered = np.zeros((problems, P), bool)
    ranks = np.zeros((problems, P), int)
    rhat = np.zeros((problems, P))
    ess = np.zeros((problems, P))
    thin = max(1, (chains * samples) // 100)  # ~100 draws: ranks 0..L, less autocorrelated
    for k in range(problems):
        flat = z[k].reshape(-1, P)
        lo, hi = np.quantile(flat, [0.05, 0.95], axis=0)
        covered[k] = (lo <= z_true[k]) & (z_true[k] <= hi)
        ranks[k] = np.sum(flat[::thin] < z_true[k], axis=0)
        rhat[k], ess[k] = diagnostics(z[k])
    L = flat[::thin].shape[0]
    hist = np.histogram(ranks.ravel(), bins=5, range=(0, L + 1))[0]
    expected = ranks.size / 5
    chi2 = float(np.sum((hist - expected) ** 2 / expected))
    return {
        "class": name,
        "paths": param.paths,
        "scales": [p.scale for p in param.parameters],
        "modes": list(modes),
        "sigma_hz": sigma,
        "problems": problems,
        "coverage_90_per_parameter": {p: float(np.mean(covered[:, i])) for i, p in enumerate(param.paths)},
        "coverage_90": float(np.mean(covered)),
        "covered": int(np.sum(covered)),
        "intervals": int(covered.size),
        "sbc_ranks": ranks.tolist(),
        "sbc_draws_ranked": int(L),
        "sbc_histogram_5_bins": hist.tolist(),
        "sbc_chi2_4_dof": chi2,  # 9.49 is its 95 % quantile
        "rhat_max": float(np.nanmax(rhat)),
        "problems_rhat_above_1.01": int(np.sum(np.any(rhat > 1.01, axis=1))),
        "ess_min": float(np.nanmin(ess)),
        "divergences": int(np.sum(div)),
        "steps_per_draw": float(np.mean(steps)),
        "sampling_wall_s_including_compilation": wall,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--problems", type=int, default=12, help="problems per parameter class")
    ap.add_argument("--chains", type=int, default=2)
    ap.add_argument("--warmup", type=int, default=200)
    ap.add_argument("--samples", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--classes", default="1,2", help="parameter classes to run (1, 2, 3: the number of parameters), comma-separated"
    )
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "posterior_calibration.json"))
    a = ap.parse_args()
    t0 = time.perf_counter()
    results = []
    chosen = {int(c) for c in a.classes.split(",")}
    for k, (name, params, modes, sigma) in enumerate(CLASSES):
        if len(params) not in chosen:
            continue
        r = run_class(name, params, modes, sigma, a.problems, a.chains, a.warmup, a.samples, a.seed + 1000 * k)
        print(
            f"{name}: coverage {r['covered']}/{r['intervals']} = {r['coverage_90']:.2f}, "
            f"SBC chi2 {r['sbc_chi2_4_dof']:.2f}, R-hat max {r['rhat_max']:.3f}, divergences {r['divergences']}, "
            f"{r['sampling_wall_s_including_compilation']:.0f} s",
            flush=True,
        )
        results.append(r)
        write(a, chosen, results, t0)  # after every class: a long run killed later keeps what it did


def write(a, chosen, results, t0):
    covered = sum(r["covered"] for r in results)
    total = sum(r["intervals"] for r in results)
    doc = {
        "what": "90 % posterior intervals covering the truth on seeded synthetic problems (truth from the prior, "
        "noisy natural frequencies of acww1000 at rest); SBC ranks of the truth",
        "settings": {
            "classes": sorted(chosen),
            "problems_per_class": a.problems,
            "chains": a.chains,
            "warmup": a.warmup,
            "samples": a.samples,
        },
        "seed": a.seed,
        "problems": a.problems * len(results),
        "coverage_90_overall": covered / total,
        "covered": covered,
        "intervals": total,
        "classes": results,
        "wall_s": time.perf_counter() - t0,
        "load_average_1min_at_end": os.getloadavg()[0],
        "machine": f"{platform.machine()} {os.cpu_count()} CPUs, Python {platform.python_version()}, "
        f"jax {jax.__version__}",
        "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
    }
    out = Path(a.out)
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"so far: coverage {covered}/{total} = {covered / total:.3f}; {doc['wall_s']:.0f} s; wrote {out}")


if __name__ == "__main__":
    main()
