"""Generate tests/data/ross_reference.json from ROSS (ross-rotordynamics).

Runs inside the separate ROSS environment, not rotorjax's:

    ROSS_PY=$(bash benchmarks/ross/setup_ross_env.sh | tail -n 1)
    "$ROSS_PY" benchmarks/ross/make_reference.py            # writes tests/data/ross_reference.json
    "$ROSS_PY" benchmarks/ross/make_reference.py --out x.json

The model is the "ACWW trial geometry": a steel shaft 1.2 m long with a
coupling disk at z = 0, a separator disk at z = 1.2 m and two linear bearings
at z = 0.15 m and z = 0.45 m.  Every case is built with ROSS's public API
(Material, ShaftElement, DiskElement, BearingElement, Rotor) and analysed with
Rotor.run_modal / Rotor.run_critical_speed.  The 1X/2X crossing speeds in
"crossings" are found by this script (bracketing plus Brent's method on the
frequencies that run_modal returns); ROSS has no 2X critical-speed routine.

Units in the JSON: speeds in rpm, frequencies in Hz, SI elsewhere.
"""

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

# Single-threaded BLAS (set before numpy loads): reproducible digits and much
# faster on a small shared machine.  Override by exporting the variables.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np
import scipy
import scipy.linalg as la
from quiet_import import quiet_import
from scipy.optimize import brentq

with quiet_import():
    import ross as rs

RPM = np.pi / 30.0  # rpm -> rad/s
HZ = 1.0 / (2.0 * np.pi)  # rad/s -> Hz

E = 2.1e11
RHO = 7850.0
NU = 0.3
STEEL = rs.Material(name="ACWW_steel", rho=RHO, E=E, Poisson=NU)

TOTAL_LENGTH = 1.2
DISKS = [
    dict(tag="coupling", z=0.0, m=20.43, Id=0.1491, Ip=0.2808),
    dict(tag="separator", z=1.2, m=202.6, Id=19.95, Ip=24.83),
]
BEARING_Z = (0.15, 0.45)

# Lateral DOFs inside ROSS's 6-DOF node block [x, y, z, alpha, beta, theta].
LATERAL_LOCAL = (0, 1, 3, 4)


def uniform_sections(n_elements=24):
    return [dict(length=TOTAL_LENGTH, od=0.070, id=0.0, n_elements=n_elements)]


def stepped_sections():
    return [
        dict(length=0.4, od=0.08, id=0.03, n_elements=8),
        dict(length=0.8, od=0.07, id=0.0, n_elements=16),
    ]


def node_at(z, nodes_z):
    i = int(np.argmin(np.abs(np.asarray(nodes_z) - z)))
    if abs(nodes_z[i] - z) > 1e-9:
        raise ValueError(f"no node at z = {z}")
    return i


def build_rotor(sections, element, bearing):
    """Build a ROSS Rotor.

    element: "rayleigh" (shear_effects=False) or "timoshenko" (shear_effects=True,
    ROSS default Cowper shear coefficient); rotary inertia and gyroscopics on.
    bearing: dict of BearingElement coefficients (kxx, kyy, kxy, kyx, cxx, ...).
    """
    shear = {"rayleigh": False, "timoshenko": True}[element]
    shaft = []
    nodes_z = [0.0]
    for sec in sections:
        le = sec["length"] / sec["n_elements"]
        for _ in range(sec["n_elements"]):
            shaft.append(
                rs.ShaftElement(
                    L=le,
                    idl=sec["id"],
                    odl=sec["od"],
                    material=STEEL,
                    shear_effects=shear,
                    rotary_inertia=True,
                    gyroscopic=True,
                )
            )
            nodes_z.append(nodes_z[-1] + le)
    disks = [rs.DiskElement(n=node_at(d["z"], nodes_z), m=d["m"], Id=d["Id"], Ip=d["Ip"], tag=d["tag"]) for d in DISKS]
    bearings = [
        rs.BearingElement(n=node_at(z, nodes_z), tag=f"bearing_{i}", **bearing) for i, z in enumerate(BEARING_Z)
    ]
    return rs.Rotor(shaft, disks, bearings)


