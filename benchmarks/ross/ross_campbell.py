"""Time ROSS (ross-rotordynamics) on the ACWW trial geometry: Campbell diagram
and critical speeds.  Runs inside the separate ROSS environment:

    ROSS_PY=$(bash benchmarks/ross/setup_ross_env.sh | tail -n 1)
    "$ROSS_PY" benchmarks/ross/ross_campbell.py --elements 24 --speeds 20

Model: uniform solid steel shaft od 0.070 m, 1.2 m, split into N equal
elements (Rayleigh by default: shear_effects=False, rotary inertia and
gyroscopics on; --element timoshenko for shear), coupling disk at z = 0,
separator disk at z = 1.2 m, isotropic bearings 1e8 N/m at z = 0.15 m and
z = 0.45 m.  The bearings must fall on nodes, so N must be a multiple of 8
(e.g. 24, 96, 400).

BLAS runs single-threaded unless --blas-threads says otherwise.

Prints one JSON line: timings (s) of `import ross`, the model build, a first
run_modal (includes numba JIT warm-up), rotor.run_campbell(speed_range, frequencies=F) over K speeds in
0..--max-rpm, and (unless --no-critical) rotor.run_critical_speed(), plus the first Campbell
frequencies at the last speed for cross-checking.

With --serve it is instead a worker for benchmarks/campbell_vs_ross.py, which interleaves the
two codes' timings in one run: it reads one JSON request per line on stdin and answers one JSON
line on stdout, e.g.
    {"op": "campbell", "elements": 24, "dof": 4, "speeds": 50, "frequencies": 6}
    {"op": "critical", "elements": 24, "dof": 6}
dof 6 is ROSS's own model (lateral, axial and torsional DOFs), dof 4 the same model through
ross.utils.convert_6dof_to_4dof (lateral only). Each model is built (and run_modal warmed up,
numba's JIT) once, untimed; the answer carries the wall and CPU time of the one call and its
damped frequencies (Hz) with ROSS's whirl values (nan: not a lateral mode).
"""

import argparse
import json
import os
import platform
import sys
import time


def _blas_threads_from_argv(argv, default="1"):
    for i, a in enumerate(argv):
        if a == "--blas-threads" and i + 1 < len(argv):
            return argv[i + 1]
        if a.startswith("--blas-threads="):
            return a.split("=", 1)[1]
    return default


# BLAS threads must be fixed before numpy is imported.  On a small shared
# machine a multi-threaded OpenBLAS oversubscribes the cores (measured ~7x
# slower run_campbell on 2 busy cores), so one thread is the default.
BLAS_THREADS = _blas_threads_from_argv(sys.argv)
if BLAS_THREADS != "auto":
    for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[_var] = BLAS_THREADS


from quiet_import import quiet_import

_t0 = time.perf_counter()
with quiet_import():
    import ross as rs
IMPORT_S = time.perf_counter() - _t0

import numpy as np

RPM = np.pi / 30.0
HZ = 1.0 / (2.0 * np.pi)

LENGTH = 1.2
OD = 0.070
DISKS = [(0.0, 20.43, 0.1491, 0.2808), (1.2, 202.6, 19.95, 24.83)]  # z, m, Id, Ip
BEARING_Z = (0.15, 0.45)
K_BEARING = 1e8


def build(n_elements, element="rayleigh"):
    if n_elements % 8:
        raise SystemExit(f"--elements must be a multiple of 8 so bearings land on nodes (got {n_elements})")
    steel = rs.Material(name="ACWW_steel", rho=7850.0, E=2.1e11, Poisson=0.3)
    le = LENGTH / n_elements
    shaft = [
        rs.ShaftElement(
            L=le,
            idl=0.0,
            odl=OD,
            material=steel,
            shear_effects=(element == "timoshenko"),
            rotary_inertia=True,
            gyroscopic=True,
        )
        for _ in range(n_elements)
    ]
    node = lambda z: round(z / le)
    disks = [rs.DiskElement(n=node(z), m=m, Id=Id, Ip=Ip) for z, m, Id, Ip in DISKS]
    bearings = [rs.BearingElement(n=node(z), kxx=K_BEARING, kyy=K_BEARING, cxx=0.0) for z in BEARING_Z]
    return rs.Rotor(shaft, disks, bearings)


def serve():
    from ross.utils import convert_6dof_to_4dof

    rotors = {}

    def rotor_of(n, dof):
        if (n, dof) not in rotors:
            r = build(n)
            if dof == 4:
                r = convert_6dof_to_4dof(r)
            r.run_modal(0.0, num_modes=16)  # numba JIT and caches: not part of the timed calls
            rotors[n, dof] = r
        return rotors[n, dof]

    def clear_caches(r):
        """Rotor.run_modal (and _run_freq_response) are lru-cached per rotor (methodtools): a
        repeated call at the same speeds would be a cache hit, not a solve."""
        for name in ("run_modal", "_run_freq_response"):
            f = getattr(r, name, None)
            if hasattr(f, "cache_clear"):
                f.cache_clear()

    print(json.dumps(dict(ready=True, import_s=IMPORT_S, ross_version=rs.__version__)), flush=True)
    for line in sys.stdin:
        req = json.loads(line)
        r = rotor_of(req["elements"], req["dof"])
        clear_caches(r)
        if req["op"] == "campbell":
            speeds = np.linspace(0.0, req.get("max_rpm", 10000.0), req["speeds"]) * RPM
            t, c = time.perf_counter(), time.process_time()
            camp = r.run_campbell(speeds, frequencies=req["frequencies"])
            out = dict(s=time.perf_counter() - t, cpu_s=time.process_time() - c)
            out["wd_hz"] = (np.asarray(camp.wd) * HZ).tolist()
            out["whirl"] = [[None if np.isnan(w) else float(w) for w in row] for row in np.asarray(camp.whirl_values)]
        elif req["op"] == "modal_dense":
            # untimed reference for the cross-check: run_campbell's default sparse (ARPACK)
            # solve drifts to ~3e-6 in the higher modes at 96 elements; the dense one does not
            out = dict(wd_hz=[], whirl=[])
            for rpm in req["rpm"]:
                m = r.run_modal(rpm * RPM, num_modes=req["frequencies"], sparse=False)
                out["wd_hz"].append((np.asarray(m.wd) * HZ).tolist())
                out["whirl"].append([None if np.isnan(w) else float(w) for w in np.asarray(m.whirl_values())])
        elif req["op"] == "critical":
            t, c = time.perf_counter(), time.process_time()
            cs = r.run_critical_speed()
            out = dict(s=time.perf_counter() - t, cpu_s=time.process_time() - c)
            out["wd_rpm"] = [float(v) for v in cs.wd("rpm")]
        else:
            raise SystemExit(f"unknown op {req['op']!r}")
        out["loadavg_1min"] = os.getloadavg()[0]
        print(json.dumps(out), flush=True)


