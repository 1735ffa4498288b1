#!/usr/bin/env python3
"""Test design against random designs on seeded synthetic studies, and the design's speed over
100+ candidates of the main job (issue 22's "Done when").

    python benchmarks/design_vs_random.py [--studies 20] [--seed 0] [--random 20] [--no-speed] [--out FILE]

Synthetic studies (`make_study`): the ACWW geometry with few elements (`small_model`), its four
support stiffnesses and the separator's inertias drawn from the seed (the truth, which is also
the estimate: the existing measurement, the first rest frequency, is computed from it and the
fit starts there), 3 to 6 of these six values fitted, and a candidate set drawn from the seed:
some rest frequencies (cost 0.5), some frequencies at 1800 rpm (cost 1), 1 to 3 run-up curves
at a probe (velocity, with or without phase; cost 2 or 3: a run with a pickup). Per study the
greedy design without a budget (the smallest set that determines what the candidates can
determine, cost c*) and with the budgets c*/4, c*/2 and 3 c*/4 where a candidate fits
(`rotorjax.identify.with_budget`: the same information, no new Jacobian). Each chosen design
(cost c) is compared with `--random` random designs of cost at most c (candidates in a random
order, each taken while the cost allows): the parameters each determines
(`rotorjax.identify.determined_by`, the identification report's test). The claim: the chosen
design determines at least as many as the best random one, in every case.

Speed (`--no-speed` skips it): `rotorjax design identify/acww1000.toml --candidates
benchmarks/data/acww1000_candidates_123.toml --json FILE --quiet` as a whole cold process
(empty compilation cache directory), and the same work in a fresh process timed inside
(`--speed-child`): the study's fit (`identify`, which `design` runs first) and the design from
it (the candidates' Jacobian and the greedy choice). Target: under 30 s for the design call.

Writes benchmarks/results/design_vs_random.json (`--speed-only`: adds the speed figure to it).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# BLAS single-threaded, as the `rotorjax` command (set before numpy loads)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import rotorjax as rj  # noqa: E402
import rotorjax.identify as rid  # noqa: E402
from rotorjax.model import replace_values  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "design_vs_random.json"
SPEED_STUDY = "identify/acww1000.toml"
SPEED_CANDIDATES = "benchmarks/data/acww1000_candidates_123.toml"
#: the six values a study may fit: (path, lower, upper, truth range)
VALUES = [
    ("bearing.upper.kxx", 1e5, 1e8, (3e5, 1e7)),
    ("bearing.upper.kyy", 1e5, 1e8, (3e5, 1e7)),
    ("bearing.lower.kxx", 1e5, 1e8, (3e5, 1e7)),
    ("bearing.lower.kyy", 1e5, 1e8, (3e5, 1e7)),
    ("disk.separator.Id", 15.96, 23.94, (17.0, 22.9)),
    ("disk.separator.Ip", 19.864, 29.796, (21.1, 28.5)),
]
#: budgets compared besides the smallest complete design's cost c*: these fractions of c*
BUDGET_FRACTIONS = (0.25, 0.5, 0.75)
#: probes of the run-up curves: the small model's nodes
PROBES = (0.0, 0.15, 0.45, 0.825, 1.2)


def small_model():
    """The ACWW geometry (bearings at 0.15 and 0.45 m, separator at 1.2 m, 4 elements), damped
    supports (100 N s/m, so that run-up curves have finite peaks)."""
    shaft = [(0.15, 1), (0.30, 1), (0.75, 2)]
    return rj.rotor_from_dict(
        {
            "name": "small ACWW",
            "beam": "rayleigh",
            "material": {"steel": {"E": 2.1e11, "rho": 7850.0, "nu": 0.3}},
            "shaft": [{"length": a, "od": 0.07, "material": "steel", "elements": n} for a, n in shaft],
            "disk": [
                {"name": "coupling", "at": 0.0, "mass": 20.43, "Id": 0.1491, "Ip": 0.2808},
                {"name": "separator", "at": 1.2, "mass": 202.6, "Id": 19.95, "Ip": 24.83},
            ],
            "bearing": [
                {"name": n, "at": a, "kxx": 1e6, "kyy": 1e6, "cxx": 100.0, "cyy": 100.0}
                for n, a in (("upper", 0.15), ("lower", 0.45))
            ],
        }
    )


def make_study(seed: int):
    """(study, candidates dict, truth) of synthetic study `seed` (see the module docstring)."""
    rng = np.random.default_rng(seed)
    truth = {}
    for path, _lo, _hi, (a, b) in VALUES:
        truth[path] = float(np.exp(rng.uniform(np.log(a), np.log(b))))
    rotor = replace_values(small_model(), truth)
    fitted = sorted(rng.choice(len(VALUES), size=int(rng.integers(3, len(VALUES) + 1)), replace=False))
    f1 = float(np.asarray(rj.modes(rotor, 0.0, count=2, reduction="full").frequency_hz)[0])
    study = rid.Study(
        source=f"synthetic design study {seed}",
        rotor=rotor,
        model="small ACWW",
        measurements=(rid.natural_frequency(f1, 0.05, rpm=0.0, mode=1, name="rest mode 1"),),
        parameters=tuple(
            rid.Parameter(VALUES[i][0], VALUES[i][1], VALUES[i][2], "log", initial=truth[VALUES[i][0]]) for i in fitted
        ),
        options=rid.FitOptions(max_iterations=30),
        starts=1,
        family=False,
        unbalances=(("separator", 1.2, 0.01, 0.0),),
    )
    modes = np.arange(1, 7)
    cands = [
        {"kind": "natural_frequency", "rpm": 0.0, "sigma_hz": 0.05, "cost": 0.5,
         "mode": sorted(int(m) for m in rng.choice(modes, size=int(rng.integers(2, 6)), replace=False))},
        {"kind": "natural_frequency", "rpm": 1800.0, "sigma_hz": 0.05, "cost": 1.0,
         "mode": sorted(int(m) for m in rng.choice(modes, size=int(rng.integers(1, 5)), replace=False))},
    ]  # fmt: skip
    spots = [(p, d) for p in PROBES for d in ("x", "y")]
    for k in rng.choice(len(spots), size=int(rng.integers(1, 4)), replace=False):
        c = {"kind": "response_curve", "probe": spots[k][0], "direction": spots[k][1], "quantity": "velocity",
             "rpm": "300:1800:31", "sigma_rel": 0.05, "cost": float(rng.choice([2.0, 3.0]))}  # fmt: skip
        if rng.uniform() < 0.5:
            c["sigma_phase_deg"] = 5.0
        cands.append(c)
    return study, {"candidate": cands}, {VALUES[i][0]: truth[VALUES[i][0]] for i in fitted}


def random_designs(d, cost: float, n: int, rng) -> list:
    """`n` random designs of cost <= `cost`: the candidates in a random order, each taken while
    the cost allows. Returns [(determined count, cost, indices)]."""
    costs = np.array([c.cost for c in d.candidates])
    out = []
    for _ in range(n):
        chosen, spent = [], 0.0
        for k in rng.permutation(len(costs)):
            if spent + costs[k] <= cost * (1 + 1e-12):
                chosen.append(int(k))
                spent += costs[k]
        out.append((int(rid.determined_by(d, chosen).sum()), float(spent), chosen))
    return out


def compare(d, n_random: int, rng) -> dict:
    """The chosen design `d` against `n_random` random designs of at most its cost."""
    rand = random_designs(d, d.cost, n_random, rng)
    best = max(rand, key=lambda r: (r[0], -r[1]))
    n = int(d.determined.sum())
    return {
        "budget": d.budget,
        "chosen": list(d.chosen),
        "cost": d.cost,
        "determined": n,
        "best_random_determined": best[0],
        "best_random_cost": best[1],
        "random_determined": [r[0] for r in rand],
        "random_costs": [r[1] for r in rand],
        "at_least_as_many": n >= best[0],
    }


def study_row(seed: int, n_random: int) -> dict:
    t0 = time.perf_counter()
    study, cands_doc, truth = make_study(seed)
    cands = rid.candidates_from_dict(cands_doc, study, source=f"study {seed} candidates")
    ident = rid.identify(study, quiet=True)
    t1 = time.perf_counter()
    d = rid.design(study, cands, identification=ident)
    t2 = time.perf_counter()
    rng = np.random.default_rng(10_000 + seed)
    low = min(c.cost for c in cands)
    budgets = sorted({round(d.cost * f, 6) for f in BUDGET_FRACTIONS if d.cost * f >= low})
    designs = [d] + [rid.with_budget(d, b) for b in budgets]
    cases = [compare(x, n_random, rng) for x in designs]
    t3 = time.perf_counter()
    est = dict(zip(d.paths, d.values.tolist()))
    return {
        "seed": seed,
        "fitted": list(truth),
        "truth": truth,
        "estimate_vs_truth": max(abs(est[p] / truth[p] - 1) for p in truth),
        "candidates": len(cands),
        "candidate_costs": [c.cost for c in cands],
        "determinable": int(rid.determined_by(d, range(len(cands))).sum()),
        "message": d.message,
        "cases": cases,
        "wall_s": {
            "identify": round(t1 - t0, 2),
            "design": round(t2 - t1, 2),
            "compare": round(t3 - t2, 3),
            "total": round(t3 - t0, 2),
        },
    }


def speed_child() -> dict:
    """In a fresh process: the main job's design over the 123 candidates, timed inside."""
    t0 = time.perf_counter()
    import dataclasses

    study = rid.load_study(ROOT / SPEED_STUDY)
    cands = rid.load_candidates(ROOT / SPEED_CANDIDATES, study)
    t1, c1 = time.perf_counter(), time.process_time()
    ident = rid.identify(dataclasses.replace(study, family=False), quiet=True)
    t2, c2 = time.perf_counter(), time.process_time()
    d = rid.design(study, cands, identification=ident)
    t3, c3 = time.perf_counter(), time.process_time()
    return {
        "candidates": len(cands),
        "parameters": len(d.paths),
        "message": d.message,
        "chosen": [f"{d.candidates[k].entry['name']}: {d.candidates[k].measurement.describe()}" for k in d.chosen],
        "load_s": round(t1 - t0, 2),
        "identify_s": round(t2 - t1, 2),
        "design_from_identification_s": round(t3 - t2, 2),
        "design_call_s": round(t3 - t1, 2),
        "cpu_s": {"identify": round(c2 - c1, 2), "design_from_identification": round(c3 - c2, 2)},
    }


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def speed() -> dict:
    """The whole cold `rotorjax design` process, and a fresh process timed inside."""
    out = {"study": SPEED_STUDY, "candidates_file": SPEED_CANDIDATES, "target_s": 30.0}
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "rotorjax.cli", "design", SPEED_STUDY, "--candidates", SPEED_CANDIDATES,
               "--json", str(Path(tmp) / "d.json"), "--quiet"]  # fmt: skip
        load = os.getloadavg()[0]
        cpu0 = _children_cpu()
        t = time.perf_counter()
        rc = subprocess.run(cmd, cwd=ROOT, env=dict(env, ROTORJAX_CACHE_DIR=str(Path(tmp) / "cache")),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)  # fmt: skip
        out["process"] = {
            "command": " ".join(["rotorjax", *cmd[3:-3], "--json", "FILE", "--quiet"]),
            "wall_s": round(time.perf_counter() - t, 2),
            "cpu_s": round(_children_cpu() - cpu0, 2),
            "exit_code": rc.returncode,
            "stderr_tail": rc.stderr[-300:],
            "load_1min": [round(load, 2), round(os.getloadavg()[0], 2)],
        }
        load = os.getloadavg()[0]
        cpu0 = _children_cpu()
        t = time.perf_counter()
        child = subprocess.run([sys.executable, __file__, "--speed-child"], cwd=ROOT, capture_output=True, text=True,
                               env=dict(env, ROTORJAX_CACHE_DIR="off"))  # fmt: skip
        wall = time.perf_counter() - t
        lines = child.stdout.strip().splitlines()
        inside = json.loads(lines[-1]) if child.returncode == 0 and lines else {"error": child.stderr[-500:]}
        out["in_process"] = dict(inside, process_wall_s=round(wall, 2), process_cpu_s=round(_children_cpu() - cpu0, 2),
                                 load_1min=[round(load, 2), round(os.getloadavg()[0], 2)])  # fmt: skip
    out["met"] = bool(out["in_process"].get("design_call_s", np.inf) < out["target_s"])
    return out