def lateral_dofs(rotor):
    nd = rotor.number_dof
    return np.array([i for i in range(rotor.ndof) if i % nd in LATERAL_LOCAL])


def check_lateral_decoupled(rotor, speed):
    """Axial and torsional DOFs are exactly decoupled from the lateral ones."""
    lat = lateral_dofs(rotor)
    other = np.setdiff1d(np.arange(rotor.ndof), lat)
    for mat in (rotor.M(speed), rotor.K(speed), rotor.C(speed), rotor.G()):
        assert not np.any(mat[np.ix_(lat, other)]) and not np.any(mat[np.ix_(other, lat)])


def lateral_eig(rotor, speed, n):
    """Independent cross-check of run_modal's digits, using ROSS's own assembled
    M, K, C, G restricted to the lateral DOFs (exactly decoupled from the axial
    and torsional ones): M q'' + (C + speed G) q' + K q = 0 solved through the
    inverse state matrix [[-K^-1 (C + speed G), -K^-1 M], [I, 0]], whose largest
    eigenvalues 1/lambda are the lowest modes.  This is far better conditioned
    than the 6-DOF state matrix (it matches scipy.linalg.eigh at 0 rpm to ~1e-11)."""
    check_lateral_decoupled(rotor, speed)
    lat = lateral_dofs(rotor)
    M = rotor.M(speed)[np.ix_(lat, lat)]
    K = rotor.K(speed)[np.ix_(lat, lat)]
    CG = (rotor.C(speed) + speed * rotor.G())[np.ix_(lat, lat)]
    lu = la.lu_factor(K)
    m = len(lat)
    B = np.block([[-la.lu_solve(lu, CG), -la.lu_solve(lu, M)], [np.eye(m), np.zeros((m, m))]])
    mu = la.eigvals(B)
    ev = 1.0 / mu[np.abs(mu) > 0]
    ev = ev[ev.imag > 0]
    ev = ev[np.argsort(ev.imag)][:n]
    return dict(
        wd_hz=[float(v) for v in ev.imag * HZ],
        wn_hz=[float(v) for v in np.abs(ev) * HZ],
        damping_ratio=[float(v) for v in -ev.real / np.abs(ev)],
    )


def modal_entry(rotor, rpm, n_modes, n_lateral):
    speed = rpm * RPM
    modal = rotor.run_modal(speed, num_modes=2 * n_modes)  # ROSS default solver (ARPACK)
    whirl = [str(w) for w in modal.whirl_direction()]
    mode_type = [s.mode_type for s in modal.shapes]
    dense = rotor.run_modal(speed, num_modes=2 * n_modes, sparse=False)  # scipy.linalg.eig, full state matrix
    lat = [i for i, t in enumerate(mode_type) if t == "Lateral"][:n_lateral]
    if len(lat) < n_lateral:
        raise RuntimeError(f"only {len(lat)} lateral modes at {rpm} rpm; raise n_modes")
    f = lambda a, idx=None: [float(v) for v in (a if idx is None else np.asarray(a)[idx])]
    entry = dict(
        speed_rpm=float(rpm),
        all_modes=dict(
            wd_hz=f(modal.wd * HZ),
            wn_hz=f(modal.wn * HZ),
            damping_ratio=f(modal.damping_ratio),
            log_dec=f(modal.log_dec),
            whirl=whirl,
            mode_type=mode_type,
        ),
        lateral=dict(
            index_in_all_modes=lat,
            wd_hz=f(modal.wd * HZ, lat),
            wn_hz=f(modal.wn * HZ, lat),
            damping_ratio=f(modal.damping_ratio, lat),
            log_dec=f(modal.log_dec, lat),
            whirl=[whirl[i] for i in lat],
        ),
        dense_solver_wd_hz=f(dense.wd[: len(modal.wd)] * HZ),
        lateral_eig_check=lateral_eig(rotor, speed, n_lateral),
    )
    return entry