def main():
    if "--serve" in sys.argv:
        return serve()
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--elements", type=int, default=24, help="shaft elements N (multiple of 8)")
    ap.add_argument("--speeds", type=int, default=20, help="number of speeds K in 0..max-rpm")
    ap.add_argument("--frequencies", type=int, default=6, help="frequencies per speed")
    ap.add_argument("--max-rpm", type=float, default=10000.0)
    ap.add_argument("--element", choices=("rayleigh", "timoshenko"), default="rayleigh")
    ap.add_argument("--no-critical", action="store_true", help="skip run_critical_speed")
    ap.add_argument(
        "--campbell-only",
        action="store_true",
        help="import, build and run_campbell only (no warm-up run_modal, no check, no critical speeds): "
        "the work of a `rotorjax campbell` process",
    )
    ap.add_argument(
        "--blas-threads",
        default="1",
        help="OPENBLAS/OMP/MKL_NUM_THREADS for the run ('auto' leaves the environment alone)",
    )
    args = ap.parse_args()

    t = time.perf_counter()
    rotor = build(args.elements, args.element)
    build_s = time.perf_counter() - t

    speeds = np.linspace(0.0, args.max_rpm, args.speeds) * RPM
    if args.campbell_only:
        t = time.perf_counter()
        rotor.run_campbell(speeds, frequencies=args.frequencies)
        print(json.dumps(dict(import_s=IMPORT_S, build_s=build_s, campbell_s=time.perf_counter() - t)))
        return

    # First modal analysis of the process: pays numba's JIT compilation of
    # ROSS's orbit/whirl routines, so the Campbell timing below is steady state.
    t = time.perf_counter()
    rotor.run_modal(0.0, num_modes=2 * (args.frequencies + 2))
    first_modal_s = time.perf_counter() - t

    t, c = time.perf_counter(), time.process_time()
    camp = rotor.run_campbell(speeds, frequencies=args.frequencies)
    campbell_s, campbell_cpu_s = time.perf_counter() - t, time.process_time() - c

    crit_s = crit_cpu_s = None
    crit_rpm = None
    if not args.no_critical:
        t, c = time.perf_counter(), time.process_time()
        cs = rotor.run_critical_speed()
        crit_s, crit_cpu_s = time.perf_counter() - t, time.process_time() - c
        crit_rpm = [round(float(v), 4) for v in cs.wd("rpm")]

    last_hz = camp.wd[-1] * HZ
    ref_hz = rotor.run_modal(speeds[-1], num_modes=2 * (args.frequencies + 2)).wd[: args.frequencies] * HZ
    whirl = camp.whirl_values[-1]  # 0 forward, 1 backward, 0.5 mixed, nan not lateral
    whirl_name = {0.0: "F", 1.0: "B", 0.5: "M"}
    out = dict(
        tool="ross",
        ross_version=rs.__version__,
        python=platform.python_version(),
        cpus=os.cpu_count(),
        blas_threads=BLAS_THREADS,
        elements=args.elements,
        element=args.element,
        ndof=int(rotor.ndof),
        speeds=args.speeds,
        frequencies=args.frequencies,
        max_rpm=args.max_rpm,
        import_s=round(IMPORT_S, 4),
        build_s=round(build_s, 4),
        first_modal_s=round(first_modal_s, 4),
        campbell_s=round(campbell_s, 4),
        campbell_per_speed_s=round(campbell_s / args.speeds, 5),
        campbell_cpu_s=round(campbell_cpu_s, 4),
        critical_speed_s=None if crit_s is None else round(crit_s, 4),
        critical_speed_cpu_s=None if crit_cpu_s is None else round(crit_cpu_s, 4),
        loadavg_1min=round(os.getloadavg()[0], 2),
        critical_speeds_rpm=crit_rpm,
        last_speed_rpm=float(args.max_rpm),
        last_speed_wd_hz=[round(float(v), 6) for v in last_hz],  # run_campbell's MAC-tracked order
        # run_modal at the last speed (sorted, untimed): run_campbell's MAC tracking
        # with few speeds can push a mode out of its first F columns.
        last_speed_run_modal_wd_hz=[round(float(v), 6) for v in ref_hz],
        last_speed_whirl=[whirl_name.get(float(w), "-") for w in whirl],
    )
    print(json.dumps(out))


if __name__ == "__main__":
    main()
