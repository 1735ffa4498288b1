#!/usr/bin/env python3
"""Fit the ACWW 1000 model to the measured run-up resonances (the project's main job).

    python identify/fit.py [CONFIG] [--json FILE] [--plot DIR] [--quiet] [--force]

CONFIG defaults to identify/acww1000.toml next to this script. Same as
`rotorjax identify CONFIG ...`; exit code 0 converged, 1 not converged, 2 bad input.
"""

import os
import sys
from pathlib import Path

# like the `rotorjax` command (see rotorjax/__init__.py): the persistent compilation cache makes
# XLA log a spurious error per cached program (jax-ml/jax#38445); set before jax is imported
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
# single-threaded LAPACK for the small matrices of these models (see rotorjax/__init__.py)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

try:
    from rotorjax.cli import main
except ImportError:  # not installed: use the checkout this script lives in
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from rotorjax.cli import main

if __name__ == "__main__":
    args = sys.argv[1:]
    if not args or args[0].startswith("-"):
        args = [str(Path(__file__).resolve().parent / "acww1000.toml"), *args]
    sys.exit(main(["identify", *args]))