def ross_critical_speeds(rotor, n_modes):
    t0 = time.perf_counter()
    cs = rotor.run_critical_speed(num_modes=2 * n_modes)
    dt = time.perf_counter() - t0
    return dict(
        call=f"rotor.run_critical_speed(num_modes={2 * n_modes})  (rtol=0.005 default)",
        wd_rpm=[float(v) for v in cs.wd("rpm")],
        wn_rpm=[float(v) for v in cs.wn("rpm")],
        whirl=[str(w) for w in cs.whirl_direction],
        log_dec=[float(v) for v in cs.log_dec],
        damping_ratio=[float(v) for v in cs.damping_ratio],
        wall_s=dt,
    )


def crossings(rotor, order, max_rpm, n_modes, cache, grid_step_rpm=250.0):
    """Speeds (rpm) where the i-th damped natural frequency (ROSS's sorted order)
    equals order x running speed, for 0 < speed <= max_rpm.  cache: dict of
    run_modal results by rpm, shared between orders."""

    def wd(rpm):
        if rpm not in cache:
            cache[rpm] = rotor.run_modal(rpm * RPM, num_modes=2 * n_modes).wd
        return cache[rpm]

    def g(rpm, i):
        return wd(rpm)[i] * HZ * 60.0 - order * rpm  # rpm units

    grid = np.arange(0.0, max_rpm + 0.5 * grid_step_rpm, grid_step_rpm)
    out = []
    for i in range(n_modes):
        vals = [g(s, i) for s in grid]
        for a, b, va, vb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
            if va == 0.0 or va * vb < 0:
                root = a if va == 0.0 else brentq(lambda s, i=i: g(s, i), a, b, xtol=1e-7, rtol=1e-13)
                m = rotor.run_modal(root * RPM, num_modes=2 * n_modes)
                out.append(
                    dict(
                        speed_rpm=float(root),
                        frequency_hz=float(m.wd[i] * HZ),
                        mode_index=i,
                        whirl=str(m.whirl_direction()[i]),
                        mode_type=m.shapes[i].mode_type,
                        damping_ratio=float(m.damping_ratio[i]),
                    )
                )
    out.sort(key=lambda d: d["speed_rpm"])
    return out


def element_fingerprints():
    """Single-element data (L = 0.05 m) for unit tests of the element matrices."""
    out = {}
    for name, od, idd, shear in [
        ("solid_od0.07_rayleigh", 0.07, 0.0, False),
        ("solid_od0.07_timoshenko", 0.07, 0.0, True),
        ("hollow_od0.08_id0.03_timoshenko", 0.08, 0.03, True),
    ]:
        el = rs.ShaftElement(
            L=0.05, idl=idd, odl=od, material=STEEL, shear_effects=shear, rotary_inertia=True, gyroscopic=True
        )
        out[name] = dict(
            L=0.05,
            od=od,
            id=idd,
            shear_effects=shear,
            A=float(el.A),
            Ie=float(el.Ie),
            mass=float(el.m),
            kappa=float(getattr(el, "kappa", float("nan"))) if shear else None,
            phi=float(el.phi),
            dof_order="[x0, y0, z0, alpha0, beta0, theta0, x1, y1, z1, alpha1, beta1, theta1]",
            M=el.M().tolist(),
            K=el.K().tolist(),
            G=el.G().tolist(),
        )
    return out


