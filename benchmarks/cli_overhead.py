"""Marginal cost per speed of `rotorjax campbell`: the whole process against the compiled call.

For two grid sizes (default 10,000 and 100,000 speeds, 0-10000 rpm, ACWW model, 6 branches) it
times, in the same run and interleaved:

* the whole process `python -m rotorjax.cli campbell acww1000 --rpm 0:10000:S --json FILE`
  (interpreter start to exit, compilation cache warm: a throwaway run of each size first);
* the in-process call `rotorjax.campbell(rotor, rpm)` after compilation;
* the CLI's own work on that result in-process: building the JSON document and writing it
  (`rotorjax.cli._core.campbell_document` and `write_json`), when this checkout has them.

Marginal cost per speed = (t(S2) - t(S1)) / (S2 - S1): fixed costs (start-up, model loading,
compilation or cache loading) cancel. The CLI's own share is the process marginal cost minus
the in-process one, as a fraction of the in-process one. Times are the best of `--repeat`
runs; the machine's load average is recorded before and after.

    PYTHONPATH=$PWD python benchmarks/cli_overhead.py [--sizes 10000 100000] [--repeat 5] [--baseline DIR]

With `--baseline DIR` the whole process of another checkout is timed in the same loop (the
change's before/after under the same load).

Writes `benchmarks/results/cli_overhead.json`.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# BLAS single-threaded, as the ROSS side and the `rotorjax` command: on 2 shared cores
# OpenBLAS threads slow the small solves of these models by 10-100x (set before numpy loads)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def process_time(size: int, out: Path, env: dict, root: Path = ROOT) -> float:
    cmd = [sys.executable, "-m", "rotorjax.cli", "campbell", "acww1000", "--rpm", f"0:10000:{size}"]
    cmd += ["--json", str(out), "--force"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=root)
    elapsed = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return elapsed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs=2, default=[10_000, 100_000])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "cli_overhead.json"))
    ap.add_argument(
        "--baseline",
        metavar="DIR",
        help="another checkout (e.g. `git archive f2568bb | tar -x -C DIR`) whose whole process is timed "
        "in the same interleaved loop, against the same in-process cost",
    )
    args = ap.parse_args()

    import jax

    import rotorjax as rj

    rotor = rj.examples.acww1000()
    sizes = args.sizes
    grids = {s: np.linspace(0.0, 10000.0, s) for s in sizes}
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, ROTORJAX_CACHE_DIR=str(Path(tmp) / "cache"))
        env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
        out = Path(tmp) / "c.json"
        base = Path(args.baseline).resolve() if args.baseline else None
        if base is not None:
            base_env = dict(env, ROTORJAX_CACHE_DIR=str(Path(tmp) / "base-cache"))
            base_env["PYTHONPATH"] = str(base) + os.pathsep + os.environ.get("PYTHONPATH", "")
        for s in sizes:  # warm the compilation cache and the in-process compilation
            process_time(s, out, env)
            if base is not None:
                process_time(s, out, base_env, base)
            jax.block_until_ready(rj.campbell(rotor, grids[s]).frequency_hz)
        try:
            from rotorjax.cli._core import campbell_document
            from rotorjax.cli._io import write_json
        except ImportError:  # an older checkout (a baseline run)
            campbell_document = None
        proc = {s: [] for s in sizes}
        inproc = {s: [] for s in sizes}
        own = {s: [] for s in sizes}
        base_proc = {s: [] for s in sizes}
        for _ in range(args.repeat):  # interleaved, so a change of load hits both alike
            for s in sizes:
                proc[s].append(process_time(s, out, env))
                if base is not None:
                    base_proc[s].append(process_time(s, out, base_env, base))
                t0 = time.perf_counter()
                c = rj.campbell(rotor, grids[s])
                jax.block_until_ready(c.frequency_hz)
                inproc[s].append(time.perf_counter() - t0)
                if campbell_document is not None:
                    t0 = time.perf_counter()
                    write_json(campbell_document(c), str(Path(tmp) / "own.json"))
                    own[s].append(time.perf_counter() - t0)
        json_bytes = out.stat().st_size
    load_after = os.getloadavg()

    s1, s2 = sizes
    best_p = {s: min(v) for s, v in proc.items()}
    best_i = {s: min(v) for s, v in inproc.items()}
    marginal_p = (best_p[s2] - best_p[s1]) / (s2 - s1)
    marginal_i = (best_i[s2] - best_i[s1]) / (s2 - s1)
    result = {
        "what": "rotorjax campbell acww1000 --rpm 0:10000:S --json FILE (6 branches), whole process vs in-process",
        "sizes": sizes,
        "repeat": args.repeat,
        "process_s": {str(s): v for s, v in proc.items()},
        "in_process_s": {str(s): v for s, v in inproc.items()},
        "process_best_s": {str(s): v for s, v in best_p.items()},
        "in_process_best_s": {str(s): v for s, v in best_i.items()},
        "process_marginal_us_per_speed": marginal_p * 1e6,
        "in_process_marginal_us_per_speed": marginal_i * 1e6,
        "cli_share_of_solver": (marginal_p - marginal_i) / marginal_i,
        "own_work_s": {str(s): v for s, v in own.items()},
        "baseline": str(base) if base is not None else None,
        "baseline_process_s": {str(s): v for s, v in base_proc.items()},
        "baseline_process_marginal_us_per_speed": (
            (min(base_proc[s2]) - min(base_proc[s1])) / (s2 - s1) * 1e6 if base_proc[s1] else None
        ),
        "baseline_cli_share_of_solver": (
            ((min(base_proc[s2]) - min(base_proc[s1])) / (s2 - s1) - marginal_i) / marginal_i if base_proc[s1] else None
        ),
        "own_work_marginal_us_per_speed": ((min(own[s2]) - min(own[s1])) / (s2 - s1) * 1e6 if own[s1] else None),
        "own_work_share_of_solver": ((min(own[s2]) - min(own[s1])) / (s2 - s1) / marginal_i if own[s1] else None),
        "json_bytes_at_largest": json_bytes,
        "method": c.method,
        "load_average_before": load_before,
        "load_average_after": load_after,
        "machine": f"{platform.system()} {platform.machine()}, {os.cpu_count()} CPUs",
        "python": platform.python_version(),
        "jax": jax.__version__,
        "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
    }
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(
        f"marginal per speed: process {result['process_marginal_us_per_speed']:.2f} us, "
        f"in-process {result['in_process_marginal_us_per_speed']:.2f} us, "
        f"CLI share {100 * result['cli_share_of_solver']:+.1f} %, "
        f"CLI's own work in-process {result['own_work_marginal_us_per_speed'] or float('nan'):.2f} us "
        f"(load {load_before[0]:.2f} -> {load_after[0]:.2f})"
    )
    if base is not None:
        print(
            f"baseline {base}: process {result['baseline_process_marginal_us_per_speed']:.2f} us, "
            f"CLI share {100 * result['baseline_cli_share_of_solver']:+.1f} %"
        )


if __name__ == "__main__":
    main()
