"""Generate tests/data/ross_machines.json from ROSS: speed-dependent and cross-coupled bearing
tables, a bearing housing on its own springs, a tapered shaft section.

Runs inside the separate ROSS environment, not rotorjax's:

    /work/ross-venv/bin/python benchmarks/ross/make_machines_reference.py [--out x.json]

Each case is written twice: as a rotorjax model (the TOML format as a dict, which the test
builds with `rotorjax.rotor_from_dict`) and as the ROSS 3.1.0 model built from it here with
ROSS's public API:

* a speed table becomes `BearingElement(..., kxx=[...], frequency=table_rad_s,
  interpolation=...)`: ROSS evaluates a frequency table at the rotor speed in a synchronous
  analysis (run_modal's default), i.e. the synchronous coefficients rotorjax uses. Every
  analysis speed lies inside the table (ROSS extrapolates linearly outside, rotorjax holds);
* a housing becomes a `PointMass(n=extra node, mx, my, mz)` with the shaft bearing's
  `n_link` pointing at it and a `BearingElement` from that node to the ground;
* a tapered section becomes conical `ShaftElement`s (idl/odl -> idr/odr), linear along it.

Reference numbers per speed: ROSS's assembled M, K(speed), C(speed), G restricted to the
lateral DOFs (x, y, alpha, beta per shaft node; x, y of the point mass), which ROSS's own
axial and torsional DOFs do not couple to (checked), solved through the inverse state
matrix (`make_reference.lateral_eig`), and run_modal's lateral modes as a cross-check.

Units in the JSON: speeds in rpm, frequencies in Hz, SI elsewhere.
"""

import argparse
import copy
import json
import os
import platform
import sys
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np
import scipy
from make_reference import HZ, RPM, check_lateral_decoupled, lateral_dofs, lateral_eig
from quiet_import import quiet_import

with quiet_import():
    import ross as rs

COEFS = ("kxx", "kyy", "kxy", "kyx", "cxx", "cyy", "cxy", "cyx")
N_LATERAL = 10

STEEL = dict(E=2.1e11, rho=7850.0, nu=0.3)
DISKS = [
    dict(name="coupling", at=0.0, mass=20.43, Id=0.1491, Ip=0.2808),
    dict(name="separator", at=1.2, mass=202.6, Id=19.95, Ip=24.83),
]
TABLE = [0.0, 750.0, 1500.0, 2250.0, 3000.0]


def acww(bearings, *, shaft=None, housings=(), name=""):
    return dict(
        name=name,
        beam="rayleigh",
        material={"steel": dict(STEEL)},
        shaft=shaft or [dict(length=1.2, od=0.070, id=0.0, elements=24)],
        disk=copy.deepcopy(DISKS),
        housing=list(housings),
        bearing=bearings,
    )


