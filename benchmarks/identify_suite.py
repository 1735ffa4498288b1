#!/usr/bin/env python3
"""Seeded synthetic identification problems recovered by the default `[fit]` settings.

    python benchmarks/identify_suite.py [--problems N] [--seed S] [--out FILE]

Each problem draws a family and a hidden truth from a seed, computes noiseless data with the
library (full model), and runs `rotorjax.identify.identify` with the study's default fit
settings (global search), started from the model's nominal values. Families (2 to 8
parameters; isotropic and anisotropic supports; natural frequencies at rest and spinning,
named or paired automatically; 1X critical speeds): see `FAMILIES`. A problem is recovered
when the best solution, or the x/y mirror the report lists with it, equals the truth to 1e-4
relative in every parameter. `tests/test_identify_global.py` runs a small seeded sample;
this script runs the full set and writes benchmarks/results/identify_suite.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

# BLAS single-threaded, as the ROSS side and the `rotorjax` command: on 2 shared cores
# OpenBLAS threads slow the small solves of these models by 10-100x (set before numpy loads)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import rotorjax as rj  # noqa: E402
import rotorjax.identify as rid  # noqa: E402
from rotorjax.model import replace_values  # noqa: E402

#: relative agreement with the truth (or its mirror) that counts as recovered
RECOVERED = 1e-4
SIGMA_HZ = 0.01


def small_model(elements=(1, 1, 2)):
    """The ACWW geometry (bearings at 0.15 and 0.45 m, separator at 1.2 m) with few elements:
    the synthetic data come from the same model, so recovery is exact; small matrices keep a
    problem to a few seconds."""
    e1, e2, e3 = elements
    return rj.rotor_from_dict(
        {
            "name": "small ACWW",
            "beam": "rayleigh",
            "material": {"steel": {"E": 2.1e11, "rho": 7850.0, "nu": 0.3}},
            "shaft": [
                {"length": 0.15, "od": 0.07, "material": "steel", "elements": e1},
                {"length": 0.30, "od": 0.07, "material": "steel", "elements": e2},
                {"length": 0.75, "od": 0.07, "material": "steel", "elements": e3},
            ],
            "disk": [
                {"name": "coupling", "at": 0.0, "mass": 20.43, "Id": 0.1491, "Ip": 0.2808},
                {"name": "separator", "at": 1.2, "mass": 202.6, "Id": 19.95, "Ip": 24.83},
            ],
            "bearing": [
                {"name": "upper", "at": 0.15, "kxx": 1e8, "kyy": 1e8},
                {"name": "lower", "at": 0.45, "kxx": 1e8, "kyy": 1e8},
            ],
        }
    )


K = (1e6, 1e10)
# (path, lower, upper, scale, links)
ISO = [
    ("bearing.upper.kxx", *K, "log", ("bearing.upper.kyy",)),
    ("bearing.lower.kxx", *K, "log", ("bearing.lower.kyy",)),
]
ANISO = [
    ("bearing.upper.kxx", *K, "log", ()),
    ("bearing.upper.kyy", *K, "log", ()),
    ("bearing.lower.kxx", *K, "log", ()),
    ("bearing.lower.kyy", *K, "log", ()),
]
INERTIA = [("disk.separator.Id", 5.0, 60.0, "linear", ()), ("disk.separator.Ip", 5.0, 60.0, "linear", ())]
MASS = [("disk.separator.mass", 100.0, 400.0, "log", ()), ("disk.coupling.mass", 5.0, 80.0, "log", ())]

#: name: (parameters, measurements); a measurement set is [(kind, rpm or order, count, named)]
FAMILIES = {
    "iso2-rest": (ISO, [("natural_frequency", 0.0, 4, True)]),
    "iso2-critical": (ISO, [("critical_speed", 1.0, 2, False), ("natural_frequency", 0.0, 2, True)]),
    "iso4-spinning": (ISO + INERTIA, [("natural_frequency", 0.0, 4, True), ("natural_frequency", 3000.0, 6, True)]),
    "iso4-auto": (ISO + INERTIA, [("natural_frequency", 0.0, 4, False), ("natural_frequency", 3000.0, 6, False)]),
    "aniso4-rest": (ANISO, [("natural_frequency", 0.0, 8, True)]),
    "aniso4-critical": (ANISO, [("critical_speed", 1.0, 4, False), ("natural_frequency", 0.0, 4, True)]),
    "aniso6-spinning": (
        ANISO + INERTIA,
        [("natural_frequency", 0.0, 6, True), ("natural_frequency", 1800.0, 6, True)],
    ),
    "aniso8-spinning": (
        ANISO + INERTIA + MASS,
        [
            ("natural_frequency", 0.0, 8, True),
            ("natural_frequency", 1800.0, 8, True),
            ("natural_frequency", 3600.0, 8, True),
        ],
    ),
}


def draw_truth(params, rng):
    """Inside the middle 80 % of every range (natural coordinates)."""
    out = {}
    for path, lo, hi, scale, _links in params:
        q = rng.uniform(0.1, 0.9)
        out[path] = float(np.exp(np.log(lo) + q * (np.log(hi) - np.log(lo)))) if scale == "log" else lo + q * (hi - lo)
    return out


def measurements(rotor_truth, mset):
    out = []
    for kind, at, count, named in mset:
        if kind == "natural_frequency":
            m = rj.modes(rotor_truth, at, count=count, reduction="full")
            previous = None
            for k, f in enumerate(np.asarray(m.frequency_hz)):
                if not named and previous is not None and abs(f - previous) <= 1e-7 * f:
                    continue  # a degenerate x/y pair is one measured frequency unless its modes are named
                previous = f
                out.append(
                    rid.natural_frequency(
                        float(f), SIGMA_HZ, rpm=at, mode=k + 1 if named else None, name=f"{at:g} rpm mode {k + 1}"
                    )
                )
        else:
            c = rj.critical_speeds(rotor_truth, order=at, reduction="full")
            hz = np.asarray(c.rpm) / 60.0
            whirl = {1: "forward", -1: "backward"}
            w = np.asarray(c.whirl)
            fin = [i for i in np.argsort(hz) if np.isfinite(hz[i])][:count]
            for j, i in enumerate(fin):
                out.append(
                    rid.critical_speed(
                        float(hz[i]), SIGMA_HZ, order=at, whirl=whirl.get(int(w[i])), name=f"critical {j + 1}"
                    )
                )
    return out


def make(seed):
    """(family name, study, truth dict) of problem `seed`."""
    rng = np.random.default_rng(seed)
    names = list(FAMILIES)
    family = names[seed % len(names)]
    params, mset = FAMILIES[family]
    truth = draw_truth(params, rng)
    rotor = small_model()
    values = {}
    for path, *_rest, links in params:
        for q in (path, *links):
            values[q] = truth[path]
    meas = measurements(replace_values(rotor, values), mset)
    parameters = tuple(rid.Parameter(p, lo, hi, sc, link=ln) for p, lo, hi, sc, ln in params)
    study = rid.Study(
        source=f"suite {seed} ({family})",
        rotor=rotor,
        model="small ACWW",
        measurements=tuple(meas),
        parameters=parameters,
        options=rid.FitOptions(),
        seed=0,
    )
    return family, study, truth


def recovered(result, truth) -> tuple:
    """(recovered, worst relative error of the best solution or its mirror)."""
    paths = result.problem.parameterisation.paths
    t = np.array([truth[p] for p in paths])
    errs = []
    for k, s in enumerate(result.solutions):
        if k == 0 or "mirror" in s["note"]:
            errs.append(float(np.max(np.abs(np.asarray(s["values"]) / t - 1.0))))
    worst = min(errs)
    return worst <= RECOVERED, worst


def run(seeds, *, log=print):
    rows = []
    for seed in seeds:
        family, study, truth = make(seed)
        t = time.perf_counter()
        res = rid.identify(study, quiet=True)
        wall = time.perf_counter() - t
        ok, err = recovered(res, truth)
        rows.append(
            {
                "seed": seed,
                "family": family,
                "parameters": len(truth),
                "measurements": len(study.measurements),
                "recovered": bool(ok),
                "converged": bool(res.converged),
                "relative_error": err,
                "solutions": len(res.solutions),
                "loss": res.loss,
                "wall_s": wall,
            }
        )
        log(
            f"{seed:3d} {family:16s} P={len(truth)} M={len(study.measurements):2d} "
            f"{'recovered' if ok else 'MISSED   '} err {err:.1e} solutions {len(res.solutions)} {wall:6.1f} s"
        )
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0, help="first seed")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "identify_suite.json"))
    a = ap.parse_args()
    t = time.perf_counter()
    rows = run(range(a.seed, a.seed + a.problems), log=lambda s: print(s, flush=True))
    rate = sum(r["recovered"] for r in rows) / len(rows)
    doc = {
        "problems": len(rows),
        "recovered": sum(r["recovered"] for r in rows),
        "rate": rate,
        "criterion": f"best solution or its listed x/y mirror within {RECOVERED:g} relative of the truth",
        "wall_s": time.perf_counter() - t,
        "load_average": os.getloadavg()[0],
        "rows": rows,
    }
    Path(a.out).write_text(json.dumps(doc, indent=1) + "\n")
    print(f"recovered {doc['recovered']}/{len(rows)} ({100 * rate:.1f} %) in {doc['wall_s']:.0f} s -> {a.out}")


if __name__ == "__main__":
    main()