README = ROOT / "benchmarks" / "README.md"
BEGIN = "<!-- generated by benchmarks/design_vs_random.py --readme from results/design_vs_random.json -->"
END = "<!-- end of design_vs_random block -->"


def _budget(b):
    return "none" if b is None else f"{b:g}"


def _f(x, unit=" s"):
    return "-" if x is None else f"{x:.1f}{unit}"


def markdown(doc: dict) -> str:
    """The block of benchmarks/README.md: the comparison's outcome per study and the speed."""
    s = doc["summary"]
    lines = [
        f"Run: `{doc['command']}`, {doc['date']}, jax {doc['jax']}, {doc['machine']['cores']} cores, load "
        f"{s['load_1min'][0]:.1f}-{s['load_1min'][1]:.1f}, {s['wall_s']:.0f} s in all.",
        "",
        f"**{s['at_least_as_many']} of {s['cases']}** cases ({s['studies']} studies): the chosen design determines "
        f"at least as many parameters as the best of {doc['random_designs']} random designs of at most its cost; "
        f"strictly more in {s['strictly_more']}; worst margin {s['worst_margin']} (chosen minus best random).",
        "",
        "| seed | fitted | candidates | determinable | cases: budget -> cost, chosen / best random (its cost) "
        "| identify + design |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in doc["studies"]:
        cases = "; ".join(
            f"{_budget(c['budget'])} -> {c['cost']:g}, {c['determined']} / {c['best_random_determined']} "
            f"({c['best_random_cost']:g})"
            for c in r["cases"]
        )
        w = r["wall_s"]
        lines.append(f"| {r['seed']} | {len(r['fitted'])} | {r['candidates']} | {r['determinable']} | {cases} "
                     f"| {w['identify']:.0f} + {w['design']:.0f} s |")  # fmt: skip
    sp = doc.get("speed")
    if sp:
        pr, ip = sp["process"], sp["in_process"]
        cpu = ip.get("cpu_s")
        pcpu = f" ({pr['cpu_s']:.0f} s CPU)" if "cpu_s" in pr else ""
        split = "" if cpu is None else (
            f"; CPU {cpu['identify']:.0f} s + {cpu['design_from_identification']:.0f} s, process "
            f"{ip['process_cpu_s']:.0f} s CPU"
        )  # fmt: skip
        lines += [
            "",
            f"Speed ({sp['date']}): `{pr['command']}` ({ip.get('candidates', '?')} candidates, "
            f"{ip.get('parameters', '?')} parameters), cold (empty compilation cache): whole process "
            f"{_f(pr['wall_s'])}{pcpu} "
            f"(exit {pr['exit_code']}, load {pr['load_1min'][0]:.1f}-{pr['load_1min'][1]:.1f}); "
            f"in a fresh process, the design call {_f(ip.get('design_call_s'))} = the study's fit "
            f"{_f(ip.get('identify_s'))} + the design from it {_f(ip.get('design_from_identification_s'))}{split} "
            f"(load {ip['load_1min'][0]:.1f}-{ip['load_1min'][1]:.1f}). Chosen: {', '.join(ip.get('chosen', []))} "
            f"({ip.get('message', '')}). Target < {sp['target_s']:g} s: **{'met' if sp['met'] else 'not met'}**.",
        ]
    return "\n".join(lines)


def write_readme(doc: dict, path: Path = README) -> None:
    text = path.read_text()
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    path.write_text(head + BEGIN + "\n" + markdown(doc) + "\n" + END + tail)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--studies", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0, help="first study's seed (studies seed, seed + 1, ...)")
    ap.add_argument("--random", type=int, default=20, help="random designs per case (default 20)")
    ap.add_argument("--no-speed", action="store_true", help="skip the speed figure")
    ap.add_argument("--speed-only", action="store_true", help="only the speed figure, added to --out's file")
    ap.add_argument("--readme", action="store_true", help="only re-render README.md's block from --out's file")
    ap.add_argument("--speed-child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args(argv)
    if args.speed_child:
        print(json.dumps(speed_child()))
        return 0
    if args.readme:
        write_readme(json.loads(Path(args.out).read_text()))
        return 0
    if args.speed_only:
        doc = json.loads(Path(args.out).read_text()) if Path(args.out).exists() else {}
        doc["speed"] = dict(speed(), command="python benchmarks/design_vs_random.py --speed-only",
                            date=datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"))  # fmt: skip
        Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")
        print("speed:", json.dumps(doc["speed"]))
        return 0
    t0 = time.perf_counter()
    load0 = os.getloadavg()[0]
    rows = []
    for seed in range(args.seed, args.seed + args.studies):
        row = study_row(seed, args.random)
        rows.append(row)
        worst = min(c["determined"] - c["best_random_determined"] for c in row["cases"])
        print(f"study {seed}: {len(row['fitted'])} fitted, {row['candidates']} candidates, "
              f"{[(c['cost'], c['determined'], c['best_random_determined']) for c in row['cases']]} "
              f"(cost, chosen, best random), margin {worst}, {row['wall_s']['total']:.1f} s", flush=True)  # fmt: skip
    cases = [c for r in rows for c in r["cases"]]
    margins = [c["determined"] - c["best_random_determined"] for c in cases]
    doc = {
        "command": "python benchmarks/design_vs_random.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": {"cpu": platform.machine(), "cores": os.cpu_count(), "python": platform.python_version()},
        "jax": __import__("jax").__version__,
        "random_designs": args.random,
        "summary": {
            "studies": len(rows),
            "cases": len(cases),
            "at_least_as_many": sum(c["at_least_as_many"] for c in cases),
            "strictly_more": sum(m > 0 for m in margins),
            "worst_margin": min(margins),
            "all_cases_hold": all(c["at_least_as_many"] for c in cases),
            "wall_s": round(time.perf_counter() - t0, 1),
            "load_1min": [round(load0, 2), round(os.getloadavg()[0], 2)],
        },
        "studies": rows,
    }
    if not args.no_speed:
        doc["speed"] = speed()
    Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")
    s = doc["summary"]
    print(
        f"{s['at_least_as_many']}/{s['cases']} cases: the chosen design determines at least as many as the best of "
        f"{args.random} random designs (strictly more in {s['strictly_more']}); worst margin {s['worst_margin']}"
    )
    if "speed" in doc:
        print("speed:", json.dumps(doc["speed"]))
    return 0 if s["all_cases_hold"] else 1


if __name__ == "__main__":
    sys.exit(main())
