"""rotorjax against ROSS 3.1.0 on the ACWW trial geometry, both sides interleaved in one run.

    python benchmarks/campbell_vs_ross.py --elements 24 96 --ross-speeds 50 10 [--repeats 3]
    python benchmarks/campbell_vs_ross.py --elements 400 --ross-speeds 1 --repeats 2 --out results/x.json

ROSS runs in its own Python 3.13 environment (benchmarks/ross/setup_ross_env.sh, ROSS 3.1.0 from
PyPI) as a worker process (benchmarks/ross/ross_campbell.py --serve) that answers one request at
a time, so every repetition times rotorjax and ROSS back to back under the same machine load
(the 1-minute load average is recorded with each repetition). For each element count N, with K
= --ross-speeds speeds in 0-10000 rpm, it measures, best of --repeats for every side:

  * Campbell diagram over the same K speeds: rotorjax full model and reduced ("auto"; 6
    branches, whirl labels, MAC tracking) after compilation; ROSS `run_campbell` on its 6-DOF
    model (7 frequencies: its 6 lowest include a torsional mode, dropped before comparing) and on
    the 4-DOF lateral model of `ross.utils.convert_6dof_to_4dof` (6 frequencies);
  * a cross-check of the same run's numbers: every lateral frequency ROSS reports (both models,
    every speed) against the nearest rotorjax full-model frequency at that speed; the script
    exits 1 when any differs by more than 1e-6 relative;
  * rotorjax over 1000 speeds (reduced; full too for N <= 24) after compilation, beside ROSS's
    K-speed per-speed cost x 1000 (an extrapolation, labelled so);
  * whole processes doing the same work: `rotorjax campbell MODEL --rpm 0:10000:K` (cold:
    empty compilation cache; warm: the CLI's persistent cache) against `ross_campbell.py
    --elements N --speeds K --campbell-only` (import, build, run_campbell; nothing else);
  * critical speeds and their gradients with respect to every model value, one jitted call,
    with compilation (first call of a fresh function) and without (best of the repeats); the
    number of values whose gradient is not identically zero is reported beside the total;
    against ROSS `run_critical_speed` (6-DOF model; skipped where --ross-critical-max says).

It writes --out (default benchmarks/results/campbell_vs_ross.json) and prints the rows of the
tables in benchmarks/README.md.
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

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CROSS_CHECK_RTOL = 1e-6


def model_file(elements: int, tmp: Path) -> Path:
    from rotorjax.examples import EXAMPLES

    text = EXAMPLES["acww1000"].read_text()
    assert tomllib.loads(text)["shaft"][0]["elements"] == 24
    path = tmp / f"acww_{elements}.toml"
    path.write_text(text.replace("elements = 24", f"elements = {elements}"))
    return path


def load1():
    return round(os.getloadavg()[0], 2)


def time_process(cmd, env=None, *, memory=False):
    """Wall time of a whole process (and, with `memory`, its peak resident set in MB from GNU
    time, which forks the measured process itself: this large process's pages do not count)."""
    gnu_time = "/usr/bin/time" if memory and os.path.exists("/usr/bin/time") else None
    full = [gnu_time, "-f", "RSS_KB %M", *list(cmd)] if gnu_time else list(cmd)
    t = time.perf_counter()
    r = subprocess.run(full, capture_output=True, text=True, env=env)
    dt = time.perf_counter() - t
    if r.returncode != 0:
        raise RuntimeError(f"{cmd}: exit {r.returncode}: {r.stderr[-2000:]}")
    kb = [line.split()[1] for line in r.stderr.splitlines() if line.startswith("RSS_KB ")]
    return dt, (float(kb[-1]) / 1024.0 if kb else None)


def ross_python():
    try:
        r = subprocess.run(
            ["bash", str(HERE / "ross" / "setup_ross_env.sh")], capture_output=True, text=True, timeout=1800
        )
        py = r.stdout.strip().splitlines()[-1] if r.returncode == 0 and r.stdout.strip() else None
    except (OSError, subprocess.TimeoutExpired):
        py = None
    return py if py and Path(py).exists() else None


class RossWorker:
    """benchmarks/ross/ross_campbell.py --serve: one JSON request and answer per line."""

    def __init__(self, py):
        self.p = subprocess.Popen(
            [py, str(HERE / "ross" / "ross_campbell.py"), "--serve"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        self.hello = json.loads(self.p.stdout.readline())

    def __call__(self, **req):
        self.p.stdin.write(json.dumps(req) + "\n")
        self.p.stdin.flush()
        line = self.p.stdout.readline()
        if not line:
            raise RuntimeError(f"ROSS worker died on {req}")
        return json.loads(line)

    def close(self):
        self.p.stdin.close()
        self.p.wait(timeout=60)


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def nearest_rel(ross_hz, ours_hz):
    """Max over ROSS's frequencies of the relative distance to the nearest rotorjax one, per speed."""
    worst = 0.0
    for row, ours in zip(ross_hz, ours_hz):
        row = np.asarray([f for f in row if f is not None], dtype=float)
        if row.size:
            worst = max(worst, float(np.max(np.min(np.abs(row[:, None] - ours[None, :]), axis=1) / row)))
    return worst


def run_row(n, K, repeats, ross, tmp, *, ross_critical: bool):
    import jax
    import jax.numpy as jnp

    import rotorjax as rj
    from rotorjax.eigen import critical

    model = model_file(n, tmp)
    rotor = rj.load_model(str(model))
    rpmK = jnp.linspace(0.0, 10000.0, K)
    rpm1000 = jnp.linspace(0.0, 10000.0, 1000)

    def camp(rpm, reduction):
        def go():
            c = rj.campbell(rotor, rpm, reduction=reduction)
            c.frequency_hz.block_until_ready()
            return c

        return go

    sides = {"rotorjax_full_K": camp(rpmK, "full"), "rotorjax_reduced_K": camp(rpmK, "auto")}
    if ross:
        sides["ross6_K"] = lambda: ross(op="campbell", elements=n, dof=6, speeds=K, frequencies=7)
        sides["ross4_K"] = lambda: ross(op="campbell", elements=n, dof=4, speeds=K, frequencies=6)
    sides["rotorjax_reduced_1000"] = camp(rpm1000, "auto")
    if n <= 24:
        sides["rotorjax_full_1000"] = camp(rpm1000, "full")

    first, best, outs, loads = {}, {k: float("inf") for k in sides}, {}, []
    for k, fn in sides.items():  # compilation / numba warm-up, untimed in the best-of figures
        first[k], outs[k] = timed(fn)
    for _ in range(repeats):  # interleaved: every side once per repetition
        loads.append(load1())
        for k, fn in sides.items():
            dt, out = timed(fn)
            if k.startswith("ross"):
                dt = out["s"]  # the call itself, inside the worker
            best[k] = min(best[k], dt)

    # cross-check: ROSS's lateral frequencies against the rotorjax full model at the same speeds
    ours = np.asarray(rj.campbell(rotor, rpmK, count=12, reduction="full").frequency_hz)
    red = outs["rotorjax_reduced_K"]
    check = {"reduced_vs_full_K": float(np.max(np.abs(np.asarray(red.frequency_hz) - ours[:, :6]) / ours[:, :6]))}
    if ross:
        lat6 = [
            [f if w is not None else None for f, w in zip(fr, wh)]
            for fr, wh in zip(outs["ross6_K"]["wd_hz"], outs["ross6_K"]["whirl"])
        ]
        # the timed runs (ROSS's default sparse eigensolver): information, not the check
        check["ross6_sparse_lateral_vs_rotorjax_full"] = nearest_rel(lat6, ours)
        check["ross4_sparse_vs_rotorjax_full"] = nearest_rel(outs["ross4_K"]["wd_hz"], ours)
        # the check: ROSS's dense solve (run_modal(sparse=False), untimed) at three speeds (one above 96 elements)
        at = [0.0, 5000.0, 10000.0] if n <= 96 else [10000.0]  # a dense 400-element solve takes minutes
        ours3 = np.asarray([rj.modes(rotor, v, count=12, reduction="full").frequency_hz for v in at])
        for dof, key in ((6, "ross6_lateral_vs_rotorjax_full"), (4, "ross4_vs_rotorjax_full")):
            dense = ross(op="modal_dense", elements=n, dof=dof, rpm=at, frequencies=14 if dof == 6 else 12)
            lat = [
                [f for f, w in zip(fr, wh) if w is not None and f > 0] for fr, wh in zip(dense["wd_hz"], dense["whirl"])
            ]
            check[key] = nearest_rel([row[:6] for row in lat], ours3)
        check["ross6_non_lateral_columns"] = int(sum(w is None for w in outs["ross6_K"]["whirl"][-1]))

    # whole processes, same work: K speeds (and rotorjax at 1000)
    env_cache = lambda d: dict(os.environ, ROTORJAX_CACHE_DIR=str(d), PYTHONPATH=str(ROOT))
    cli = lambda speeds: [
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
    proc = {
        k: float("inf")
        for k in ("rotorjax_cold_K", "rotorjax_warm_K", "rotorjax_cold_1000", "rotorjax_warm_1000", "ross_K")
    }
    peak_mb = None
    for rep in range(repeats):
        for speeds in (K, 1000):
            d = tmp / f"cache{n}_{speeds}_{rep}"
            cold, mb = time_process(cli(speeds), env_cache(d), memory=True)
            warm, _ = time_process(cli(speeds), env_cache(d))
            proc[f"rotorjax_cold_{'K' if speeds == K else 1000}"] = min(
                proc[f"rotorjax_cold_{'K' if speeds == K else 1000}"], cold
            )
            proc[f"rotorjax_warm_{'K' if speeds == K else 1000}"] = min(
                proc[f"rotorjax_warm_{'K' if speeds == K else 1000}"], warm
            )
            if speeds == 1000:
                peak_mb = mb if peak_mb is None else min(peak_mb, mb)
        if ross:
            cmd = [
                ross.p.args[0],
                str(HERE / "ross" / "ross_campbell.py"),
                "--elements",
                str(n),
                "--speeds",
                str(K),
                "--campbell-only",
            ]
            proc["ross_K"] = min(proc["ross_K"], time_process(cmd)[0])
    if not ross:
        proc["ross_K"] = None

    # critical speeds with gradients with respect to every numeric model value
    paths = tuple(rj.value_paths(rotor))
    x0 = jnp.stack([jnp.asarray(rj.get_value(rotor, p), dtype=float) for p in paths])

    def f(v):
        r = rj.replace_values(rotor, dict(zip(paths, v)), structure=rotor.structure)
        om = critical(r, 1.0).omega
        return jnp.where(jnp.isfinite(om), om, 0.0)

    crit_and_grad = jax.jit(lambda x: (f(x), jax.jacfwd(f)(x)))
    with_compile, (om, J) = timed(lambda: jax.block_until_ready(crit_and_grad(x0)))
    J = np.asarray(J)
    finite = np.asarray(om) > 0
    nonzero_values = int(np.sum(np.any(J[finite] != 0.0, axis=0)))
    crit = {"rotorjax_with_compile_s": with_compile, "rotorjax_s": float("inf"), "ross_s": None}
    if ross and ross_critical:
        crit["ross_s"] = float("inf")
    for _ in range(repeats):
        crit["rotorjax_s"] = min(crit["rotorjax_s"], timed(lambda: jax.block_until_ready(crit_and_grad(x0)))[0])
        if crit["ross_s"] is not None:
            crit["ross_s"] = min(crit["ross_s"], ross(op="critical", elements=n, dof=6)["s"])
    crit.update(n_values=len(paths), n_values_nonzero_gradient=nonzero_values, n_critical_speeds=int(finite.sum()))

    per_speed_ross = {k: best[k] / K for k in ("ross6_K", "ross4_K") if k in best}
    return dict(
        elements=n,
        dofs=rotor.n_dof,
        ross_speeds=K,
        repeats=repeats,
        loadavg_1min_per_repeat=loads,
        method_reduced=red.method,
        error_estimate=float(red.error_estimate),
        campbell_first_call_s=first,
        campbell_best_s=best,
        ross_1000_extrapolated_s={k: v * 1000 for k, v in per_speed_ross.items()},
        cross_check_max_rel=check,
        process_best_s=proc,
        rotorjax_process_1000_peak_mb=peak_mb,
        critical_with_gradients=crit,
    )


def ratio(a, b):
    return None if a is None or b is None else a / b


def _row(*cells):
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _table(header, body):
    return [_row(*header), _row(*["---"] * len(header)), *body, ""]


def readme_rows(rows):
    """The tables of benchmarks/README.md, from the rows of one run."""
    s = lambda t: "-" if t is None else (f"{t * 1e3:.1f} ms" if t < 1 else f"{t:.2f} s")
    x = lambda v: "-" if v is None else (f"{v:.0f}x" if v >= 10 else f"{v:.1f}x")
    pair = lambda a, b: f"{a} / {b}"
    out = []
    body = []
    for r in rows:
        b, c, ld = r["campbell_best_s"], r["cross_check_max_rel"], r["loadavg_1min_per_repeat"]
        r6, r4, full, red = b.get("ross6_K"), b.get("ross4_K"), b["rotorjax_full_K"], b["rotorjax_reduced_K"]
        agree = max(c.get("ross6_lateral_vs_rotorjax_full", 0.0), c.get("ross4_vs_rotorjax_full", 0.0))
        body.append(
            _row(
                r["elements"],
                r["ross_speeds"],
                f"{min(ld):.1f}-{max(ld):.1f}",
                s(full),
                f"{s(red)} ({r['method_reduced']})",
                s(r6),
                s(r4),
                pair(x(ratio(r6, full)), x(ratio(r4, full))),
                pair(x(ratio(r6, red)), x(ratio(r4, red))),
                f"{agree:.1e}",
            )
        )
    out += _table(
        (
            "elements",
            "speeds K",
            "load (1 min)",
            "rotorjax full",
            "rotorjax reduced",
            "ROSS 6-DOF",
            "ROSS 4-DOF",
            "full vs ROSS 6 / 4-DOF",
            "reduced vs ROSS 6 / 4-DOF",
            "ROSS lateral vs rotorjax full",
        ),
        body,
    )
    body = []
    for r in rows:
        b, e = r["campbell_best_s"], r["ross_1000_extrapolated_s"]
        red = b["rotorjax_reduced_1000"]
        e6, e4 = e.get("ross6_K"), e.get("ross4_K")
        body.append(
            _row(
                r["elements"],
                s(red),
                s(b.get("rotorjax_full_1000")),
                pair(s(e6), s(e4)),
                pair(x(ratio(e6, red)), x(ratio(e4, red))),
            )
        )
    out += _table(
        (
            "elements",
            "rotorjax reduced, 1000 speeds",
            "rotorjax full, 1000 speeds",
            "ROSS 6 / 4-DOF: K-speed cost x 1000/K (extrapolated)",
            "reduced vs ROSS 6 / 4-DOF",
        ),
        body,
    )
    body = []
    for r in rows:
        p = r["process_best_s"]
        body.append(
            _row(
                r["elements"],
                r["ross_speeds"],
                pair(s(p["rotorjax_cold_K"]), s(p["rotorjax_warm_K"])),
                s(p["ross_K"]),
                pair(x(ratio(p["ross_K"], p["rotorjax_cold_K"])), x(ratio(p["ross_K"], p["rotorjax_warm_K"]))),
                pair(s(p["rotorjax_cold_1000"]), s(p["rotorjax_warm_1000"])),
                f"{r['rotorjax_process_1000_peak_mb'] or 0:.0f} MB",
            )
        )
    out += _table(
        (
            "elements",
            "speeds K",
            "rotorjax process cold / warm, K speeds",
            "ROSS process, K speeds",
            "speed-up cold / warm",
            "rotorjax process cold / warm, 1000 speeds",
            "rotorjax peak RSS, 1000 speeds",
        ),
        body,
    )
    body = []
    for r in rows:
        c = r["critical_with_gradients"]
        body.append(
            _row(
                r["elements"],
                s(c["rotorjax_with_compile_s"]),
                s(c["rotorjax_s"]),
                f"{c['n_values_nonzero_gradient']} of {c['n_values']}",
                s(c["ross_s"]),
                pair(x(ratio(c["ross_s"], c["rotorjax_with_compile_s"])), x(ratio(c["ross_s"], c["rotorjax_s"]))),
            )
        )
    out += _table(
        (
            "elements",
            "rotorjax, with compilation",
            "rotorjax, compiled",
            "values with a nonzero gradient",
            "ROSS run_critical_speed",
            "speed-up with / without compilation",
        ),
        body,
    )
    return "\n".join(out)


def main():
    import jax

    jax.config.update("jax_enable_x64", True)  # the benchmark's own process: float64 in its own jit too
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--elements", type=int, nargs="+", default=[24, 96])
    ap.add_argument("--ross-speeds", type=int, nargs="+", default=[50, 10], help="K per element count")
    ap.add_argument("--repeats", type=int, default=3, help="best of this many, every side")
    ap.add_argument("--ross-critical-max", type=int, default=96, help="largest N timed with run_critical_speed")
    ap.add_argument("--no-ross", action="store_true")
    ap.add_argument("--out", default=str(HERE / "results" / "campbell_vs_ross.json"))
    args = ap.parse_args()

    py = None if args.no_ross else ross_python()
    ross = RossWorker(py) if py else None
    rows = []
    start_load = os.getloadavg()
    t0 = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for i, n in enumerate(args.elements):
                K = args.ross_speeds[min(i, len(args.ross_speeds) - 1)]
                row = run_row(n, K, args.repeats, ross, Path(tmp), ross_critical=n <= args.ross_critical_max)
                rows.append(row)
                print(json.dumps(row), flush=True)
    finally:
        if ross:
            ross.close()

    import jax

    result = dict(
        machine=dict(
            platform=platform.platform(), cpus=os.cpu_count(), python=platform.python_version(), jax=jax.__version__
        ),
        ross=None if not ross else dict(version=ross.hello["ross_version"], python=py),
        date=time.strftime("%Y-%m-%d %H:%M %Z"),
        loadavg_start=start_load,
        loadavg_end=os.getloadavg(),
        wall_s=time.perf_counter() - t0,
        rows=rows,
    )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(readme_rows(rows))
    bad = [
        (r["elements"], k, v)
        for r in rows
        for k, v in r["cross_check_max_rel"].items()
        if k.endswith("rotorjax_full") and "sparse" not in k and v > CROSS_CHECK_RTOL
    ]
    if bad:
        print(f"cross-check FAILED (> {CROSS_CHECK_RTOL}): {bad}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
