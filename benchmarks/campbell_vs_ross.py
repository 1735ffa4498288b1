"""rotorjax against ROSS 3.1.0, side by side in one run, on the ACWW trial geometry.

    python benchmarks/campbell_vs_ross.py [--elements 24 96 400] [--ross-speeds 50]

For each element count it measures
  * rotorjax: `rotorjax.campbell` over 1000 speeds 0-10000 rpm (6 branches, whirl labels and
    MAC tracking) after compilation, and the whole `rotorjax campbell` process (cold: empty
    compilation cache; warm: second run);
  * ROSS: `rotor.run_campbell(speeds, frequencies=6)` over --ross-speeds speeds (per-speed cost
    extrapolated to 1000 speeds) and its whole process, in its own Python 3.13 environment
    (benchmarks/ross/setup_ross_env.sh, ROSS 3.1.0 from PyPI);
  * critical speeds: rotorjax's jitted critical speeds AND their gradients with respect to every
    model value (one call) against ROSS `run_critical_speed`.
It prints the ratios and writes benchmarks/results/campbell_vs_ross.json. The ROSS side is
skipped (ratios null) when its environment cannot be made.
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

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def model_file(elements: int, tmp: Path) -> Path:
    from rotorjax.examples import EXAMPLES

    text = EXAMPLES["acww1000"].read_text()
    data = tomllib.loads(text)
    assert data["shaft"][0]["elements"] == 24
    path = tmp / f"acww_{elements}.toml"
    path.write_text(text.replace("elements = 24", f"elements = {elements}"))
    return path


def time_process(cmd, env=None, *, memory=False):
    """Wall time and stdout of a whole process (and, with `memory`, its peak resident set in
    MB, or None where GNU time is missing).

    The peak comes from GNU `time` (/usr/bin/time -f %M), a small process that forks the
    measured one: the kernel's maxrss of a child forked straight from this (large) benchmark
    process would include this process's pages at the fork.
    """
    gnu_time = "/usr/bin/time" if memory and os.path.exists("/usr/bin/time") else None
    full = [gnu_time, "-f", "RSS_KB %M", *list(cmd)] if gnu_time else list(cmd)
    t = time.perf_counter()
    r = subprocess.run(full, capture_output=True, text=True, env=env)
    dt = time.perf_counter() - t
    if r.returncode != 0:
        raise RuntimeError(f"{cmd}: exit {r.returncode}: {r.stderr[-2000:]}")
    if not memory:
        return dt, r.stdout
    kb = [line.split()[1] for line in r.stderr.splitlines() if line.startswith("RSS_KB ")]
    return dt, r.stdout, (float(kb[-1]) / 1024.0 if kb else None)


def rotorjax_side(elements: int, model: Path, speeds: int, cache: Path):
    import jax
    import jax.numpy as jnp

    import rotorjax as rj

    rotor = rj.load_model(str(model))
    rpm = jnp.linspace(0.0, 10000.0, speeds)
    t = time.perf_counter()
    c = rj.campbell(rotor, rpm)
    c.frequency_hz.block_until_ready()
    first = time.perf_counter() - t
    best = float("inf")
    for _ in range(10):  # best of 10: the figure is a few tens of ms, scheduler noise is ms
        t = time.perf_counter()
        c = rj.campbell(rotor, rpm)
        c.frequency_hz.block_until_ready()
        best = min(best, time.perf_counter() - t)
    full_err = None
    if c.method != "full" and elements <= 400:
        f = rj.campbell(rotor, rpm[:: max(1, speeds // 50)], reduction="full")
        r = rj.campbell(rotor, rpm[:: max(1, speeds // 50)])
        full_err = float(jnp.max(jnp.abs(r.frequency_hz - f.frequency_hz) / f.frequency_hz))

    # critical speeds and their gradients with respect to every numeric value, one jitted call
    paths = tuple(rj.value_paths(rotor))
    x0 = jnp.stack([jnp.asarray(rj.get_value(rotor, p), dtype=float) for p in paths])
    from rotorjax.eigen import critical

    @jax.jit
    def crit_and_grad(x):
        def f(v):
            r = rj.replace_values(rotor, dict(zip(paths, v)), structure=rotor.structure)
            om = critical(r, 1.0).omega
            return jnp.where(jnp.isfinite(om), om, 0.0)

        return f(x), jax.jacfwd(f)(x)

    jax.block_until_ready(crit_and_grad(x0))
    tc = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        jax.block_until_ready(crit_and_grad(x0))
        tc = min(tc, time.perf_counter() - t)

    env = dict(os.environ, ROTORJAX_CACHE_DIR=str(cache))
    cmd = [
        sys.executable,
        "-m",
        "rotorjax.cli",
        "campbell",
        str(model),
        "--rpm",
        f"0:10000:{speeds}",
        "--json",
        os.devnull,
        "--force",
    ]
    cold, _, cold_mb = time_process(cmd, env, memory=True)
    warm, _ = time_process(cmd, env)
    return dict(
        method=c.method,
        error_estimate=float(c.error_estimate),
        max_rel_error_vs_full=full_err,
        campbell_first_call_s=first,
        campbell_s=best,
        per_speed_s=best / speeds,
        critical_and_gradients_s=tc,
        n_values=len(paths),
        process_cold_s=cold,
        process_warm_s=warm,
        process_peak_mb=cold_mb,
    )


def ross_side(elements: int, speeds: int):
    try:
        r = subprocess.run(
            ["bash", str(HERE / "ross" / "setup_ross_env.sh")], capture_output=True, text=True, timeout=1800
        )
        py = r.stdout.strip().splitlines()[-1] if r.returncode == 0 and r.stdout.strip() else None
    except (OSError, subprocess.TimeoutExpired):
        py = None
    if not py or not Path(py).exists():
        return None
    cmd = [py, str(HERE / "ross" / "ross_campbell.py"), "--elements", str(elements), "--speeds", str(speeds)]
    wall, out = time_process(cmd)
    data = json.loads(out.strip().splitlines()[-1])
    data["process_s"] = wall
    data["campbell_1000_extrapolated_s"] = data["campbell_per_speed_s"] * 1000
    # the whole ROSS script for 1000 speeds: its process less the measured run, plus 1000 speeds
    data["process_1000_extrapolated_s"] = wall - data["campbell_s"] + data["campbell_1000_extrapolated_s"]
    return data


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--elements", type=int, nargs="+", default=[24, 96, 400])
    ap.add_argument("--speeds", type=int, default=1000, help="rotorjax speeds (default 1000)")
    ap.add_argument("--ross-speeds", type=int, nargs="+", default=[50, 10, 2], help="ROSS speeds per element count")
    ap.add_argument("--no-ross", action="store_true")
    ap.add_argument("--out", default=str(HERE / "results" / "campbell_vs_ross.json"))
    args = ap.parse_args()

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for i, n in enumerate(args.elements):
            model = model_file(n, tmp)
            rj = rotorjax_side(n, model, args.speeds, tmp / f"cache{n}")
            ross = None if args.no_ross else ross_side(n, args.ross_speeds[min(i, len(args.ross_speeds) - 1)])
            row = dict(elements=n, rotorjax=rj, ross=ross)
            if ross:
                row["campbell_speedup_after_compile"] = ross["campbell_1000_extrapolated_s"] / (
                    rj["campbell_s"] * 1000 / args.speeds
                )
                row["process_speedup_cold"] = ross["process_1000_extrapolated_s"] / rj["process_cold_s"]
                row["process_speedup_warm"] = ross["process_1000_extrapolated_s"] / rj["process_warm_s"]
                if ross.get("critical_speed_s"):
                    row["critical_speedup"] = ross["critical_speed_s"] / rj["critical_and_gradients_s"]
            rows.append(row)
            print(json.dumps(row), flush=True)

    import jax

    result = dict(
        machine=dict(
            platform=platform.platform(),
            cpus=os.cpu_count(),
            python=platform.python_version(),
            jax=jax.__version__,
            loadavg=os.getloadavg(),
        ),
        date=time.strftime("%Y-%m-%d %H:%M"),
        rows=rows,
    )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print()
    print(
        f"{'elements':>8} {'rotorjax 1000 speeds':>21} {'ROSS 1000 (extrap.)':>20} {'speed-up':>9} "
        f"{'process rj cold/warm':>21} {'ROSS process':>13} {'crit+grad rj':>13} {'ROSS crit':>10} {'rj peak MB':>10}"
    )
    for r in rows:
        rj, ro = r["rotorjax"], r["ross"] or {}
        print(
            f"{r['elements']:>8} {rj['campbell_s'] * 1000 / args.speeds:>19.4f} "
            f"s {ro.get('campbell_1000_extrapolated_s', float('nan')):>18.2f} "
            "s "
            f"{r.get('campbell_speedup_after_compile', float('nan')):>8.0f}x "
            f"{rj['process_cold_s']:>9.2f}/{rj['process_warm_s']:<9.2f} s "
            f"{ro.get('process_1000_extrapolated_s', float('nan')):>11.1f} "
            f"s {rj['critical_and_gradients_s'] * 1e3:>10.2f} "
            f"ms {ro.get('critical_speed_s') or float('nan'):>8.2f} s {rj['process_peak_mb'] or float('nan'):>10.0f}"
        )


if __name__ == "__main__":
    main()
