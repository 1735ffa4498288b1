#!/usr/bin/env python3
"""What to measure next on the ACWW 1000 (the main job): the test design and its check.

    python3 identify/acww1000_design.py [--verify N] [--out FILE]

Runs `rotorjax design identify/acww1000.toml --candidates identify/acww1000_candidates.toml
--verify N` in process (default N = 20) and writes identify/results/acww1000_design.json: the
design document of `--json` (the chosen measurements as [[measurement]] tables, the std of every
parameter before and after, what becomes determined), the simulation check, the command, the
machine, jax's version and the wall times. Every number about the main job's design in the
docs comes from that file.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

import rotorjax.identify as rid  # noqa: E402
from rotorjax.cli._design import to_json  # noqa: E402

STUDY = HERE / "acww1000.toml"
CANDIDATES = HERE / "acww1000_candidates.toml"
OUT = HERE / "results" / "acww1000_design.json"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--verify", type=int, default=20, help="simulated data sets (default 20)")
    ap.add_argument("--out", default=str(OUT), help=f"results file (default {OUT.relative_to(HERE.parent)})")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    study = rid.load_study(STUDY)
    d = rid.design(study, rid.load_candidates(CANDIDATES, study), quiet=True)
    t_design = time.perf_counter() - t0
    checked = rid.verify(d, args.verify, seed=0) if args.verify > 0 else None
    t_verify = time.perf_counter() - t0 - t_design
    doc = to_json(d, checked)
    doc.update(
        command="rotorjax design identify/acww1000.toml --candidates identify/acww1000_candidates.toml "
        f"--verify {args.verify}",
        date=datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d"),
        machine={"cpu": platform.machine(), "cores": os.cpu_count(), "python": platform.python_version()},
        jax=jax.__version__,
        wall_s={"design": round(t_design, 1), "verify": round(t_verify, 1)},
    )
    Path(args.out).write_text(json.dumps(doc, indent=2, default=float) + "\n")
    print(f"{d.message}; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
