#!/usr/bin/env python3
"""The main job's posterior, cold, as a whole process (not a test).

    PYTHONPATH=$PWD python3 benchmarks/posterior_main_job.py [--chains 4 --warmup 500 --samples 1000] [--limit S]

Runs `rotorjax identify identify/acww1000.toml --quiet --json FILE` twice as whole processes
with an empty compilation cache directory (`ROTORJAX_CACHE_DIR`): once as it is, once with a
`[posterior]` table of the given sizes appended (the study file itself is not edited: a copy
with its model path made absolute). Records the wall and CPU time (the child's rusage) of each,
so the posterior's share is their difference, the posterior's own wall time, its R-hat, ESS,
divergences and gradient steps per draw, and the 1-minute load average (the machine is shared).
A run past `--limit` seconds is killed and recorded as such.

Writes benchmarks/results/posterior_main_job.json.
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

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "identify" / "acww1000.toml"


def whole_process(config, limit):
    """(wall s, CPU s, exit code or "timeout", JSON report or None, load before, load after)."""
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.json"
        env = dict(os.environ, ROTORJAX_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
        cmd = [sys.executable, "-m", "rotorjax.cli", "identify", str(config), "--quiet", "--json", str(out)]
        load0 = os.getloadavg()[0]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        try:
            code = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, timeout=limit).returncode
        except subprocess.TimeoutExpired:
            code = "timeout"
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        doc = json.loads(out.read_text()) if out.is_file() else None
        return wall, cpu, code, doc, load0, os.getloadavg()[0]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--chains", type=int, default=4)
    ap.add_argument("--warmup", type=int, default=500)
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--limit", type=float, default=1800.0, help="seconds before a run is killed")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "posterior_main_job.json"))
    a = ap.parse_args()
    text = STUDY.read_text()
    model = (STUDY.parent / "data" / "acww1000_soft.toml").resolve()
    text = text.replace('model = "data/acww1000_soft.toml"', f'model = "{model}"')
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        plain = Path(tmp) / "plain.toml"
        plain.write_text(text)
        post = Path(tmp) / "posterior.toml"
        post.write_text(
            text + f"\n[posterior]\nchains = {a.chains}\nwarmup = {a.warmup}\nsamples = {a.samples}\nseed = 0\n"
        )
        for name, cfg in (("identification", plain), ("identification_and_posterior", post)):
            wall, cpu, code, doc, l0, l1 = whole_process(cfg, a.limit)
            entry = {"wall_s": wall, "cpu_s": cpu, "exit": code, "load_before": l0, "load_after": l1}
            if doc and "posterior" in doc:
                p = doc["posterior"]
                entry["posterior"] = {
                    k: p[k] for k in ("wall_s", "rhat", "ess", "divergences", "steps_per_draw", "determined", "result")
                }
                entry["posterior"]["message"] = p["message"]
            runs[name] = entry
            print(name, json.dumps(entry)[:600], flush=True)
    doc = {
        "what": "identify/acww1000.toml cold (empty compilation cache) as whole rotorjax identify processes, "
        "without and with a [posterior] table",
        "settings": {"chains": a.chains, "warmup": a.warmup, "samples": a.samples, "limit_s": a.limit},
        "runs": runs,
        "machine": f"{os.cpu_count()} CPUs (shared), Python {sys.version.split()[0]}",
        "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
    }
    Path(a.out).write_text(json.dumps(doc, indent=1) + "\n")
    print("wrote", a.out)


if __name__ == "__main__":
    main()
