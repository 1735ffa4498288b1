"""`rotorjax.unbalance_response` on the ACWW 1000 model over 1000 speeds: compiled and cold.

For this checkout (AFTER) and, with `--baseline DIR`, another one (BEFORE, e.g. the commit
before the forced-response kernel: `git archive bc60acd | tar -x -C DIR`), each in fresh
worker processes (a checkout's package cannot share a process with another one), interleaved
round by round so that both see the same load:

* cold: the first call in a fresh process, compilation included (no persistent compilation
  cache), to the result on the host;
* compiled: the median of `--repeat` calls after a warm-up call, each to the result on the host.

The unbalance is 1 g m at the separator (1.2 m), the speeds `--speeds` points from 1 to 3000
rpm (through the model's forward and backward critical speeds). The workers' responses are
compared (largest |q_after - q_before| over the largest |q_before|). The 1-minute load average
is recorded at each round: the project's machine is shared, so read the figures as ratios
under the same load rather than as absolute times.

    PYTHONPATH=$PWD python benchmarks/unbalance_response_speeds.py \\
        [--baseline DIR --baseline-rev REV] [--rounds 3] [--repeat 15]

Writes `benchmarks/results/unbalance_response_speeds.json`.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

# BLAS single-threaded, as the `rotorjax` command: on 2 shared cores OpenBLAS's threads slow
# the small solves of these models by 10-100x (set before numpy loads, and for the workers)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]


def worker(speeds: int, repeat: int, out: str) -> None:
    """Time one checkout in this process (the first rotorjax import) and write the figures."""
    import time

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
    doc = dict(
        cold_s=cold,
        compiled_median_s=statistics.median(times),
        compiled_min_s=min(times),
        compiled_s=times,
        n_dof=int(rotor.n_dof),
        jax=jax.__version__,
        package=str(Path(rj.__file__).resolve().parent),
    )
    Path(out).write_text(json.dumps(doc))


def run_worker(checkout: Path, speeds: int, repeat: int, out: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(checkout), ROTORJAX_CACHE_DIR="off", JAX_ENABLE_COMPILATION_CACHE="false")
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(out), "--speeds", str(speeds)]
    proc = subprocess.run([*cmd, "--repeat", str(repeat)], env=env, capture_output=True, text=True, cwd=checkout)
    if proc.returncode != 0:
        raise SystemExit(f"worker for {checkout} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return json.loads(out.read_text())


def revision(checkout: Path) -> str | None:
    """`git describe`-like: the short commit, with "-dirty" for uncommitted changes (None outside git)."""
    git = lambda *a: subprocess.run(["git", *a], cwd=checkout, capture_output=True, text=True)
    head = git("rev-parse", "--short", "HEAD")
    if head.returncode != 0:
        return None
    dirty = git("status", "--porcelain", "--untracked-files=no").stdout.strip()
    return head.stdout.strip() + ("-dirty" if dirty else "")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", metavar="DIR", help="the BEFORE checkout, timed in the same interleaved rounds")
    ap.add_argument("--baseline-rev", default=None, help="the BEFORE checkout's revision, for the record")
    ap.add_argument("--speeds", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=3, help="fresh processes per checkout (cold figures)")
    ap.add_argument("--repeat", type=int, default=15, help="compiled calls timed per process")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "unbalance_response_speeds.json"))
    ap.add_argument("--worker", metavar="FILE", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.speeds, args.repeat, args.worker)
        return

    import numpy as np

    sides = {"after": ROOT}
    if args.baseline:
        sides = {"before": Path(args.baseline).resolve(), **sides}
    runs = {k: [] for k in sides}
    loads = []
    q = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for side, checkout in sides.items():
                loads.append(dict(round=r, side=side, load_1min=os.getloadavg()[0]))
                out = Path(tmp) / f"{side}{r}.json"
                runs[side].append(run_worker(checkout, args.speeds, args.repeat, out))
                q[side] = np.load(str(out) + ".npy")
    summary = {}
    for side, rs in runs.items():
        summary[side] = dict(
            checkout=str(sides[side]),
            revision=revision(ROOT) if side == "after" else args.baseline_rev,
            cold_median_s=statistics.median(x["cold_s"] for x in rs),
            cold_s=[x["cold_s"] for x in rs],
            compiled_median_s=statistics.median(x["compiled_median_s"] for x in rs),
            compiled_median_per_process_s=[x["compiled_median_s"] for x in rs],
            compiled_min_s=min(x["compiled_min_s"] for x in rs),
            n_dof=rs[0]["n_dof"],
            jax=rs[0]["jax"],
        )
    doc = dict(
        what="rotorjax.unbalance_response(acww1000, Unbalance(at=1.2, kg_m=1e-3), linspace(1, 3000, speeds))",
        speeds=args.speeds,
        rounds=args.rounds,
        repeat=args.repeat,
        measured_utc=datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M"),
        machine=f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
        note=(
            "shared, loaded machine (other jobs running; see loads): compare the sides as ratios under "
            "the same load, not as absolute times. cold: first call in a fresh process, compilation "
            "included, no persistent cache; compiled: median of `repeat` calls after a warm-up."
        ),
        loads=loads,
        **summary,
    )
    if "before" in summary:
        b, a = summary["before"], summary["after"]
        doc["speedup_compiled"] = b["compiled_median_s"] / a["compiled_median_s"]
        doc["speedup_cold"] = b["cold_median_s"] / a["cold_median_s"]
        doc["max_relative_difference_q"] = float(np.max(np.abs(q["after"] - q["before"])) / np.max(np.abs(q["before"])))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")
    for side in summary:
        s = summary[side]
        print(f"{side}: compiled {1e3 * s['compiled_median_s']:.1f} ms, cold {s['cold_median_s']:.2f} s")
    if "before" in summary:
        print(
            f"speedup compiled {doc['speedup_compiled']:.1f}x, cold {doc['speedup_cold']:.2f}x, "
            f"max rel diff {doc['max_relative_difference_q']:.1e}"
        )


if __name__ == "__main__":
    main()
