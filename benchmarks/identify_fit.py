#!/usr/bin/env python3
"""Timing of identification (not a test): every shipped study cold and warm, and the cost of
one fit iteration against the number of elements.

    python benchmarks/identify_fit.py [--studies NAME ...] [--elements 24 96 400] [--out FILE]

Prints, on whatever machine runs it (with its load average, since the machine may be shared):

* per study under identify/ (every *.toml with [[measurement]] tables): the wall and CPU time
  (user + system, from the child's rusage) of `python identify/fit.py STUDY --quiet --json
  FILE` as a whole process (interpreter start, imports, tracing, compilation, global search,
  fit, uncertainty, report) with an empty compilation cache directory (`ROTORJAX_CACHE_DIR`,
  "cold"), and the second of two runs sharing a fresh cache directory ("warm"), with the exit
  code, the loss and the 1-minute load average before and after the cold run (the machine may
  be shared: CPU time is what the run cost, wall time what the load let it have);
* per element count: the six-parameter problem (identify/six_parameter_anisotropic.toml's
  measurements and parameters on the ACWW model with that many shaft elements), its compiled
  fit loop run for a fixed number of iterations over 8 starts, timed after compilation: the
  cost per iteration (all starts together), and the compile time of that loop.

Writes benchmarks/results/identify_fit.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# BLAS single-threaded, as the ROSS side and the `rotorjax` command: on 2 shared cores
# OpenBLAS threads slow the small solves of these models by 10-100x (set before numpy loads)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def studies():
    out = []
    for p in sorted((ROOT / "identify").glob("*.toml")):
        if any(line.strip() == "[[measurement]]" for line in p.read_text().splitlines()):  # a table, not a comment
            out.append(p)
    return out


def whole_process(config, cache_dir, limit=None):
    """(wall s, CPU s of the process (user + system), exit code ("timeout" past `limit` s),
    JSON report, 1-minute load average before and after) of one run of identify/fit.py."""
    env = dict(os.environ, ROTORJAX_CACHE_DIR=cache_dir)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "fit.json"
        load = os.getloadavg()[0]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        try:
            rc = subprocess.run(
                [sys.executable, str(ROOT / "identify" / "fit.py"), str(config), "--quiet", "--json", str(out)],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                timeout=limit,
            ).returncode
        except subprocess.TimeoutExpired:
            rc = "timeout"  # the child is killed; wall = the limit
        wall = time.perf_counter() - t
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        doc = json.loads(out.read_text()) if out.exists() else {}
    return wall, cpu, rc, doc, (load, os.getloadavg()[0])


def per_iteration(elements: int, iterations: int = 5, starts: int = 8):
    import jax
    import jax.numpy as jnp

    import rotorjax.identify as rid
    from rotorjax.model import load_model

    text = (
        (ROOT / "rotorjax" / "examples" / "acww1000.toml")
        .read_text()
        .replace("elements = 24", f"elements = {elements}")
    )
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "acww.toml"
        path.write_text(text)
        rotor = load_model(str(path))
    study = rid.load_study(ROOT / "identify" / "six_parameter_anisotropic.toml")
    param = rid.parameterise(study.parameters, rotor)
    prob = rid.make_problem(rotor, param, study.measurements)
    u0 = jnp.asarray(rid.design_u(starts, param.size, 0))
    pairing = prob.data(prob.pair_at(u0[0])[0])["pairing"]
    batch = {
        "hz": jnp.broadcast_to(jnp.asarray(prob.measured), (starts, prob.n_data)),
        "pairing": jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (starts, *a.shape)), pairing),
    }
    # tolerance 0: the loop runs exactly `iterations` iterations
    opts = dataclasses.replace(rid.FitOptions(), quiet=True, tolerance=1e-300, max_iterations=iterations)
    # compilation timed on its own (tracing, lowering and XLA), then the compiled loop run
    t = time.perf_counter()
    compiled = rid.fit.lower(prob.residuals_u, u0, batch, prob.n_data, options=opts).compile()
    compile_s = time.perf_counter() - t
    jax.block_until_ready(compiled(u0, batch))
    t = time.perf_counter()
    r = jax.block_until_ready(compiled(u0, batch))
    loop = time.perf_counter() - t
    n = int(max(r.iterations))
    return {
        "elements": elements,
        "dof": rotor.n_dof,
        "basis": prob.reduction,
        "starts": starts,
        "iterations": n,
        "per_iteration_s": loop / max(n, 1),
        "compile_s": compile_s,
    }


def main():
    import jax

    jax.config.update("jax_enable_x64", True)  # the benchmark's own process: float64 in its own jit too
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--studies", nargs="*", help="study file names under identify/ (default: all)")
    ap.add_argument("--elements", nargs="*", type=int, default=[24, 96, 400])
    ap.add_argument("--skip", nargs="*", default=[], help="study file names to leave out")
    ap.add_argument("--limit", type=float, default=None, help="seconds after which a run is stopped (timeout)")
    ap.add_argument("--no-warm", action="store_true", help="cold runs only")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "identify_fit.json"))
    a = ap.parse_args()
    import jax

    load = os.getloadavg()[0]
    print(f"jax {jax.__version__}, {os.cpu_count()} CPUs, load average {load:.1f}")
    rows = []
    chosen = studies() if not a.studies else [ROOT / "identify" / s for s in a.studies]
    chosen = [c for c in chosen if c.name not in a.skip]
    for config in chosen:
        with tempfile.TemporaryDirectory() as empty:  # cold: an empty compilation cache
            cold, cold_cpu, rc, doc, loads = whole_process(config, empty, a.limit)
        warm = warm_cpu = None
        if not a.no_warm and rc != "timeout":
            with tempfile.TemporaryDirectory() as cache:
                whole_process(config, cache, a.limit)
                warm, warm_cpu, _, _, _ = whole_process(config, cache, a.limit)
        row = {
            "study": config.name,
            "cold_s": cold,
            "cold_cpu_s": cold_cpu,
            "warm_s": warm,
            "warm_cpu_s": warm_cpu,
            "exit": rc,
            "converged": doc.get("converged"),
            "loss": doc.get("loss"),
            "solutions": len(doc.get("solutions", [])),
            "load_average_cold": list(loads),
            "load_average": os.getloadavg()[0],
        }
        rows.append(row)
        w = "-" if warm is None else f"{warm:.1f} s (cpu {warm_cpu:.1f} s)"
        print(
            f"{config.name:34s} cold {cold:6.1f} s (cpu {cold_cpu:.1f} s)  warm {w}  exit {rc}  loss {row['loss']}  "
            f"solutions {row['solutions']}  (load {loads[0]:.1f} -> {loads[1]:.1f})",
            flush=True,
        )
    costs = []
    for n in a.elements:
        c = per_iteration(n)
        costs.append(c)
        print(
            f"{n:4d} elements ({c['dof']} DOF, basis {c['basis']}): {1e3 * c['per_iteration_s']:.1f} ms per iteration "
            f"({c['starts']} starts), compile {c['compile_s']:.1f} s",
            flush=True,
        )
    doc = {
        "load_average_start": load,
        "cpus": os.cpu_count(),
        "cache": "cold: an empty ROTORJAX_CACHE_DIR; warm: the second of two runs sharing one",
        "limit_s": a.limit,
        "studies": rows,
        "per_iteration": costs,
    }
    Path(a.out).write_text(json.dumps(doc, indent=1) + "\n")
    print(f"-> {a.out}")


if __name__ == "__main__":
    main()
