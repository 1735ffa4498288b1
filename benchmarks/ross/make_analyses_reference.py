"""Generate tests/data/ross_analyses.json from ROSS 3.1.0: log decrements and damping ratios,
non-synchronous FRFs, the undamped critical speed map and API 684 amplification factors on
models built here (damping, cross-coupling).

Runs inside the separate ROSS environment, not rotorjax's:

    /work/ross-venv/bin/python benchmarks/ross/make_analyses_reference.py
    /work/ross-venv/bin/python benchmarks/ross/make_analyses_reference.py --out x.json

Each model is written into the JSON in rotorjax's TOML model format (as a dict), and the same
values build the ROSS rotor (ShaftElement per element, DiskElement, BearingElement). ROSS uses
6 DOF per node; its axial and torsional DOFs are decoupled from the lateral ones, so only
lateral quantities are compared:

* modes: Rotor.run_modal(speed, sparse=False), modes whose shape is "Lateral";
  log_dec = 2 pi zeta / sqrt(1 - zeta^2) as ROSS computes it.
* onset of instability: the lowest speed where the smallest lateral log decrement crosses
  zero, found by this script with brentq on run_modal's log decrements (ROSS has no
  routine for it).
* FRF: Rotor.run_freq_response(speed_range=w, speed=Omega) (fixed spin, excitation sweep),
  freq_resp[out_dof, in_dof, k]; magnitude (m/N) and phase (degrees).
* UCS: Rotor.run_ucs(stiffness_range=(a, b), num=N, num_modes=16): rotor_wn (rad/s), one
  value per x/y pair at rest.
* API 684: the half-power amplification factor computed by this script from ROSS's
  run_unbalance_response on a fine speed grid (ROSS 3.1 has no routine for it): the peak by
  a parabola through the three highest samples, the half-power speeds by linear
  interpolation between samples (as ROSS's former report module did).

Units in the JSON: speeds in rpm, frequencies in Hz, SI elsewhere.
"""

import argparse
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
from quiet_import import quiet_import
from scipy.optimize import brentq

with quiet_import():
    import ross as rs

RPM = np.pi / 30.0
HZ = 1.0 / (2.0 * np.pi)
FIELDS = ("kxx", "kyy", "kxy", "kyx", "cxx", "cyy", "cxy", "cyx")


def overhung(beam="rayleigh", cross=5e5, damping=500.0):
    """A short overhung rotor on two damped, anisotropic bearings; bearing "a" has the
    cross-coupled stiffness kxy = -Q, kyx = +Q that destabilises backward whirl."""
    return {
        "name": f"overhung ({beam})",
        "beam": beam,
        "material": {"steel": {"E": 2.1e11, "rho": 7850.0, "nu": 0.3}},
        "shaft": [{"length": 0.6, "od": 0.05, "id": 0.0, "material": "steel", "elements": 12}],
        "disk": [{"name": "wheel", "at": 0.6, "mass": 15.0, "Id": 0.15, "Ip": 0.28}],
        "bearing": [
            {
                "name": "a",
                "at": 0.0,
                "kxx": 2e7,
                "kyy": 3e7,
                "kxy": -cross,
                "kyx": cross,
                "cxx": damping,
                "cyy": damping,
            },
            {"name": "b", "at": 0.3, "kxx": 2e7, "kyy": 3e7, "cxx": damping, "cyy": damping, "cxy": 50.0, "cyx": -20.0},
        ],
    }


def two_disk(beam="timoshenko", k=5e7, c=2e3):
    """A between-bearings rotor with two disks, isotropic damped bearings (for FRF, UCS, API 684)."""
    return {
        "name": f"two-disk ({beam})",
        "beam": beam,
        "material": {"steel": {"E": 2.11e11, "rho": 7810.0, "nu": 0.3}},
        "shaft": [
            {"length": 0.25, "od": 0.06, "id": 0.0, "material": "steel", "elements": 4},
            {"length": 0.7, "od": 0.05, "id": 0.01, "material": "steel", "elements": 10},
            {"length": 0.25, "od": 0.06, "id": 0.0, "material": "steel", "elements": 4},
        ],
        "disk": [
            {"name": "d1", "at": 0.46, "mass": 25.0, "Id": 0.18, "Ip": 0.33},
            {"name": "d2", "at": 0.81, "mass": 30.0, "Id": 0.2, "Ip": 0.38},
        ],
        "bearing": [
            {"name": "left", "at": 0.0, "kxx": k, "kyy": k, "cxx": c, "cyy": c},
            {"name": "right", "at": 1.2, "kxx": k, "kyy": 1.2 * k, "cxx": c, "cyy": c},
        ],
    }


def node_positions(model):
    z = [0.0]
    for s in model["shaft"]:
        le = s["length"] / s["elements"]
        for _ in range(s["elements"]):
            z.append(z[-1] + le)
    return np.asarray(z)


def node_at(model, at):
    z = node_positions(model)
    i = int(np.argmin(np.abs(z - at)))
    if abs(z[i] - at) > 1e-9:
        raise ValueError(f"no node at {at}")
    return i


