#!/usr/bin/env python3
"""The main job and how its verdict moves with each assumption it makes (issue 21).

    python3 identify/acww1000_assumptions.py [--out FILE] [--only NAME ...]
    python3 identify/acww1000_assumptions.py --docs     # re-render the docs' block from the file
    python3 identify/acww1000_assumptions.py --only NAME --merge   # rerun NAME, keep the other runs

Runs `identify/acww1000.toml` as written and once more for each assumption changed, one at a
time, and writes identify/results/acww1000_assumptions.json (the source of every number about
the main job in its header, README and docs/acww1000-study.md; `docs_block` renders the docs'
table from it):

* ``as written``: supports 1e5..1e10 N/m (the soft-support hypothesis: the paper gives no
  support data), bearing damping 100 N s/m, the pickup in x; with the family report.
* ``stiff supports``: the stiff reading the paper states ("the support is selected in such a
  way that it assumes their low flexibility"): every support stiffness 1e7..1e10 N/m (a rigid-
  body mode of the 250 kg rotor on 1e7 N/m is near 30 Hz, above the run-up's band).
* ``damping 300`` / ``damping 1000``: 300 and 1000 N s/m in x and y at both bearings instead of
  100 (rubber-like supports of 3e5..1.6e6 N/m at 20 Hz: loss factors 0.02..0.1 / 0.08..0.4).
* ``pickup in y``: the velocity pickup in y instead of x (the paper does not say which).
* ``rubber mounts, loss factor 0.1`` / ``0.25``: the supports as elastomer mounts with
  hysteretic damping instead of the viscous 100 N s/m: each bearing rigid (1e9 N/m, undamped)
  in a housing of 1 kg on a mount whose storage stiffness is fitted in place of the bearing's
  (`housing.<bearing>_mount.kxx`, `.kyy`, the same bounds) with the loss factor (0.1, 0.25:
  rubber). The 1 kg keeps the housings' own modes above 50 Hz, out of the band, so only the
  damping model changes (100 N s/m at 20 Hz on 3e5 N/m is a loss factor of 0.04).

Each run is a whole identification (the global search, the band condition); the variants run
without the family walk (their verdict is whether any acceptable member was found). The file
records the command, the machine, jax's version and each run's wall time.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

import rotorjax as rj  # noqa: E402
import rotorjax.identify as rid  # noqa: E402
from rotorjax.identify._report import to_json  # noqa: E402
from rotorjax.identify.kinds.spectral import PairingError  # noqa: E402

STUDY = HERE / "acww1000.toml"
OUT = HERE / "results" / "acww1000_assumptions.json"
DAMPING_PATHS = ("bearing.upper.cxx", "bearing.upper.cyy", "bearing.lower.cxx", "bearing.lower.cyy")
STIFF_LOWER = 1e7


def _with_damping(study, c):
    rotor = rj.replace_values(study.rotor, {p: c for p in DAMPING_PATHS})
    return dataclasses.replace(study, rotor=rotor)


#: starting support stiffness of the stiff reading, tried in turn until the starting model has a
#: peak in every measurement's window (N/m)
STIFF_STARTS = (2e7, 1e8, 1e9)


def _stiff(study, start=STIFF_STARTS[0]):
    params = tuple(
        dataclasses.replace(p, lower=STIFF_LOWER, initial=start) if p.path.startswith("bearing.") else p
        for p in study.parameters
    )
    return dataclasses.replace(study, parameters=params)


def _pickup_y(study):
    ms = tuple(dataclasses.replace(m, of="y") if m.kind == "response_peak" else m for m in study.measurements)
    return dataclasses.replace(study, measurements=ms)


MOUNT_MASS = 1.0  # kg
RIGID_BEARING = 1e9  # N/m


def _rubber_mounts(study, eta):
    """The study with each bearing rigid in a light housing on an elastomer mount of loss factor
    `eta`, the mount's storage stiffness fitted where the bearing's was."""
    import tomllib

    from rotorjax.model import rotor_from_dict

    model = tomllib.loads((STUDY.parent / study.model).read_text())
    mounts = []
    for b in model["bearing"]:
        name = f"{b['name']}_mount"
        mounts.append({"name": name, "mass": MOUNT_MASS, "kxx": b["kxx"], "kyy": b["kyy"], "loss_factor": eta})
        for k in ("cxx", "cyy", "cxy", "cyx", "kxy", "kyx"):
            b.pop(k, None)
        b.update(kxx=RIGID_BEARING, kyy=RIGID_BEARING, housing=name)
    model["housing"] = mounts
    rotor = rotor_from_dict(model, source=f"{study.model} on rubber mounts")
    params = tuple(
        dataclasses.replace(p, path=p.path.replace("bearing.", "housing.").replace(".k", "_mount.k", 1))
        if p.path.startswith("bearing.")
        else p
        for p in study.parameters
    )
    return dataclasses.replace(study, rotor=rotor, parameters=params)


def _no_family(study):
    return dataclasses.replace(study, family=False)


VARIANTS = {
    "as written": lambda s: s,
    "stiff supports": lambda s: _no_family(_stiff(s)),
    "damping 300": lambda s: _no_family(_with_damping(s, 300.0)),
    "damping 1000": lambda s: _no_family(_with_damping(s, 1000.0)),
    "pickup in y": lambda s: _no_family(_pickup_y(s)),
    "rubber mounts, loss factor 0.1": lambda s: _no_family(_rubber_mounts(s, 0.1)),
    "rubber mounts, loss factor 0.25": lambda s: _no_family(_rubber_mounts(s, 0.25)),
}


def run(name: str) -> dict:
    base = rid.load_study(STUDY)
    studies = [VARIANTS[name](base)]
    if name == "stiff supports":
        studies = [_no_family(_stiff(base, k)) for k in STIFF_STARTS]
    t = time.perf_counter()
    failures = []
    for study in studies:
        try:
            res = rid.identify(study, quiet=True)
            break
        except PairingError as exc:
            failures.append(str(exc))
    else:  # no starting model has the peaks to pair with: nothing to fit from
        wall = time.perf_counter() - t
        print(json.dumps({"name": name, "converged": False, "wall_s": round(wall, 1)}), flush=True)
        return {
            "name": name,
            "converged": False,
            "message": "no starting model tried has a peak in every window: " + "; ".join(sorted(set(failures))),
            "starts_tried": list(STIFF_STARTS),
            "wall_s": round(wall, 1),
            "member": {},
            "predicted_hz": [],
            "band_check": [],
            "singular_values": [],
        }
    wall = time.perf_counter() - t
    doc = to_json(res)
    out = {
        "name": name,
        "converged": doc["converged"],
        "message": doc["message"],
        "wall_s": round(wall, 1),
        "member": {p: v["value"] for p, v in doc["parameters"].items()},
        "predicted_hz": [m.get("predicted_hz") for m in doc["measurements"]],
        "band_check": doc.get("band_check", []),
        "singular_values": doc["identifiability"]["singular_values"],
    }
    if "family" in doc:
        out["family"] = doc["family"]
    print(json.dumps({k: out[k] for k in ("name", "converged", "wall_s")}), flush=True)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--only", nargs="*", choices=list(VARIANTS), help="run these variants only (default: all)")
    ap.add_argument("--docs", action="store_true", help="only render docs/acww1000-study.md's block from --out")
    ap.add_argument(
        "--merge",
        action="store_true",
        help="keep the other runs of --out and replace (or add) only these; each run keeps its own date and load",
    )
    args = ap.parse_args(argv)
    if args.docs:
        write_docs(json.loads(args.out.read_text()))
        print(f"wrote {DOCS}")
        return
    names = args.only or list(VARIANTS)
    runs = [run(n) for n in names]
    only = " --only " + " ".join(f'"{n}"' for n in names) + (" --merge" if args.merge else "") if args.only else ""
    command = "python3 identify/acww1000_assumptions.py" + only
    stamp = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "load_1min": round(os.getloadavg()[0], 1)}
    for r in runs:
        r.update(stamp, command=command)
    doc = {
        "command": command,
        "date": stamp["date"],
        "machine": {"cpu": platform.machine(), "cores": os.cpu_count(), "python": platform.python_version()},
        "jax": jax.__version__,
        "runs": runs,
    }
    if args.merge and args.out.exists():
        old = json.loads(args.out.read_text())
        for r in old["runs"]:
            r.setdefault("date", old["date"])
            r.setdefault("command", old["command"])
        fresh = {r["name"]: r for r in runs}
        kept = [fresh.pop(r["name"], r) for r in old["runs"]]
        doc["runs"] = [*kept, *fresh.values()]
        doc["command"] = "; ".join(dict.fromkeys(r["command"] for r in doc["runs"]))
        doc["date"] = ", ".join(dict.fromkeys(r["date"] for r in doc["runs"]))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {args.out}")


DOCS = HERE.parent / "docs" / "acww1000-study.md"
BEGIN = "<!-- generated by identify/acww1000_assumptions.py --docs from identify/results/acww1000_assumptions.json -->"
END = "<!-- end of generated block -->"


def docs_block(doc: dict) -> str:
    """The generated part of docs/acww1000-study.md: the verdict under each assumption and the
    family of the study as written, rendered from the results file (no number typed by hand)."""
    lines = [
        f"Run: `{doc['command']}`, {doc['date']}, jax {doc['jax']}, {doc['machine']['cores']} cores"
        " (wall times of whole identifications on a 2-core machine shared with other jobs: the load is given"
        " where it was recorded).",
        "",
        "| assumption changed (one at a time) | verdict | the band's peaks at the member found | wall |",
        "| --- | --- | --- | --- |",
    ]
    for r in doc["runs"]:
        verdict = "feasible (converged)" if r["converged"] else "not feasible: " + r["message"].split(": ", 1)[-1]
        if "starts_tried" in r:
            verdict = (
                "not fitted: no starting model tried (every support "
                + ", ".join(f"{k:.0e}" for k in r["starts_tried"])
                + " N/m) has a peak in the windows to pair with"
            )
        shown = lambda b: ", ".join(f"{p['hz']:.2f} Hz ({1e3 * p['amplitude']:.3g} mm/s)" for p in b["peaks"])
        peaks = "; ".join(shown(b) for b in r["band_check"])
        load = f" (load {r['load_1min']:g})" if "load_1min" in r else ""
        lines.append(f"| {r['name']} | {verdict} | {peaks or '-'} | {r['wall_s']:.0f} s{load} |")
    base = next((r for r in doc["runs"] if r["name"] == "as written"), None)
    fam = base.get("family") if base else None
    if fam:
        n = len(fam["determined"])
        det = [p for p, d in fam["determined"].items() if d]
        lines += [
            "",
            f"The study as written: {fam['free_directions']} of {n} directions free, "
            f"{len(det)} of {n} parameters determined{' (' + ', '.join(det) + ')' if det else ''}; "
            f"singular values {', '.join(f'{v:.3g}' for v in base['singular_values'])}. "
            "Ranges over the acceptable points the walk met, per reading of the peaks:",
        ]
        for k, rd in enumerate(fam["readings"], start=1):
            seen = "explored" if rd["explored"] else "met at the end of another reading's walk"
            pairing = "; ".join(f"{m}: {t}" for m, t in rd["pairing"].items())
            lines += ["", f"Reading {k} ({seen}): {pairing}", ""]
            lines += ["| parameter | member | range | determined |", "| --- | --- | --- | --- |"]
            for p, v in rd["member"].items():
                lo, hi = rd["range"][p]
                a, b = rd["reaches_bound"][p]
                rng = f"{'<= ' if a else ''}{lo:.3g} .. {'>= ' if b else ''}{hi:.3g}"
                lines.append(f"| `{p}` | {v:.3g} | {rng} | {'yes' if rd['determined'][p] else 'no'} |")
    return "\n".join(lines)


def write_docs(doc: dict, path: Path = DOCS) -> None:
    """Replace the generated block of docs/acww1000-study.md with `docs_block(doc)`."""
    text = path.read_text()
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    path.write_text(head + BEGIN + "\n" + docs_block(doc) + "\n" + END + tail)


if __name__ == "__main__":
    main()
