"""Time ROSS's run_campbell on a model with speed-dependent bearings (ROSS venv).

    /work/ross-venv/bin/python benchmarks/ross/ross_campbell_tables.py MODEL.json --speeds 20 --repeat 3

MODEL.json is a rotorjax model dict (the TOML format), built into a ROSS Rotor by
`make_machines_reference.build_ross` (speed tables as BearingElement frequency= tables, which
run_campbell evaluates synchronously at each speed). Prints one JSON line: the best of
--repeat timings of rotor.run_campbell(speeds, frequencies=F) over --speeds speeds in
0..--max-rpm (a fresh Rotor per repeat: ROSS caches run_modal per rotor), the per-speed
figure, the load average and the last speed's frequencies.
"""

import argparse
import json
import os
import time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np
from make_machines_reference import build_ross, rs

RPM = np.pi / 30.0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("model")
    ap.add_argument("--speeds", type=int, default=20)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--frequencies", type=int, default=6)
    ap.add_argument("--max-rpm", type=float, default=3000.0)
    args = ap.parse_args()
    with open(args.model) as fh:
        data = json.load(fh)
    speeds = np.linspace(0.0, args.max_rpm, args.speeds) * RPM
    build_ross(data).run_modal(0.0, num_modes=2 * (args.frequencies + 2))  # numba warm-up
    times = []
    load = [os.getloadavg()]
    for _ in range(args.repeat):
        # a fresh Rotor each time: ROSS caches run_modal per rotor and speed (methodtools
        # lru_cache), so a repeated run_campbell on one rotor returns in ~1% of the time
        rotor = build_ross(data)
        t = time.perf_counter()
        camp = rotor.run_campbell(speeds, frequencies=args.frequencies)
        times.append(time.perf_counter() - t)
    load.append(os.getloadavg())
    best = min(times)
    print(
        json.dumps(
            dict(
                ross_version=rs.__version__,
                speeds=args.speeds,
                repeat=args.repeat,
                campbell_s=times,
                campbell_best_s=best,
                campbell_per_speed_s=best / args.speeds,
                loadavg=load,
                last_speed_wd_hz=[float(v) for v in np.asarray(camp.wd[-1]) / (2 * np.pi)],
            )
        )
    )


if __name__ == "__main__":
    main()
