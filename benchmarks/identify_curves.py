#!/usr/bin/env python3
"""Timing of a run-up-curve fit (not a test): identify/acww1000_runup.toml, six parameters
(upper kxx, kyy, lower k, damping, unbalance amount and phase) from two 271-point curves
(amplitude and phase, 1084 residual rows), from the nominal model with default settings.

    python benchmarks/identify_curves.py [--runs N]

Runs `rotorjax identify CONFIG --json FILE --quiet` as a whole fresh process with the
persistent compilation cache off (`ROTORJAX_CACHE_DIR=off`: everything compiles, i.e. cold),
and prints per run: wall time, the process's CPU time (user + system, from the child's
rusage) and the 1-minute load average before and after (the machine may be shared: CPU time
is what the run itself cost, wall time what the load let it have), the exit code and the
largest relative distance of the fitted values from the truth of identify/data/make_examples.py.
Results also go to benchmarks/results/identify_curves.json.
"""

from __future__ import annotations

import argparse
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
CONFIG = ROOT / "identify" / "acww1000_runup.toml"
TRUTH = {
    "bearing.upper.kxx": 3.0e7,
    "bearing.upper.kyy": 1.0e8,
    "bearing.lower.kxx": 5.0e7,
    "bearing.upper.cxx": 3.0e3,
    "unbalance.separator.kg_m": 0.01,
    "unbalance.separator.phase_deg": 40.0,
}


def one_run():
    env = dict(os.environ, ROTORJAX_CACHE_DIR="off", PYTHONPATH=str(ROOT))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "fit.json"
        load0 = os.getloadavg()[0]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        rc = subprocess.run(
            [sys.executable, "-m", "rotorjax.cli", "identify", str(CONFIG), "--json", str(out), "--quiet"],
            env=env,
            stdout=subprocess.DEVNULL,
            check=False,
        ).returncode
        wall = time.perf_counter() - t
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        doc = json.loads(out.read_text()) if out.exists() else {}
    vals = {p: v["value"] for p, v in doc.get("parameters", {}).items()}
    err = max(abs(vals[p] / v - 1.0) for p, v in TRUTH.items()) if vals else float("nan")
    return {
        "wall_s": wall,
        "cpu_s": cpu,
        "load_before": load0,
        "load_after": os.getloadavg()[0],
        "exit": rc,
        "converged": doc.get("converged"),
        "loss": doc.get("loss"),
        "max_rel_from_truth": err,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1)
    args = ap.parse_args()
    runs = []
    for k in range(args.runs):
        r = one_run()
        runs.append(r)
        print(
            f"run {k + 1}: wall {r['wall_s']:.1f} s, cpu {r['cpu_s']:.1f} s, load {r['load_before']:.1f} -> "
            f"{r['load_after']:.1f} (on {os.cpu_count()} cores), exit {r['exit']}, converged {r['converged']}, "
            f"loss {r['loss']:.6g}, max |fit/truth - 1| {r['max_rel_from_truth']:.2e} (noisy data)"
        )
    out = ROOT / "benchmarks" / "results" / "identify_curves.json"
    out.write_text(json.dumps({"config": str(CONFIG.relative_to(ROOT)), "runs": runs}, indent=2) + "\n")
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
