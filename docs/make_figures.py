#!/usr/bin/env python3
"""Write the README figures (run from anywhere; a few minutes on a 2-core machine).

    python docs/make_figures.py [--force]

* docs/campbell.png: Campbell diagram of the embedded ACWW 1000 model, 0-10000 rpm, with its 1X
  critical speeds;
* docs/runup_fit.png: the main job's run-up figure (identify/acww1000.toml, the soft-support
  reading: the 1X velocity run-up at the upper bearing before and after the fit, the 10-30 Hz
  band shaded, the measured peaks marked), `runup_peaks_before_after.png` of
  `rotorjax identify --plot`;
* docs/fit.png: the before/after Campbell diagrams that `rotorjax identify --plot` draws, with the
  measured run-up peaks (19 Hz and 29 Hz), for identify/acww1000_shaft.toml (equivalent shaft
  diameter and anisotropic supports: the critical-speed reading that reaches both peaks; the
  rigid-support study identify/acww1000_rigid_supports.toml cannot reach 19 Hz).

Existing figures are kept unless --force is given (exit code 2 names them).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

import rotorjax as rj
import rotorjax.identify as rid
from rotorjax.plots import plot_campbell

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
CAMPBELL = DOCS / "campbell.png"
FIT = DOCS / "fit.png"
FIT_CONFIG = ROOT / "identify" / "acww1000_shaft.toml"
RUNUP = DOCS / "runup_fit.png"
RUNUP_CONFIG = ROOT / "identify" / "acww1000.toml"


def make_campbell(path: Path) -> None:
    """ACWW 1000 Campbell diagram 0-10000 rpm (20 rpm step) with the 1X critical speeds."""
    rotor = rj.examples.acww1000()
    c = rj.campbell(rotor, np.linspace(0.0, 10000.0, 501), count=6)
    cs = rj.critical_speeds(rotor, order=1.0, max_rpm=10000.0)
    fig = plot_campbell(c, cs, title="ACWW 1000 (embedded model acww1000): Campbell diagram and 1X critical speeds")
    fig.tight_layout()
    fig.savefig(path)


def make_fit(path: Path) -> None:
    """The identify report's before/after Campbell figure for FIT_CONFIG."""
    result = rid.identify(rid.load_study(FIT_CONFIG), quiet=True)
    print(result.message)
    with tempfile.TemporaryDirectory() as tmp:
        files = rid.plots(result, tmp)
        shutil.copyfile(files[0], path)  # campbell_before_after.png


def make_runup(path: Path) -> None:
    """The main job's run-up figure (`runup_peaks_before_after.png`)."""
    from rotorjax.identify.kinds._plots import RUNUP_PEAKS_FILE

    result = rid.identify(rid.load_study(RUNUP_CONFIG), quiet=True)
    print(result.message)
    with tempfile.TemporaryDirectory() as tmp:
        rid.plots(result, tmp)
        shutil.copyfile(Path(tmp) / RUNUP_PEAKS_FILE, path)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--force", action="store_true", help="overwrite existing figures")
    args = p.parse_args(argv)
    existing = [str(f.relative_to(ROOT)) for f in (CAMPBELL, RUNUP, FIT) if f.exists()]
    if existing and not args.force:
        print(f"make_figures: {', '.join(existing)} exist; use --force to overwrite", file=sys.stderr)
        return 2
    make_campbell(CAMPBELL)
    print(f"wrote {CAMPBELL.relative_to(ROOT)}")
    make_runup(RUNUP)
    print(f"wrote {RUNUP.relative_to(ROOT)}")
    make_fit(FIT)
    print(f"wrote {FIT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