CASES = {
    "a_rayleigh_isotropic": dict(
        description="uniform solid shaft, Rayleigh beam (shear_effects=False), isotropic undamped bearings",
        sections=uniform_sections(),
        element="rayleigh",
        bearing=dict(kxx=1e8, kyy=1e8, cxx=0.0),
        speeds_rpm=[0, 1800, 5000, 10000],
        critical=True,
    ),
    "b_timoshenko_isotropic": dict(
        description=(
            "uniform solid shaft, Timoshenko beam (shear_effects=True, Cowper kappa), isotropic undamped bearings"
        ),
        sections=uniform_sections(),
        element="timoshenko",
        bearing=dict(kxx=1e8, kyy=1e8, cxx=0.0),
        speeds_rpm=[0, 1800, 5000, 10000],
        critical=True,
    ),
    "c_rayleigh_anisotropic": dict(
        description="uniform solid shaft, Rayleigh beam, anisotropic undamped bearings kxx=1e8, kyy=5e7",
        sections=uniform_sections(),
        element="rayleigh",
        bearing=dict(kxx=1e8, kyy=5e7, cxx=0.0),
        speeds_rpm=[0, 1800],
        critical=True,
    ),
    "d_rayleigh_damped": dict(
        description="uniform solid shaft, Rayleigh beam, isotropic bearings with damping cxx=cyy=2000 N s/m",
        sections=uniform_sections(),
        element="rayleigh",
        bearing=dict(kxx=1e8, kyy=1e8, cxx=2000.0, cyy=2000.0),
        speeds_rpm=[0, 1800],
        critical=False,
    ),
    "e_rayleigh_cross_coupled": dict(
        description="uniform solid shaft, Rayleigh beam, bearings kxx=kyy=1e8, kxy=2e7, kyx=-2e7, cxx=cyy=1000 N s/m",
        sections=uniform_sections(),
        element="rayleigh",
        bearing=dict(kxx=1e8, kyy=1e8, kxy=2e7, kyx=-2e7, cxx=1000.0, cyy=1000.0),
        speeds_rpm=[0, 1800],
        critical=False,
    ),
    "f_timoshenko_hollow_stepped": dict(
        description=(
            "stepped shaft: 0.4 m od 0.08 id 0.03 (8 el.) then 0.8 m od 0.07 solid (16 el.), "
            "Timoshenko, isotropic undamped bearings"
        ),
        sections=stepped_sections(),
        element="timoshenko",
        bearing=dict(kxx=1e8, kyy=1e8, cxx=0.0),
        speeds_rpm=[0, 3000],
        critical=False,
    ),
    "g_rayleigh_asymmetric_cross_coupled": dict(
        description=(
            "uniform solid shaft, Rayleigh beam, anisotropic bearings with kxy != kyx and cxy != cyx: "
            "kxx=1.2e8, kyy=8e7, kxy=3e7, kyx=-1e7 N/m, cxx=1500, cyy=1000, cxy=400, cyx=-150 N s/m"
        ),
        sections=uniform_sections(),
        element="rayleigh",
        bearing=dict(kxx=1.2e8, kyy=8e7, kxy=3e7, kyx=-1e7, cxx=1500.0, cyy=1000.0, cxy=400.0, cyx=-150.0),
        speeds_rpm=[0, 1800, 5000],
        critical=False,
    ),
}

CROSS_TERMS = ("kxy", "kyx", "cxy", "cyx")


def bearing_matrices(rotor):
    """ROSS's own bearing blocks on [x, y] (BearingElement.K / .C) and the same entries read back
    from the assembled global Rotor.K / Rotor.C at the bearing node (shaft and disks do not
    couple x with y): they pin which off-diagonal entry holds kxy (force in x per unit y)."""
    nd = rotor.number_dof
    out = []
    for b in rotor.bearing_elements:
        ix, iy = nd * b.n, nd * b.n + 1
        Kg, Cg = rotor.K(0.0), rotor.C(0.0)
        out.append(
            dict(
                node=int(b.n),
                element_K_xy=np.asarray(b.K(0.0))[:2, :2].tolist(),
                element_C_xy=np.asarray(b.C(0.0))[:2, :2].tolist(),
                global_K_xy_yx=[float(Kg[ix, iy]), float(Kg[iy, ix])],
                global_C_xy_yx=[float(Cg[ix, iy]), float(Cg[iy, ix])],
            )
        )
    return dict(
        convention="M q'' + (C + speed G) q' + K q = 0 on q = [x, y, ...]: K[x, y] = kxy is the force in -x per unit y",
        bearings=out,
    )


