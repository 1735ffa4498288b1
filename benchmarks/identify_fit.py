#!/usr/bin/env python3
"""Timing of the project's main job, the default ACWW identification (not a test).

    python benchmarks/identify_fit.py [CONFIG] [--warm]

Prints, on whatever machine runs it:

* the wall time of `python identify/fit.py CONFIG --quiet --json FILE` as a whole process
  (interpreter start, imports, tracing, compilation, fit, uncertainty, report), with the
  persistent compilation cache off (`ROTORJAX_CACHE_DIR=off`), so that it compiles;
* with `--warm`: the same process twice more sharing a fresh cache directory (what a repeated
  `rotorjax identify` costs; the CLI caches compiled programs by default);
* inside one process: `identify()` (compilation included), then the compiled fit loop alone,
  rerun on the same problem, starts, pairing and data (the time after compilation).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def whole_process(config, cache_dir):
    env = dict(os.environ, ROTORJAX_CACHE_DIR=cache_dir)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "fit.json"
        t = time.perf_counter()
        rc = subprocess.run(
            [sys.executable, str(ROOT / "identify" / "fit.py"), str(config), "--quiet", "--json", str(out)],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        ).returncode
        wall = time.perf_counter() - t
        doc = json.loads(out.read_text()) if out.exists() else {}
    return wall, rc, doc


def in_process(config):
    import jax
    import jax.numpy as jnp

    import rotorjax.identify as rid

    study = rid.load_study(config)
    t = time.perf_counter()
    res = rid.identify(study, quiet=True)
    first = time.perf_counter() - t
    prob = res.problem
    u0 = jnp.asarray(rid.starting_points(prob.parameterisation, study.starts, seed=study.seed))
    B = u0.shape[0]
    pairing = prob.data(res.pairing)["pairing"]
    batch = {
        "hz": jnp.broadcast_to(jnp.asarray(prob.measured), (B, prob.n_data)),
        "pairing": jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (B, *a.shape)), pairing),
    }
    opts = dataclasses.replace(study.options, quiet=True)
    jax.block_until_ready(rid.fit(prob.residuals_u, u0, batch, prob.n_data, options=opts))  # compiles
    t = time.perf_counter()
    r = jax.block_until_ready(rid.fit(prob.residuals_u, u0, batch, prob.n_data, options=opts))
    loop = time.perf_counter() - t
    return res, first, loop, int(max(r.iterations)), B


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?", default=str(ROOT / "identify" / "acww1000.toml"))
    ap.add_argument("--warm", action="store_true", help="also time two runs sharing a compilation cache")
    a = ap.parse_args()
    import jax

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"jax {jax.__version__}, {os.cpu_count()} CPUs, load average {load:.1f}, config {a.config}")
    wall, rc, doc = whole_process(a.config, "off")
    print(
        f"python identify/fit.py, whole process, no compilation cache: {wall:.1f} s (exit {rc}; "
        f"loss {doc.get('loss')}, {doc.get('iterations')} iterations)"
    )
    if a.warm:
        with tempfile.TemporaryDirectory() as cache:
            whole_process(a.config, cache)
            wall, rc, _ = whole_process(a.config, cache)
        print(f"python identify/fit.py, whole process, warm compilation cache: {wall:.1f} s (exit {rc})")
    _res, first, loop, iters, B = in_process(a.config)
    print(
        f"in one process: identify() {first:.1f} s with compilation; the compiled fit loop alone "
        f"{loop:.2f} s ({B} starts, {iters} iterations for the slowest start)"
    )


if __name__ == "__main__":
    main()
