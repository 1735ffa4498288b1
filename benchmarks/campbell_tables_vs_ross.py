"""Campbell diagram of the ACWW model with a speed-dependent bearing table: rotorjax against
ROSS 3.1.0's run_campbell on the same model, in one run.

    python benchmarks/campbell_tables_vs_ross.py [--speeds 1000] [--ross-speeds 20] [--ross-repeat 3]

The model is the ACWW 1000 rotor (24 Rayleigh elements) whose upper bearing carries the
speed table of the model format's documentation (0-3000 rpm, kxx = kyy, cross-coupled
kxy = -kyx, damping cxx = cyy; pchip), lower bearing 1e8 N/m. rotorjax: `rotorjax.campbell`
over --speeds speeds 0-3000 rpm (6 branches, MAC tracking, per-speed matrices), best of 5
after compilation, and its largest deviation from the full model on every 20th speed. ROSS:
`run_campbell(speeds, frequencies=6)` over --ross-speeds speeds, best of --ross-repeat,
extrapolated per speed to --speeds (benchmarks/ross/ross_campbell_tables.py in the ROSS
environment, /work/ross-venv or $ROSS_PY). The machine may be shared: os.getloadavg() is
recorded before and after each side. Writes benchmarks/results/campbell_tables_vs_ross.json.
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
import tomllib
from pathlib import Path

# BLAS single-threaded, as the ROSS side and the `rotorjax` command: on 2 shared cores
# OpenBLAS threads slow the small solves of these models by 10-100x (set before numpy loads)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


HERE = Path(__file__).resolve().parent

TABLE = dict(
    rpm=[0.0, 750.0, 1500.0, 2250.0, 3000.0],
    kxx=[2.0e7, 2.6e7, 3.4e7, 4.0e7, 4.4e7],
    kyy=[2.0e7, 2.6e7, 3.4e7, 4.0e7, 4.4e7],
    kxy=[0.0, 2.0e6, 5.0e6, 8.0e6, 1.0e7],
    kyx=[0.0, -2.0e6, -5.0e6, -8.0e6, -1.0e7],
    cxx=[2.0e4, 1.8e4, 1.5e4, 1.3e4, 1.2e4],
    cyy=[2.0e4, 1.8e4, 1.5e4, 1.3e4, 1.2e4],
)


def model_dict():
    from rotorjax.examples import EXAMPLES

    data = tomllib.loads(EXAMPLES["acww1000"].read_text())
    data["bearing"][0] = dict(name="upper", at=0.15, **TABLE)
    data.setdefault("housing", [])
    return data


def rotorjax_side(data, speeds):
    import jax.numpy as jnp
    import numpy as np

    import rotorjax as rj

    rotor = rj.rotor_from_dict(data)
    rpm = jnp.linspace(0.0, 3000.0, speeds)
    load = [os.getloadavg()]
    t = time.perf_counter()
    c = rj.campbell(rotor, rpm)
    c.frequency_hz.block_until_ready()
    first = time.perf_counter() - t
    times = []
    for _ in range(5):
        t = time.perf_counter()
        c = rj.campbell(rotor, rpm)
        c.frequency_hz.block_until_ready()
        times.append(time.perf_counter() - t)
    load.append(os.getloadavg())
    sub = rpm[:: max(1, speeds // 50)]
    full = rj.campbell(rotor, sub, reduction="full")
    red = rj.campbell(rotor, sub)
    err = float(np.max(np.abs(np.asarray(red.frequency_hz - full.frequency_hz)) / np.asarray(full.frequency_hz)))
    return dict(
        solver=c.solver,
        method=c.method,
        error_estimate=float(c.error_estimate),
        max_rel_error_vs_full=err,
        first_call_s=first,
        campbell_s=times,
        campbell_best_s=min(times),
        per_speed_s=min(times) / speeds,
        loadavg=load,
        last_speed_hz=[float(v) for v in np.asarray(c.frequency_hz[-1])],
    )


def ross_side(data, speeds, repeat):
    py = os.environ.get("ROSS_PY", "/work/ross-venv/bin/python")
    if not Path(py).exists():
        return None
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as fh:
        json.dump(data, fh)
    cmd = [
        py,
        str(HERE / "ross" / "ross_campbell_tables.py"),
        fh.name,
        "--speeds",
        str(speeds),
        "--repeat",
        str(repeat),
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=HERE / "ross")
    os.unlink(fh.name)
    if r.returncode != 0:
        raise RuntimeError(f"ROSS side failed: {r.stderr[-2000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main():
    import jax

    jax.config.update("jax_enable_x64", True)  # the benchmark's own process: float64 in its own jit too
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--speeds", type=int, default=1000)
    ap.add_argument("--ross-speeds", type=int, default=10)
    ap.add_argument("--ross-repeat", type=int, default=2)
    ap.add_argument("--out", default=str(HERE / "results" / "campbell_tables_vs_ross.json"))
    args = ap.parse_args()
    data = model_dict()
    rj_side = rotorjax_side(data, args.speeds)
    ross = ross_side(data, args.ross_speeds, args.ross_repeat)
    row = dict(model="acww1000 with the upper-bearing speed table", speeds=args.speeds, rotorjax=rj_side, ross=ross)
    if ross:
        row["ross_extrapolated_s"] = ross["campbell_per_speed_s"] * args.speeds
        row["speedup"] = row["ross_extrapolated_s"] / rj_side["campbell_best_s"]
    import jax

    result = dict(
        machine=dict(
            platform=platform.platform(), cpus=os.cpu_count(), python=platform.python_version(), jax=jax.__version__
        ),
        date=time.strftime("%Y-%m-%d %H:%M"),
        table=TABLE,
        **row,
    )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(
        f"rotorjax {args.speeds} speeds: {rj_side['campbell_best_s'] * 1e3:.1f} ms ({rj_side['method']}, "
        f"{rj_side['solver']}, estimate {rj_side['error_estimate']:.2g}, "
        f"vs full {rj_side['max_rel_error_vs_full']:.2g})"
    )
    if ross:
        print(
            f"ROSS {args.ross_speeds} speeds best of {args.ross_repeat}: {ross['campbell_best_s']:.2f} s -> "
            f"{row['ross_extrapolated_s']:.1f} s for {args.speeds}; speed-up {row['speedup']:.0f}x"
        )
    print(f"load average: rotorjax {rj_side['loadavg']}, ROSS {ross and ross['loadavg']}")


if __name__ == "__main__":
    sys.exit(main())
