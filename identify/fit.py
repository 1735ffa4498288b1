#!/usr/bin/env python3
"""Fit the ACWW 1000 model to the measured run-up resonances (the project's main job).

    python identify/fit.py [CONFIG] [--json FILE] [--plot DIR] [--quiet] [--force]

CONFIG defaults to identify/acww1000.toml next to this script. Same as
`rotorjax identify CONFIG ...`; exit code 0 converged, 1 not converged, 2 bad input.
"""

import os
import sys
from pathlib import Path

# the `rotorjax` command's process defaults (quiet XLA log, single-threaded LAPACK, the
# compile-bound XLA level: rotorjax/__init__.py, `_command_environment`); before jax is imported
os.environ["ROTORJAX_COMMAND"] = "1"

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