CASES = {
    "table_isotropic_damped": dict(
        description="ACWW shaft; upper bearing: isotropic stiffness and damping tables over 0-3000 rpm "
        "(pchip), lower bearing constant with damping",
        model=acww(
            [
                dict(
                    name="upper",
                    at=0.15,
                    rpm=TABLE,
                    kxx=[2.0e7, 2.6e7, 3.4e7, 4.0e7, 4.4e7],
                    kyy=[2.0e7, 2.6e7, 3.4e7, 4.0e7, 4.4e7],
                    cxx=[2.0e4, 1.8e4, 1.5e4, 1.3e4, 1.2e4],
                    cyy=[2.0e4, 1.8e4, 1.5e4, 1.3e4, 1.2e4],
                ),
                dict(name="lower", at=0.45, kxx=1e8, kyy=1e8, cxx=500.0, cyy=500.0),
            ]
        ),
        speeds_rpm=[0.0, 400.0, 1000.0, 1800.0, 2600.0, 3000.0],
    ),
    "table_cross_coupled": dict(
        description="ACWW shaft; upper bearing: anisotropic, cross-coupled (kxy = -kyx) stiffness and "
        "damping tables (pchip); lower bearing: stiffness table with linear interpolation",
        model=acww(
            [
                dict(
                    name="upper",
                    at=0.15,
                    rpm=TABLE,
                    kxx=[2.0e7, 2.6e7, 3.4e7, 4.0e7, 4.4e7],
                    kyy=[1.6e7, 2.2e7, 2.6e7, 3.3e7, 3.5e7],
                    kxy=[0.0, 2.0e6, 5.0e6, 8.0e6, 1.0e7],
                    kyx=[0.0, -2.0e6, -5.0e6, -8.0e6, -1.0e7],
                    cxx=[2.0e4, 1.8e4, 1.5e4, 1.3e4, 1.2e4],
                    cyy=[2.2e4, 2.0e4, 1.6e4, 1.5e4, 1.3e4],
                    cxy=[0.0, 100.0, 300.0, 200.0, 50.0],
                    cyx=[0.0, 100.0, 300.0, 200.0, 50.0],
                ),
                dict(
                    name="lower",
                    at=0.45,
                    rpm=[0.0, 1000.0, 2000.0, 3000.0],
                    interpolation="linear",
                    kxx=[1.0e8, 1.1e8, 1.2e8, 1.3e8],
                    kyy=[0.9e8, 1.0e8, 1.15e8, 1.2e8],
                    cxx=1000.0,
                    cyy=1000.0,
                ),
            ]
        ),
        speeds_rpm=[0.0, 500.0, 1234.5, 2000.0, 2900.0],
    ),
    "housing": dict(
        description="ACWW shaft; lower bearing connects the shaft to a housing (80/90 kg) on anisotropic "
        "damped springs to the ground; upper bearing: cross-coupled speed table (pchip)",
        model=acww(
            [
                dict(
                    name="upper",
                    at=0.15,
                    rpm=TABLE,
                    kxx=[2.0e7, 2.6e7, 3.4e7, 4.0e7, 4.4e7],
                    kyy=[2.0e7, 2.6e7, 3.4e7, 4.0e7, 4.4e7],
                    kxy=[0.0, 1.0e6, 3.0e6, 4.0e6, 5.0e6],
                    kyx=[0.0, -1.0e6, -3.0e6, -4.0e6, -5.0e6],
                    cxx=2000.0,
                    cyy=2000.0,
                ),
                dict(name="lower", at=0.45, housing="lower_housing", kxx=2e8, kyy=2e8, cxx=300.0, cyy=300.0),
            ],
            housings=[dict(name="lower_housing", mx=80.0, my=90.0, kxx=4e7, kyy=6e7, kxy=1e6, cxx=4e3, cyy=4e3)],
        ),
        speeds_rpm=[0.0, 1500.0, 3000.0],
    ),
    "tapered": dict(
        description="tapered hollow section (od 0.09 -> 0.07, id 0.03 -> 0.02 over 0.3 m, 6 conical "
        "elements), then 0.9 m od 0.07 solid (18 el.); Rayleigh; damped isotropic bearings",
        model=acww(
            [
                dict(name="upper", at=0.15, kxx=1e8, kyy=1e8, cxx=1000.0, cyy=1000.0),
                dict(name="lower", at=0.45, kxx=1e8, kyy=1e8, cxx=1000.0, cyy=1000.0),
            ],
            shaft=[
                dict(length=0.3, od=0.09, od_end=0.07, id=0.03, id_end=0.02, elements=6),
                dict(length=0.9, od=0.07, id=0.0, elements=18),
            ],
        ),
        speeds_rpm=[0.0, 3000.0],
    ),
}


