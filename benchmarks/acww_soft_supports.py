#!/usr/bin/env python3
"""The soft-support reading of the ACWW 1000 run-up (not a test): 1X velocity run-up peaks in the
10-30 Hz band of the examples in identify/acww1000_rigid_supports.toml's header (the main job,
identify/acww1000.toml, fits this reading).

    python benchmarks/acww_soft_supports.py

Prints, per example and loss factor eta (bearing damping c = eta k / (2 pi 20 Hz)), the in-band
(>= 10 Hz of rotation) local maxima of |Omega X| (mm/s) at the bearings, largest first, for
0.01 kg m of unbalance at the separator, and the 1X critical speeds (Hz, whirl +1/-1) below 40 Hz.
"""

import os

# BLAS single-threaded, as the ROSS side and the `rotorjax` command: on 2 shared cores
# OpenBLAS threads slow the small solves of these models by 10-100x (set before numpy loads)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

import rotorjax as rj
from rotorjax.model import replace_values

r = rj.load_model("acww1000")
ETAS = (0.01, 0.03, 0.06)
cases = {
    "A": dict(ux=1.9e5, uy=2.0e5, lx=1.1e6, ly=2.9e5, Id=23.2, Ip=25.9),
    "B": dict(ux=4.5e5, uy=2.2e8, lx=1.35e6, ly=6.7e5, Id=23.2, Ip=25.9),
}
f = np.linspace(0.5, 30.0, 2951)  # rotation Hz
for name, c in cases.items():
    for eta in ETAS:
        w = 2 * np.pi * 20.0
        vals = {
            "bearing.upper.kxx": c["ux"],
            "bearing.upper.kyy": c["uy"],
            "bearing.lower.kxx": c["lx"],
            "bearing.lower.kyy": c["ly"],
            "disk.separator.Id": c["Id"],
            "disk.separator.Ip": c["Ip"],
            "bearing.upper.cxx": eta * c["ux"] / w,
            "bearing.upper.cyy": eta * c["uy"] / w,
            "bearing.lower.cxx": eta * c["lx"] / w,
            "bearing.lower.cyy": eta * c["ly"] / w,
        }
        m = replace_values(r, vals)
        res = rj.unbalance_response(m, (1.2, 0.01, 0.0), f * 60)
        for probe in (0.15, 0.45):
            for d in ("x", "y"):
                v = np.asarray(res.amplitude(probe, d, kind="velocity"))
                pk = [i for i in range(1, len(f) - 1) if v[i] > v[i - 1] and v[i] >= v[i + 1]]
                inb = sorted([i for i in pk if f[i] >= 10], key=lambda i: -v[i])
                allp = sorted(pk, key=lambda i: -v[i])
                print(
                    name,
                    eta,
                    probe,
                    d,
                    "in-band peaks (Hz, mm/s):",
                    [(round(float(f[i]), 2), round(float(v[i]) * 1e3, 1)) for i in inb[:4]],
                    flush=True,
                )
        md = rj.modes(m, 0.0, count=8)
        print(name, eta, "rest modes Hz", np.round(np.asarray(md.frequency_hz), 2))
        cs = rj.critical_speeds(m, order=1.0, max_rpm=2400)
        hz = np.asarray(cs.rpm) / 60
        print(
            name,
            eta,
            "1X criticals Hz",
            [round(float(x), 2) for x in hz[hz < 40]],
            [int(w) for w in np.asarray(cs.whirl)[hz < 40]],
            flush=True,
        )