def ross_rotor(model, bearings=None):
    """The ROSS rotor of a model dict (optionally with other bearing coefficient dicts)."""
    mat = model["material"]["steel"]
    steel = rs.Material(name="steel_ref", rho=mat["rho"], E=mat["E"], Poisson=mat["nu"])
    shear = model["beam"] == "timoshenko"
    shaft = []
    for s in model["shaft"]:
        le = s["length"] / s["elements"]
        for _ in range(s["elements"]):
            shaft.append(
                rs.ShaftElement(
                    L=le,
                    idl=s.get("id", 0.0),
                    odl=s["od"],
                    material=steel,
                    shear_effects=shear,
                    rotary_inertia=True,
                    gyroscopic=True,
                )
            )
    disks = [
        rs.DiskElement(n=node_at(model, d["at"]), m=d["mass"], Id=d["Id"], Ip=d["Ip"], tag=d["name"])
        for d in model["disk"]
    ]
    bs = []
    for b in bearings if bearings is not None else model["bearing"]:
        coeffs = {f: float(b.get(f, 0.0)) for f in FIELDS}
        bs.append(rs.BearingElement(n=node_at(model, b["at"]), tag=b["name"], **coeffs))
    return rs.Rotor(shaft, disks, bs)


def lateral_modes(rotor, rpm, n):
    modal = rotor.run_modal(rpm * RPM, num_modes=4 * n + 8, sparse=False)
    lat = [i for i, s in enumerate(modal.shapes) if s.mode_type == "Lateral"][:n]
    if len(lat) < n:
        raise RuntimeError(f"only {len(lat)} lateral modes at {rpm} rpm")
    f = lambda a: [float(a[i]) for i in lat]
    return dict(
        rpm=float(rpm),
        frequency_hz=f(modal.wd * HZ),
        damping_ratio=f(modal.damping_ratio),
        log_dec=f(modal.log_dec),
        whirl=[str(modal.whirl_direction()[i]) for i in lat],
    )


def min_log_dec(rotor, rpm, n):
    return min(lateral_modes(rotor, rpm, n)["log_dec"])


def onset(rotor, lo, hi, n, steps):
    grid = np.linspace(lo, hi, steps)
    vals = [min_log_dec(rotor, r, n) for r in grid]
    for a, b, va, vb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
        if va > 0 >= vb:
            return float(brentq(lambda r: min_log_dec(rotor, r, n), a, b, xtol=1e-10, rtol=1e-14))
    return None


def frf(model, rotor, rpm, hz, inp, outs):
    lat = {"x": 0, "y": 1}
    nd = rotor.number_dof
    w = np.asarray(hz) * 2 * np.pi
    res = rotor.run_freq_response(speed_range=w, speed=rpm * RPM)
    i = nd * node_at(model, inp[0]) + lat[inp[1]]
    out = []
    for at, d in outs:
        o = nd * node_at(model, at) + lat[d]
        h = res.freq_resp[o, i, :]
        out.append(
            dict(
                input={"at": inp[0], "direction": inp[1]},
                output={"at": at, "direction": d},
                magnitude=[float(v) for v in np.abs(h)],
                phase_deg=[float(v) for v in np.degrees(np.angle(h))],
            )
        )
    return dict(rpm=float(rpm), hz=[float(v) for v in hz], responses=out)


def ucs(rotor, lo_exp, hi_exp, num):
    res = rotor.run_ucs(stiffness_range=(lo_exp, hi_exp), num=num, num_modes=16)
    return dict(
        call=f"rotor.run_ucs(stiffness_range=({lo_exp}, {hi_exp}), num={num}, num_modes=16)",
        stiffness=[float(v) for v in res.stiffness_log],
        frequency_hz=(np.asarray(res.wn).T * HZ).tolist(),
    )


def half_power_peak(rpm, amp, k):
    """Vertex (speed, value) of the parabola through samples k - 1, k, k + 1."""
    x0, x1, x2 = rpm[k - 1 : k + 2]
    y0, y1, y2 = amp[k - 1 : k + 2]
    d0, d2 = x0 - x1, x2 - x1
    s0, s2 = (y0 - y1) / d0, (y2 - y1) / d2
    c = (s2 - s0) / (d2 - d0)
    b = s0 - c * d0
    return x1 - b / (2 * c), y1 - b * b / (4 * c)


def half_power(rpm, amp, k):
    """Parabolic peak at sample k and linear-interpolated half-power speeds."""
    peak_rpm, peak = half_power_peak(rpm, amp, k)
    hp = peak / np.sqrt(2.0)
    j = k
    while amp[j] >= hp:
        j -= 1
    n1 = rpm[j] + (hp - amp[j]) * (rpm[j + 1] - rpm[j]) / (amp[j + 1] - amp[j])
    j = k
    while amp[j] >= hp:
        j += 1
    n2 = rpm[j - 1] + (hp - amp[j - 1]) * (rpm[j] - rpm[j - 1]) / (amp[j] - amp[j - 1])
    return dict(
        peak_rpm=float(peak_rpm), peak_m=float(peak), n1_rpm=float(n1), n2_rpm=float(n2), af=float(peak_rpm / (n2 - n1))
    )


