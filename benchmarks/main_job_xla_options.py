#!/usr/bin/env python3
"""The main job cold, with the XLA options of two checkouts (issue 19: "within 1.3x of today").

    python benchmarks/main_job_xla_options.py --before DIR [--rounds N] [--out FILE]

DIR is a checkout of the code before the change (e.g. `git worktree add --detach /tmp/before
cfd1d9b`, whose options were LLVM level 1 with XLA:CPU's classic emitters). Runs, one after the
other in one process so that they share the machine's load, each as a whole cold process
(`python identify/fit.py --quiet`, compilation cache off):

* before, its own defaults (on a CPU with AVX-512 this is the SIGSEGV the issue reports);
* before, with ``XLA_FLAGS=--xla_cpu_max_isa=AVX2`` added (the only way its options run there);
* after (this checkout), its defaults (LLVM level 1 alone);
* after, ``ROTORJAX_XLA_OPTIONS=off`` (XLA's own defaults).

Records wall and CPU time (user + system of the child), exit code or signal, and the 1-minute
load average before each run; writes benchmarks/results/main_job_xla_options.json. With
``--rounds N`` the four runs are repeated N times, the order reversed every other round (so
that neither checkout always runs first), and the ratios are of the medians.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def run(checkout: Path, extra_env: dict, label: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "ROTORJAX_XLA_OPTIONS")}
    env.update(ROTORJAX_CACHE_DIR="off", PYTHONPATH=str(checkout), MPLBACKEND="Agg", **extra_env)
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    p = subprocess.run(
        [sys.executable, str(checkout / "identify" / "fit.py"), "--quiet"],
        capture_output=True,
        text=True,
        env=env,
        cwd=checkout,
        timeout=600,
    )
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    rc = p.returncode
    out = {
        "label": label,
        "checkout": str(checkout),
        "env": extra_env,
        "exit": rc if rc >= 0 else signal.Signals(-rc).name,
        "wall_s": round(wall, 2),
        "cpu_s": round(cpu, 2),
        "load_1min_before": round(load, 2),
    }
    print(json.dumps(out))
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, type=Path)
    ap.add_argument("--rounds", type=int, default=1, help="repeat the four runs N times (default 1)")
    ap.add_argument("--out", type=Path, default=HERE / "benchmarks" / "results" / "main_job_xla_options.json")
    args = ap.parse_args(argv)
    before = args.before.resolve()
    avx512 = "avx512f" in Path("/proc/cpuinfo").read_text().split() if Path("/proc/cpuinfo").exists() else None
    plan = [
        (before, {}, "before, its defaults"),
        (before, {"XLA_FLAGS": "--xla_cpu_max_isa=AVX2"}, "before, AVX2 code path"),
        (HERE, {}, "after, its defaults"),
        (HERE, {"ROTORJAX_XLA_OPTIONS": "off"}, "after, XLA's defaults"),
    ]
    runs = []
    for k in range(args.rounds):
        for checkout, env, label in plan if k % 2 == 0 else plan[::-1]:
            runs.append(dict(run(checkout, env, label), round=k + 1))
    doc = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(), "avx512f": avx512},
        "rounds": args.rounds,
        "runs": runs,
    }

    def median(label, key):
        xs = sorted(r[key] for r in runs if r["label"] == label and r["exit"] == 0)
        return None if not xs else (xs[(len(xs) - 1) // 2] + xs[len(xs) // 2]) / 2

    ref_wall, ref_cpu = median("before, AVX2 code path", "wall_s"), median("before, AVX2 code path", "cpu_s")
    if ref_wall:
        for label, key in (("after, its defaults", "after_over_before"), ("after, XLA's defaults", "off_over_before")):
            wall, cpu = median(label, "wall_s"), median(label, "cpu_s")
            if wall:
                doc[key + "_wall"] = round(wall / ref_wall, 3)
                doc[key + "_cpu"] = round(cpu / ref_cpu, 3)
    args.out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
