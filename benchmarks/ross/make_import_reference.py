"""Generate the ROSS-import parity data: ROSS's own example rotors saved by `Rotor.save` into
tests/data/ (ross_rotor_example.toml, ross_compressor_example.toml, ross_housing_example.toml:
the first with a bearing housing, a point mass at a link node, and ross_tapered_example.toml: the
first with a conical shaft) and their modal results
into tests/data/ross_import.json.

Runs inside the separate ROSS environment, not rotorjax's:

    $(bash benchmarks/ross/setup_ross_env.sh | tail -n 1) benchmarks/ross/make_import_reference.py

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


def housing_example():
    """ROSS's rotor_example with its bearing at node 0 in a housing: a point mass (mx 12, my 15 kg)
    at a link node on springs and dampers to the ground, both bearings damped (general path)."""
    ex = rs.rotor_example()
    b0, b1 = ex.bearing_elements
    link = max(ex.nodes) + 1
    coefficients = dict(kxx=1e6, kyy=0.8e6, cxx=200.0, cyy=150.0)
    bearings = [
        rs.BearingElement(n=b0.n, n_link=link, tag="upper", **coefficients),
        rs.BearingElement(n=b1.n, tag="lower", **coefficients),
        rs.BearingElement(n=link, kxx=5e6, kyy=7e6, cxx=400.0, cyy=300.0, tag="housing springs"),
    ]
    mass = rs.PointMass(n=link, mx=12.0, my=15.0, mz=12.0, tag="housing")  # mz: ROSS 6-DOF axial
    return rs.Rotor(ex.shaft_elements, ex.disk_elements, bearings, point_mass_elements=[mass])


def tapered_example():
    """ROSS's rotor_example with a conical shaft: every element tapered (odl != odr), the outer
    diameter falling linearly from 0.05 m at node 0 to 0.035 m at the last node and a bore
    growing from 0 to 0.012 m (Timoshenko, as rotor_example)."""
    ex = rs.rotor_example()
    els = ex.shaft_elements
    z = np.concatenate([[0.0], np.cumsum([e.L for e in els])])
    od = lambda x: 0.05 - 0.015 * x / z[-1]
    bore = lambda x: 0.012 * x / z[-1]
    shaft = [
        rs.ShaftElement(
            L=e.L,
            idl=bore(z[i]),
            odl=od(z[i]),
            idr=bore(z[i + 1]),
            odr=od(z[i + 1]),
            material=e.material,
            shear_effects=True,
            rotary_inertia=True,
            gyroscopic=True,
        )
        for i, e in enumerate(els)
    ]
    return rs.Rotor(shaft, ex.disk_elements, ex.bearing_elements)


def main():
    root = Path(__file__).resolve().parents[2] / "tests" / "data"
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(root))
    args = ap.parse_args()
    out = Path(args.out)
    cases = {
        "rotor_example": (rs.rotor_example(), (0.0, 3000.0, 6000.0, 9000.0), 8),
        "compressor_example": (rs.compressor_example(), (0.0, 1000.0, 4000.0, 7000.0, 10000.0, 14000.0), 6),
        "housing_example": (housing_example(), (0.0, 3000.0, 6000.0), 8),
        "tapered_example": (tapered_example(), (0.0, 3000.0, 6000.0), 8),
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
