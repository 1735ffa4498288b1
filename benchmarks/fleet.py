#!/usr/bin/env python3
"""A synthetic fleet of the real run-up template, fitted by `rotorjax.identify.fleet` (local
engine) against `rotorjax identify` once per record.

    python benchmarks/fleet.py [--machines 200] [--records 2] [--baseline 10] [--out FILE]

The template is identify/acww1000_runup.toml (six fitted values from two 271-point curves)
with its measurement files replaced by {record.x} / {record.y} (a copy in a temporary
folder). `synthetic_fleet` writes `--machines` x `--records` records (seed 0): values around
the example's truth (10 % log-normal scatter, unbalance phases anywhere), one support value of
20 % of the machines drifting by 10-25 % at the second record, the template's noise.

Measured: the flags (every drifting machine flagged? how many others?), the fleet's wall time
(the reference search, compilation and every batch: the whole call), and for a subsample of
`--baseline` records (evenly spread over the fleet) a whole `rotorjax identify` process per
record (interpreter start to exit, its compilation cache off: each process is what a loop of
`rotorjax identify` over the records costs): its wall time, extrapolated to every record (the
mean per record x records: an extrapolation, not a measurement of the whole loop), and the
recovery error, |fleet value - single fit| / single fit's std, per parameter. Writes
benchmarks/results/fleet.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the `rotorjax` command: 2 shared cores

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

from rotorjax.identify._fleet import fleet  # noqa: E402
from rotorjax.identify._fleet_synthetic import synthetic_fleet  # noqa: E402

TEMPLATE = ROOT / "identify" / "acww1000_runup.toml"
#: the example's truth (identify/data/make_examples.py): the fleet's nominal design
NOMINAL = {
    "bearing.upper.kxx": 3e7,
    "bearing.upper.kyy": 1e8,
    "bearing.lower.kxx": 5e7,
    "bearing.upper.cxx": 3000.0,
    "unbalance.separator.kg_m": 0.01,
}


def templated(folder: Path) -> Path:
    text = TEMPLATE.read_text()
    text = text.replace('file = "data/runup_disp_x.csv"', 'file = "{record.x}"')
    text = text.replace('file = "data/runup_disp_y.csv"', 'file = "{record.y}"')
    text = text.replace(
        'model = "data/acww1000_damped.toml"', f'model = "{TEMPLATE.parent / "data/acww1000_damped.toml"}"'
    )
    assert text.count("{record.") == 2
    p = folder / "acww1000_runup_fleet.toml"
    p.write_text(text)
    return p


def single_study(template: Path, base: Path, rec: dict, folder: Path, k: int) -> Path:
    text = template.read_text().replace("{record.x}", str(base / rec["x"])).replace("{record.y}", str(base / rec["y"]))
    p = folder / f"single_{k}.toml"
    p.write_text(text)
    return p


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--machines", type=int, default=200)
    ap.add_argument("--records", type=int, default=2)
    ap.add_argument("--baseline", type=int, default=10)
    ap.add_argument("--chunk", type=int, default=16)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "fleet.json"))
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="fleet_bench_"))
    template = templated(tmp)
    t = time.perf_counter()
    sf = synthetic_fleet(template, tmp / "fleet", machines=a.machines, records=a.records, seed=0, nominal=NOMINAL)
    synth_s = time.perf_counter() - t
    print(f"synthetic fleet: {a.machines} x {a.records} records in {synth_s:.0f} s", flush=True)
    load0 = os.getloadavg()[0]
    t, c = time.perf_counter(), time.process_time()
    fl = fleet(sf.manifest, chunk=a.chunk, quiet=False)
    fleet_s, fleet_cpu = time.perf_counter() - t, time.process_time() - c
    n_rec = len(fl.records)
    flagged, drifters = set(fl.flagged), set(sf.drifting)
    others = a.machines - len(drifters)
    hits, false = len(flagged & drifters), len(flagged - drifters)
    print(f"fleet: {fleet_s:.0f} s; flagged {hits}/{len(drifters)}, false {false}/{others}", flush=True)

    # truth recovery over the whole fleet (|value - truth| / std)
    zt = []
    for m in fl.machines:
        for r in m.records:
            if not r.failed:
                zt.append((np.asarray(r.values) - np.asarray(sf.truth[m.name][r.index])) / np.asarray(r.std))
    zt = np.asarray(zt)

    def result(base_runs):
        per_record = float(np.mean([r["wall_s"] for r in base_runs])) if base_runs else float("nan")
        errs = [max(r["error_in_std"].values()) for r in base_runs if "error_in_std" in r]
        return {
            "what": "synthetic fleet of identify/acww1000_runup.toml (6 values, 2 x 271-point curves), local engine",
            "machine": {
                "platform": platform.platform(),
                "cpus": os.cpu_count(),
                "python": platform.python_version(),
                "jax": jax.__version__,
            },
            "when_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
            "machines": a.machines,
            "records": n_rec,
            "chunk": a.chunk,
            "drifting": len(drifters),
            "flagged_drifting": len(flagged & drifters),
            "false_flags": len(flagged - drifters),
            "false_flag_fraction": len(flagged - drifters) / max(others, 1),
            "missed": sorted(drifters - flagged),
            "converged": sum(r.converged for r in fl.records),
            "searched": sum(r.searched for r in fl.records),
            "truth_z_rms": float(np.sqrt(np.mean(zt**2))) if zt.size else None,
            "truth_z_max": float(np.max(np.abs(zt))) if zt.size else None,
            "fleet_wall_s": fleet_s,
            "fleet_cpu_s": fleet_cpu,
            "fleet_per_record_s": fleet_s / n_rec,
            "load_1min_before": load0,
            "baseline": {
                "how": "whole `rotorjax identify STUDY --json F --quiet` processes, compilation cache off, on a spread "
                "subsample of the records; per record = their mean; the loop over every record is extrapolated",
                "records_run": len(base_runs),
                "per_record_s": per_record,
                "extrapolated_all_records_s": per_record * n_rec,
                "runs": base_runs,
            },
            "recovery_max_error_in_std": max(errs) if errs else None,
            "throughput_ratio": per_record * n_rec / fleet_s,
        }

    def save(base_runs):
        Path(a.out).write_text(json.dumps(result(base_runs), indent=2) + "\n")

    save([])
    # the per-record baseline: whole `rotorjax identify` processes on a spread subsample
    tables = __import__("tomllib").loads(sf.manifest.read_text())
    recs = [(m["name"], k, r) for m in tables["machine"] for k, r in enumerate(m["records"])]
    pick = np.linspace(0, len(recs) - 1, min(a.baseline, len(recs))).round().astype(int)
    by = {m.name: m for m in fl.machines}
    base_runs = []
    env = dict(os.environ, ROTORJAX_CACHE_DIR="off", PYTHONPATH=str(ROOT))
    for j, i in enumerate(pick):
        name, k, rec = recs[i]
        study = single_study(template, sf.manifest.parent, rec, tmp, j)
        js = tmp / f"single_{j}.json"
        t = time.perf_counter()
        p = subprocess.run(
            [sys.executable, "-m", "rotorjax", "identify", str(study), "--json", str(js), "--quiet"],
            env=env,
            capture_output=True,
            text=True,
        )
        wall = time.perf_counter() - t
        doc = json.loads(js.read_text()) if js.exists() else None
        got = by[name].records[k]
        row = {"machine": name, "record": k, "wall_s": wall, "exit": p.returncode, "load_1min": os.getloadavg()[0]}
        if doc is not None:
            single = doc["parameters"]
            row["error_in_std"] = {
                path: abs(got.values[n] - single[path]["value"]) / single[path]["std"]
                for n, path in enumerate(fl.paths)
            }
            row["single_converged"] = doc["converged"]
            row["fleet_converged"] = got.converged
        base_runs.append(row)
        print(f"baseline {j + 1}/{len(pick)}: {wall:.0f} s, exit {p.returncode}", flush=True)
        save(base_runs)
    print(json.dumps({k: v for k, v in result(base_runs).items() if k != "baseline"}, indent=1))


if __name__ == "__main__":
    main()