def build_ross(model):
    """The ROSS Rotor of a rotorjax model dict (see the module docstring)."""
    m = model["material"]["steel"]
    steel = rs.Material(name="steel", rho=m["rho"], E=m["E"], Poisson=m["nu"])
    shaft, nodes_z = [], [0.0]
    for sec in model["shaft"]:
        n = sec["elements"]
        le = sec["length"] / n
        od0, id0 = sec["od"], sec.get("id", 0.0)
        od1, id1 = sec.get("od_end", od0), sec.get("id_end", id0)
        for j in range(n):
            shaft.append(
                rs.ShaftElement(
                    L=le,
                    odl=od0 + (od1 - od0) * j / n,
                    idl=id0 + (id1 - id0) * j / n,
                    odr=od0 + (od1 - od0) * (j + 1) / n,
                    idr=id0 + (id1 - id0) * (j + 1) / n,
                    material=steel,
                    shear_effects=model["beam"] == "timoshenko",
                    rotary_inertia=True,
                    gyroscopic=True,
                )
            )
            nodes_z.append(nodes_z[-1] + le)
    node = lambda z: int(np.argmin(np.abs(np.asarray(nodes_z) - z)))
    n_last = len(nodes_z) - 1
    disks = [rs.DiskElement(n=node(d["at"]), m=d["mass"], Id=d["Id"], Ip=d["Ip"], tag=d["name"]) for d in model["disk"]]
    link = {h["name"]: n_last + 1 + i for i, h in enumerate(model["housing"])}
    bearings, masses = [], []
    for b in model["bearing"]:
        kw = {c: b.get(c, 0.0) for c in COEFS}
        if "rpm" in b:
            speeds = np.asarray(b["rpm"]) * RPM
            kw = {
                c: (np.asarray(v, float) if isinstance(v, list) else np.full(len(speeds), float(v)))
                for c, v in kw.items()
            }
            kw.update(frequency=speeds, interpolation=b.get("interpolation", "pchip"))
        bearings.append(rs.BearingElement(n=node(b["at"]), n_link=link.get(b.get("housing")), tag=b["name"], **kw))
    for h in model["housing"]:
        n = link[h["name"]]
        masses.append(rs.PointMass(n=n, mx=h["mx"], my=h["my"], mz=h["mx"], tag=h["name"]))
        bearings.append(rs.BearingElement(n=n, tag=h["name"] + "_support", **{c: h.get(c, 0.0) for c in COEFS}))
    return rs.Rotor(shaft, disks, bearings, point_mass_elements=masses)


def run_modal_lateral(rotor, speed, n):
    modal = rotor.run_modal(speed, num_modes=2 * n + 12)
    lat = [i for i, s in enumerate(modal.shapes) if s.mode_type == "Lateral"][:n]
    return dict(
        wd_hz=[float(v) for v in np.asarray(modal.wd)[lat] * HZ],
        damping_ratio=[float(v) for v in np.asarray(modal.damping_ratio)[lat]],
        log_dec=[float(v) for v in np.asarray(modal.log_dec)[lat]],
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[2] / "tests" / "data" / "ross_machines.json"))
    args = ap.parse_args()
    t_start = time.perf_counter()
    data = dict(
        generator=dict(
            script="benchmarks/ross/make_machines_reference.py",
            ross_version=rs.__version__,
            python=platform.python_version(),
            numpy=np.__version__,
            scipy=scipy.__version__,
        ),
        units=dict(speed="rpm", frequency="Hz"),
        notes=[
            "modes: ROSS's M, K(speed), C(speed), G restricted to the lateral DOFs (x, y, alpha, beta per "
            "shaft node; x, y of point masses), inverse state matrix (make_reference.lateral_eig); the lowest "
            f"{N_LATERAL} with wd > 0, ascending.",
            "run_modal: rotor.run_modal(speed) modes with mode_type 'Lateral' (a cross-check).",
            "Speed tables are BearingElement frequency= tables, which a synchronous run_modal evaluates at the "
            "rotor speed; every analysis speed is inside the tables.",
        ],
        cases={},
    )
    for name, case in CASES.items():
        t0 = time.perf_counter()
        rotor = build_ross(case["model"])
        lat = lateral_dofs(rotor)
        entries = []
        for rpm in case["speeds_rpm"]:
            speed = rpm * RPM
            check_lateral_decoupled(rotor, speed)
            entries.append(
                dict(
                    speed_rpm=rpm,
                    modes=lateral_eig(rotor, speed, N_LATERAL),
                    run_modal=run_modal_lateral(rotor, speed, N_LATERAL),
                )
            )
        data["cases"][name] = dict(
            description=case["description"],
            model=case["model"],
            ross_ndof=int(rotor.ndof),
            lateral_dof=len(lat),
            modal=entries,
        )
        print(f"{name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    data["generator"]["wall_s"] = time.perf_counter() - t_start
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {path}", file=sys.stderr)


if __name__ == "__main__":
    main()