N_MODES = 12  # modes kept from run_modal (includes the torsional and axial ones)
N_LATERAL = 8  # lowest lateral modes listed separately
CRIT_MAX_RPM = 12000.0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--out", default=str(Path(__file__).resolve().parents[2] / "tests" / "data" / "ross_reference.json")
    )
    args = ap.parse_args()

    t_start = time.perf_counter()
    data = dict(
        generator=dict(
            script="benchmarks/ross/make_reference.py",
            ross_version=rs.__version__,
            python=platform.python_version(),
            numpy=np.__version__,
            scipy=scipy.__version__,
        ),
        units=dict(
            speed="rpm", frequency="Hz", length="m", mass="kg", inertia="kg m^2", stiffness="N/m", damping="N s/m"
        ),
        notes=[
            "ROSS uses 6 DOF per node [x, y, z, alpha, beta, theta]; alpha = rotation about x "
            "(= -dy/dz), beta = rotation about y (= +dx/dz); spin is about +z, forward whirl is x->y.",
            "Equation solved: M q'' + (C + speed*G) q' + K q = 0, first-order state matrix "
            "A = [[0, I], [-M^-1 K, -M^-1 (C + speed G)]].",
            "all_modes: run_modal(speed, num_modes=2*N) (ARPACK, ROSS default), sorted by wd; it includes the "
            "torsional (mode_type 'Torsional', whirl 'None') and axial modes, which a 4-DOF lateral model lacks. "
            "'lateral' lists the lowest lateral ones only.",
            "At 0 rpm degenerate pairs (isotropic) and planar modes (anisotropic) get arbitrary whirl labels.",
            "dense_solver_wd_hz: the same with sparse=False (scipy.linalg.eig of the 6-DOF state matrix). "
            "lateral_eig_check: ROSS's assembled M, K, C, G restricted to the lateral DOFs (exactly decoupled) and "
            "solved via the inverse state matrix; the best-conditioned numbers of the three. run_modal's wd agrees "
            "with it to ~1e-11 relative for the lowest 4 lateral modes and ~1e-8..1e-7 for the higher ones.",
            "critical_speeds_ross: rotor.run_critical_speed (secant iteration on speed - wd_i(speed), rtol 0.005). "
            "crossings_1x / crossings_2x: this script's tight roots of wd_i(speed) = k*speed (i in run_modal's "
            "sorted order) for 0 < speed <= 12000 rpm (grid 250 rpm, then Brent to 1e-7 rpm); "
            "run_critical_speed's default rtol leaves errors up to ~1e-5 relative (e.g. 10893.02 vs 10893.16 rpm).",
        ],
        material=dict(name="ACWW_steel", E=E, rho=RHO, Poisson=NU, G_s=STEEL.G_s),
        disks=DISKS,
        bearing_z=list(BEARING_Z),
        element_matrices=element_fingerprints(),
        cases={},
    )

    for name, case in CASES.items():
        t0 = time.perf_counter()
        rotor = build_rotor(case["sections"], case["element"], case["bearing"])
        nodes_z = [float(z) for z in rotor.nodes_pos]
        out = dict(
            description=case["description"],
            model=dict(
                element=case["element"],
                shear_effects=case["element"] == "timoshenko",
                rotary_inertia=True,
                gyroscopic=True,
                shear_method_calc="cowper" if case["element"] == "timoshenko" else None,
                shaft_sections=case["sections"],
                n_elements=len(rotor.shaft_elements),
                n_nodes=len(nodes_z),
                disks=[dict(d, node=node_at(d["z"], nodes_z)) for d in DISKS],
                bearings=[dict(case["bearing"], z=z, node=node_at(z, nodes_z)) for z in BEARING_Z],
                ross_ndof=int(rotor.ndof),
                total_mass=float(rotor.m),
                shaft_mass=float(rotor.m_shaft),
            ),
            modal=[modal_entry(rotor, rpm, N_MODES, N_LATERAL) for rpm in case["speeds_rpm"]],
        )
        if any(case["bearing"].get(k, 0.0) for k in CROSS_TERMS):
            out["ross_bearing_matrices"] = bearing_matrices(rotor)
        try:
            out["critical_speeds_ross"] = ross_critical_speeds(rotor, 8)
        except Exception as exc:  # e.g. secant iteration failing on a damped mode
            out["critical_speeds_ross"] = dict(error=f"{type(exc).__name__}: {exc}")
        if case["critical"]:
            cache = {}
            out["crossings_1x"] = crossings(rotor, 1, CRIT_MAX_RPM, N_MODES, cache)
            out["crossings_2x"] = crossings(rotor, 2, CRIT_MAX_RPM, N_MODES, cache)
        data["cases"][name] = out
        print(f"{name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)

    data["generator"]["wall_s"] = time.perf_counter() - t_start
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {path}", file=sys.stderr)


if __name__ == "__main__":
    main()