def api684(model, rotor, unbalance, probe, rpm):
    nd = rotor.number_dof
    node = node_at(model, unbalance[0])
    p = node_at(model, probe)

    def amplitude(speeds_rpm):
        amp = []
        for chunk in np.array_split(np.asarray(speeds_rpm) * RPM, max(1, len(speeds_rpm) // 200)):
            res = rotor.run_unbalance_response(  # ROSS keeps ndof^2 values per speed: chunks
                node=[node], unbalance_magnitude=[unbalance[1]], unbalance_phase=[unbalance[2]], speed_range=chunk
            )
            amp.append(np.abs(res.forced_resp[nd * p + 0, :]))  # x displacement amplitude at the probe
        return np.concatenate(amp)

    amp = amplitude(rpm)
    coarse = [half_power(rpm, amp, k) for k in range(1, len(rpm) - 1) if amp[k] > amp[k - 1] and amp[k] >= amp[k + 1]]
    peaks = []
    for c in coarse:
        # refine each feature on a local grid of 401 speeds (spacing 2.5 mrpm around the peak, 1 mrpm
        # around the half-power speeds), so the interpolation error is far below the grid's
        local = np.linspace(c["peak_rpm"] - 0.5, c["peak_rpm"] + 0.5, 401)
        a = amplitude(local)
        pk = half_power_peak(local, a, int(np.argmax(a)))
        hp = pk[1] / np.sqrt(2.0)
        ends = []
        for n in (c["n1_rpm"], c["n2_rpm"]):
            g = np.linspace(n - 0.2, n + 0.2, 401)
            a = amplitude(g)
            j = int(np.nonzero(np.diff(np.sign(a - hp)))[0][0])
            ends.append(float(g[j] + (hp - a[j]) * (g[j + 1] - g[j]) / (a[j + 1] - a[j])))
        peaks.append(
            dict(
                peak_rpm=float(pk[0]),
                peak_m=float(pk[1]),
                n1_rpm=ends[0],
                n2_rpm=ends[1],
                af=float(pk[0] / (ends[1] - ends[0])),
                coarse=c,
            )
        )
    return dict(
        unbalance={"at": unbalance[0], "kg_m": unbalance[1], "phase_deg": unbalance[2]},
        probe=probe,
        of="x",
        rpm_grid=[float(rpm[0]), float(rpm[-1]), len(rpm)],
        refinement=(
            "peak: parabola on 401 speeds over +-0.5 rpm; half-power speeds: linear on 401 speeds over +-0.2 rpm"
        ),
        peaks=peaks,
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[2] / "tests" / "data" / "ross_analyses.json"))
    args = ap.parse_args()
    t0 = time.perf_counter()
    models = {
        "overhung": overhung("rayleigh"),
        "overhung_timoshenko": overhung("timoshenko"),
        "two_disk": two_disk(),
        "two_disk_soft": two_disk(k=1e7, c=1.5e4),
    }
    rotors = {k: ross_rotor(m) for k, m in models.items()}
    stability = {}
    for key in ("overhung", "overhung_timoshenko"):
        stability[key] = dict(
            modes=[lateral_modes(rotors[key], r, 6) for r in (0.0, 3000.0, 9000.0, 15000.0)],
            onset_rpm=onset(rotors[key], 0.0, 20000.0, 4, 41),
            onset_search=(
                "lowest crossing of the smallest of the 4 lowest lateral log decs, 0-20000 rpm grid of 41, brentq"
            ),
        )
    stability["two_disk"] = dict(modes=[lateral_modes(rotors["two_disk"], r, 6) for r in (0.0, 6000.0)])
    frfs = {
        "overhung": frf(
            models["overhung"],
            rotors["overhung"],
            6000.0,
            np.linspace(5.0, 400.0, 80),
            (0.6, "x"),
            [(0.6, "x"), (0.6, "y"), (0.0, "y"), (0.3, "x")],
        ),
        "two_disk": frf(
            models["two_disk"],
            rotors["two_disk"],
            3000.0,
            np.linspace(1.0, 300.0, 120),
            (0.46, "y"),
            [(0.46, "y"), (0.81, "x"), (1.2, "y")],
        ),
    }
    ucs_ref = {"two_disk": ucs(rotors["two_disk"], 6, 10, 9), "overhung": ucs(rotors["overhung"], 6, 9, 7)}
    api = {
        "two_disk_soft": api684(
            models["two_disk_soft"],
            rotors["two_disk_soft"],
            (0.46, 1e-4, 0.0),
            0.46,
            np.linspace(300.0, 12000.0, 11701),
        )
    }
    data = dict(
        generator="benchmarks/ross/make_analyses_reference.py",
        ross_version=rs.__version__,
        python=platform.python_version(),
        numpy=np.__version__,
        scipy=scipy.__version__,
        models=models,
        stability=stability,
        frf=frfs,
        ucs=ucs_ref,
        api684=api,
        wall_s=time.perf_counter() - t0,
    )
    Path(args.out).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.out} in {data['wall_s']:.1f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
