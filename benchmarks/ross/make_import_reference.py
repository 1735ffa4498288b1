"""Generate the ROSS-import parity data: ROSS's own example rotors saved by `Rotor.save` into
tests/data/ (ross_rotor_example.toml, ross_compressor_example.toml) and their modal results
into tests/data/ross_import.json.

Runs inside the separate ROSS environment, not rotorjax's:

    /work/ross-venv/bin/python benchmarks/ross/make_import_reference.py

Modal results: Rotor.run_modal(speed, sparse=False), the modes whose shape is "Lateral"
(ROSS's axial and torsional DOFs are decoupled from the lateral ones): damped natural
frequencies (Hz), damping ratios and log decrements at a few speeds (rpm in the JSON).
"""

import argparse
import json
import os
import platform
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np
from quiet_import import quiet_import

with quiet_import():
    import ross as rs

RPM = np.pi / 30.0
HZ = 1.0 / (2.0 * np.pi)


def lateral(rotor, rpm, n):
    modal = rotor.run_modal(rpm * RPM, num_modes=4 * n + 16, sparse=False)
    lat = [i for i, s in enumerate(modal.shapes) if s.mode_type == "Lateral"][:n]
    f = lambda a: [float(a[i]) for i in lat]
    return dict(
        rpm=float(rpm),
        frequency_hz=f(modal.wd * HZ),
        damping_ratio=f(modal.damping_ratio),
        log_dec=f(modal.log_dec),
    )


def main():
    root = Path(__file__).resolve().parents[2] / "tests" / "data"
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(root))
    args = ap.parse_args()
    out = Path(args.out)
    cases = {
        "rotor_example": (rs.rotor_example(), (0.0, 3000.0, 6000.0, 9000.0), 8),
        "compressor_example": (rs.compressor_example(), (4000.0, 7000.0, 10000.0), 6),
    }
    data = dict(
        generator="benchmarks/ross/make_import_reference.py",
        ross_version=rs.__version__,
        python=platform.python_version(),
        models={},
    )
    for name, (rotor, speeds, n) in cases.items():
        file = out / f"ross_{name}.toml"
        rotor.save(file)
        data["models"][name] = dict(file=file.name, modes=[lateral(rotor, r, n) for r in speeds])
    (out / "ross_import.json").write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {out / 'ross_import.json'}")


if __name__ == "__main__":
    main()
