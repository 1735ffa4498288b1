"""Write the synthetic example measurements of identify/data/ (run: python3 identify/data/make_examples.py).

The "machine" is a hidden truth: the damped ACWW model (acww1000_damped.toml) with

    upper bearing  kxx = 3.0e7 N/m, kyy = 1.0e8 N/m   (a housing softer in x)
    lower bearing  kxx = kyy = 5.0e7 N/m
    damping        cxx = cyy = 3000 N s/m at both bearings
    unbalance      0.01 kg m at the separator (z = 1.2 m), phase 40 degrees

Measurements (every file `rpm,amplitude,phase_deg` or `hz,real,imag`), seeded noise:

* runup_disp_x.csv, runup_disp_y.csv: a proximity probe pair at the upper bearing
  (z = 0.15 m), 1X displacement (m, zero-to-peak) and phase over a run-up 100..2800 rpm in
  10 rpm steps (271 speeds);
* runup_vel_x.csv, runup_vel_y.csv: velocity pickups on the upper bearing housing (the
  model has no housing mass, so the housing moves with the journal), m/s, same speeds;
* impact_frf.csv: an impact test of the stopped rotor, hammer at the separator in x, an
  accelerometer there in x: accelerance (m/s^2 per N) 1..40 Hz in 0.25 Hz steps.

Noise: amplitude x exp(0.02 e) (2 % relative), phase + 2 e degrees, e standard normal, seed
20260; the FRF's real and imaginary parts x (1 + 0.02 e) each. The curves come from
`rotorjax.unbalance_response` (the library's dense solve), not from the solver the fit uses.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

import rotorjax as rj  # noqa: E402

TRUTH = {
    "bearing.upper.kxx": 3.0e7,
    "bearing.upper.kyy": 1.0e8,
    "bearing.lower.kxx": 5.0e7,
    "bearing.lower.kyy": 5.0e7,
    "bearing.upper.cxx": 3.0e3,
    "bearing.upper.cyy": 3.0e3,
    "bearing.lower.cxx": 3.0e3,
    "bearing.lower.cyy": 3.0e3,
}
UNBALANCE = (1.2, 0.01, 40.0)  # at m, kg m, phase deg
#: the hidden truth as the run-up study (identify/acww1000_runup.toml) fits it: its parameter
#: paths (links: lower kyy = kxx, every damping = upper cxx) and the unbalance "separator"
FITTED = {
    "bearing.upper.kxx": TRUTH["bearing.upper.kxx"],
    "bearing.upper.kyy": TRUTH["bearing.upper.kyy"],
    "bearing.lower.kxx": TRUTH["bearing.lower.kxx"],
    "bearing.upper.cxx": TRUTH["bearing.upper.cxx"],
    "unbalance.separator.kg_m": UNBALANCE[1],
    "unbalance.separator.phase_deg": UNBALANCE[2],
}
RPM = np.arange(100.0, 2801.0, 10.0)  # 271 speeds
PROBE = 0.15
SEED = 20260
AMPLITUDE_NOISE = 0.02
PHASE_NOISE_DEG = 2.0


def truth_rotor(values=None):
    rotor = rj.load_model(str(HERE / "acww1000_damped.toml"))
    return rj.replace_values(rotor, dict(TRUTH if values is None else values))


def runup(rotor, unbalance, rpm, probe, direction, quantity):
    """(amplitude, phase_deg) of the 1X response (rotorjax.unbalance_response)."""
    r = rj.unbalance_response(rotor, [tuple(u) for u in unbalance], rpm)
    amplitude = np.asarray(r.amplitude(probe, direction, kind=quantity))
    return amplitude, np.asarray(r.phase_deg(probe, direction, kind=quantity))


def noisy(amplitude, phase_deg, rng, rel=AMPLITUDE_NOISE, deg=PHASE_NOISE_DEG):
    a = amplitude * np.exp(rel * rng.standard_normal(amplitude.shape))
    p = phase_deg + deg * rng.standard_normal(phase_deg.shape)
    return a, (p + 180.0) % 360.0 - 180.0


def write_curve(path, rpm, amplitude, phase_deg=None, *, fmt="%.10g"):
    """A run-up curve file `rpm,amplitude[,phase_deg]`."""
    cols = [rpm, amplitude] + ([phase_deg] if phase_deg is not None else [])
    header = "rpm,amplitude" + (",phase_deg" if phase_deg is not None else "")
    np.savetxt(path, np.column_stack(cols), delimiter=",", header=header, comments="", fmt=fmt)


def write_frf(path, hz, H, *, fmt="%.10g"):
    """An FRF file `hz,real,imag` of the complex H per frequency."""
    H = np.asarray(H)
    np.savetxt(path, np.column_stack([hz, H.real, H.imag]), delimiter=",", header="hz,real,imag", comments="", fmt=fmt)


def receptance(rotor, hz, at_in, dir_in, at_out, dir_out, rpm=0.0):
    """H(w) = (K - w^2 M + i w (C + Omega G))^-1 entry (m/N), dense numpy."""
    s = rj.assembly.assemble(rotor)
    K, M, C, G = (np.asarray(x) for x in (s.K, s.M, s.C, s.G))
    pos = np.asarray(rotor.node_positions())
    n1 = rotor.plane_size
    dof = lambda at, d: 2 * int(np.argmin(np.abs(pos - at))) + (0 if d == "x" else n1)
    i, j = dof(at_in, dir_in), dof(at_out, dir_out)
    spin = rpm * np.pi / 30.0
    out = []
    for w in 2 * np.pi * np.asarray(hz):
        D = K - w**2 * M + 1j * w * (C + spin * G)
        e = np.zeros(K.shape[0], complex)
        e[i] = 1.0
        out.append(np.linalg.solve(D, e)[j])
    return np.asarray(out)


def main():
    rng = np.random.default_rng(SEED)
    rotor = truth_rotor()
    for quantity, tag in (("displacement", "disp"), ("velocity", "vel")):
        for d in ("x", "y"):
            a, p = runup(rotor, [UNBALANCE], RPM, PROBE, d, quantity)
            a, p = noisy(a, p, rng)
            write_curve(HERE / f"runup_{tag}_{d}.csv", RPM, a, p)
    hz = np.arange(1.0, 40.001, 0.25)
    w = 2 * np.pi * hz
    H = -(w**2) * receptance(rotor, hz, 1.2, "x", 1.2, "x")
    H = H.real * (1 + AMPLITUDE_NOISE * rng.standard_normal(H.shape)) + 1j * H.imag * (
        1 + AMPLITUDE_NOISE * rng.standard_normal(H.shape)
    )
    write_frf(HERE / "impact_frf.csv", hz, H)
    print(f"wrote 4 run-up curves ({RPM.size} speeds) and impact_frf.csv ({hz.size} lines) into {HERE}")


if __name__ == "__main__":
    main()
