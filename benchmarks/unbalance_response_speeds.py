#!/usr/bin/env python3
"""The forced-response kernel (issue 20): `rotorjax.unbalance_response` over 1000 speeds and the
main job, before and after, side by side in one run.

    PYTHONPATH=$PWD python benchmarks/unbalance_response_speeds.py --baseline DIR \\
        [--baseline-rev REV] [--rounds 3] [--repeat 15] [--main-job-rounds 3] [--out FILE]

DIR is a checkout of the code before the change (e.g. `git archive main | tar -x -C DIR`).
Everything runs in fresh processes, the two checkouts interleaved round by round (A B A B ...)
so that both see the same load (the machine is shared: the 1-minute load average is recorded
before every run; read the figures as ratios under the same load):

* unbalance_response: the ACWW 1000 example (25 nodes, 100 DOFs), 1 g m at the separator,
  `--speeds` speeds from 1 to 3000 rpm. "cold": the first call in a fresh process (tracing and
  compilation included, no persistent compilation cache), "process": that worker's whole wall
  time (interpreter, imports, the model, the first call, the warm-up and the `--repeat` timed
  calls); "compiled": the median of `--repeat` calls after a warm-up. The two responses are
  compared (largest difference over the largest |q|).
* the main job: `python identify/fit.py --quiet` as a whole cold process (compilation cache
  off; it writes nothing), wall and CPU time (user + system of the child) and exit code,
  `--main-job-rounds` rounds.
* crossover (this checkout only): `rotorjax.forced.solve` compiled, dense against node by
  node, on the main job's model with 8, 16, 24 and 48 elements at 1, 16, 241 and 1000 points:
  the run times behind `rotorjax.forced.BANDED_MIN_NODES` and its companions.

Writes benchmarks/results/unbalance_response_speeds.json.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# BLAS single-threaded, as the `rotorjax` command: on 2 shared cores OpenBLAS's threads slow
# the small solves of these models by 10-100x (set before numpy loads, and for the workers)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]


def worker(speeds: int, repeat: int, out: str) -> None:
    """Time one checkout in this process (the first rotorjax import) and write the figures."""
    import jax
    import numpy as np

    import rotorjax as rj

    rotor = rj.examples.acww1000()
    rpm = np.linspace(1.0, 3000.0, speeds)
    unbalance = rj.Unbalance(at=1.2, kg_m=1e-3)
    run = lambda: np.asarray(jax.block_until_ready(rj.unbalance_response(rotor, unbalance, rpm).q))
    t0 = time.perf_counter()
    q = run()
    cold = time.perf_counter() - t0
    run()  # warm-up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        run()
        times.append(time.perf_counter() - t0)
    np.save(out + ".npy", q)
    doc = dict(cold_s=cold, compiled_median_s=statistics.median(times), compiled_s=times, n_dof=int(rotor.n_dof))
    Path(out).write_text(json.dumps(doc))


def crossover(repeat: int = 9) -> list:
    """Run times (compiled, median of `repeat`) of `forced.solve`, dense and node by node."""
    import tomllib

    import jax
    import jax.numpy as jnp

    import rotorjax as rj
    from rotorjax import forced

    jax.config.update("jax_enable_x64", True)
    d0 = tomllib.loads((ROOT / "identify" / "data" / "acww1000_soft.toml").read_text())
    rows = []
    for elements in (8, 16, 24, 48):
        rotor = rj.rotor_from_dict({**d0, "shaft": [dict(d0["shaft"][0], elements=elements)]})
        U = jnp.ones((rotor.n_dof, 1), complex)
        for S in (1, 16, 241, 1000):
            w = jnp.linspace(10.0, 300.0, S)
            row = dict(nodes=rotor.n_nodes, points=S, default_banded=forced.forced_system(rotor).uses_banded(S))
            for banded in (False, True):
                f = jax.jit(
                    lambda r, w, U=U, b=banded: forced.solve(r, w, w, (w**2)[:, None, None] * U[None], banded=b)
                )
                t0 = time.perf_counter()
                jax.block_until_ready(f(rotor, w))
                first = time.perf_counter() - t0
                ts = []
                for _ in range(repeat):
                    t0 = time.perf_counter()
                    jax.block_until_ready(f(rotor, w))
                    ts.append(time.perf_counter() - t0)
                key = "banded" if banded else "dense"
                row[f"{key}_run_ms"] = 1e3 * statistics.median(ts)
                row[f"{key}_first_call_s"] = first
            rows.append(row)
            print(
                f"crossover: {row['nodes']} nodes, {S} points: dense {row['dense_run_ms']:.3f} ms, "
                f"banded {row['banded_run_ms']:.3f} ms",
                flush=True,
            )
    return rows


def _env(checkout: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "ROTORJAX_XLA_OPTIONS", "PYTHONPATH")}
    return dict(env, PYTHONPATH=str(checkout), ROTORJAX_CACHE_DIR="off", JAX_ENABLE_COMPILATION_CACHE="false")


def run_worker(checkout: Path, speeds: int, repeat: int, out: Path) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(out), "--speeds", str(speeds)]
    t0 = time.perf_counter()
    proc = subprocess.run(
        [*cmd, "--repeat", str(repeat)], env=_env(checkout), capture_output=True, text=True, cwd=checkout
    )
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"worker for {checkout} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return dict(json.loads(out.read_text()), process_s=wall)


def main_job(checkout: Path) -> dict:
    """One cold `identify/fit.py --quiet` of `checkout` (compilation cache off)."""
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(
        [sys.executable, str(checkout / "identify" / "fit.py"), "--quiet"],
        env=dict(_env(checkout), MPLBACKEND="Agg"),
        capture_output=True,
        text=True,
        cwd=checkout,
        timeout=900,
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return dict(wall_s=round(wall, 2), cpu_s=round(cpu, 2), exit=p.returncode, load_1min_before=load)


def revision(checkout: Path) -> str | None:
    """The short commit, with "-dirty" for uncommitted changes (None outside git)."""
    git = lambda *a: subprocess.run(["git", *a], cwd=checkout, capture_output=True, text=True)
    head = git("rev-parse", "--short", "HEAD")
    if head.returncode != 0:
        return None
    dirty = git("status", "--porcelain", "--untracked-files=no").stdout.strip()
    return head.stdout.strip() + ("-dirty" if dirty else "")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", metavar="DIR", help="the BEFORE checkout (required)")
    ap.add_argument("--baseline-rev", default=None, help="the BEFORE checkout's revision, for the record")
    ap.add_argument("--speeds", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=3, help="unbalance_response worker processes per checkout")
    ap.add_argument("--repeat", type=int, default=15, help="compiled calls timed per worker")
    ap.add_argument("--main-job-rounds", type=int, default=3)
    ap.add_argument("--no-crossover", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "unbalance_response_speeds.json"))
    ap.add_argument("--worker", metavar="FILE", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.speeds, args.repeat, args.worker)
        return
    if not args.baseline:
        ap.error("--baseline DIR is required")

    import numpy as np

    sides = {"before": Path(args.baseline).resolve(), "after": ROOT}
    runs = {k: [] for k in sides}
    jobs = {k: [] for k in sides}
    order = []
    q = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for side, checkout in sides.items():
                load = os.getloadavg()[0]
                out = Path(tmp) / f"{side}{r}.json"
                runs[side].append(dict(run_worker(checkout, args.speeds, args.repeat, out), load_1min_before=load))
                q[side] = np.load(str(out) + ".npy")
                x = runs[side][-1]
                print(
                    f"unbalance_response {side}: cold {x['cold_s']:.2f} s, process {x['process_s']:.2f} s, "
                    f"compiled {1e3 * x['compiled_median_s']:.1f} ms (load {load:.2f})",
                    flush=True,
                )
    for r in range(args.main_job_rounds):
        for side, checkout in sides.items():
            jobs[side].append(dict(main_job(checkout), round=r))
            order.append(side)
            print(f"main job {side}: {jobs[side][-1]}", flush=True)
    summary = {}
    for side, rs in runs.items():
        summary[side] = dict(
            checkout=str(sides[side]),
            revision=revision(ROOT) if side == "after" else args.baseline_rev,
            unbalance_response=dict(
                cold_median_s=statistics.median(x["cold_s"] for x in rs),
                process_median_s=statistics.median(x["process_s"] for x in rs),
                compiled_median_s=statistics.median(x["compiled_median_s"] for x in rs),
                runs=rs,
            ),
            main_job=dict(
                wall_median_s=statistics.median(x["wall_s"] for x in jobs[side]),
                cpu_median_s=statistics.median(x["cpu_s"] for x in jobs[side]),
                runs=jobs[side],
            ),
        )
    b, a = summary["before"], summary["after"]
    ub, ua = b["unbalance_response"], a["unbalance_response"]
    doc = dict(
        what=(
            "rotorjax.unbalance_response(acww1000, Unbalance(at=1.2, kg_m=1e-3), linspace(1, 3000, speeds)) "
            "and python identify/fit.py --quiet, before and after the forced-response kernel"
        ),
        speeds=args.speeds,
        rounds=args.rounds,
        repeat=args.repeat,
        main_job_rounds=args.main_job_rounds,
        main_job_order=order,
        measured_utc=datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M"),
        machine=f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
        note=(
            "shared machine (see the loads): compare the sides as ratios under the same load. cold: first call "
            "in a fresh process, compilation included, no persistent cache; process: that worker's wall time; "
            "compiled: median of `repeat` calls after a warm-up; main job: whole cold process, cache off."
        ),
        **summary,
        speedup_compiled=ub["compiled_median_s"] / ua["compiled_median_s"],
        speedup_cold=ub["cold_median_s"] / ua["cold_median_s"],
        main_job_after_over_before_wall=a["main_job"]["wall_median_s"] / b["main_job"]["wall_median_s"],
        main_job_after_over_before_cpu=a["main_job"]["cpu_median_s"] / b["main_job"]["cpu_median_s"],
        max_relative_difference_q=float(np.max(np.abs(q["after"] - q["before"])) / np.max(np.abs(q["before"]))),
    )
    if not args.no_crossover:
        sys.path.insert(0, str(ROOT))
        doc["crossover"] = crossover()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")
    print(
        f"unbalance_response: compiled {doc['speedup_compiled']:.1f}x faster, cold {doc['speedup_cold']:.2f}x; "
        f"main job after/before wall {doc['main_job_after_over_before_wall']:.2f}, "
        f"CPU {doc['main_job_after_over_before_cpu']:.2f}; max rel diff q {doc['max_relative_difference_q']:.1e}"
    )


if __name__ == "__main__":
    main()
