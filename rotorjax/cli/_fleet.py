"""`rotorjax fleet MANIFEST [--engine local|ray] [--address ADDR] [--workers N] [--json FILE]
[--out DIR] [--resume] [--plot FILE] [--study FILE] [--quiet] [--force]`.

Exit codes: 0 every record converged; 1 the fleet ran but some record did not converge or
could not be read (the table says why, one line each); 2 bad input (a bad manifest or
template, an output that exists, Ray missing: one line).
"""

from __future__ import annotations

import sys
from pathlib import Path

from ._io import OutputExists, add_force, check_writable, out, positive_int, table, write_json


def register(sub):
    p = sub.add_parser(
        "fleet",
        help="identify many machines of one design from their run records, with drift between runs",
        description="Fit every machine and record of a fleet manifest (a study template and [[machine]] name, "
        "records) as vmapped batches (or Ray tasks), and test the change of every value between consecutive "
        "records (two-sided z-test, Bonferroni per machine at family-wise 1 %%). See docs/fleet.md.",
    )
    p.add_argument("manifest", help="fleet manifest: TOML (study, [[machine]]) or CSV (machine,date,file)")
    p.add_argument("--study", metavar="FILE", help="the study template (needed by a CSV manifest)")
    p.add_argument("--engine", choices=("local", "ray"), default="local", help="local (default) or ray")
    p.add_argument("--address", metavar="ADDR", help="a running Ray cluster (default: start a local one)")
    p.add_argument("--workers", metavar="N", type=positive_int, help="CPUs of a local Ray cluster")
    p.add_argument("--chunk", metavar="N", type=positive_int, default=16, help="machines per chunk (default 16)")
    p.add_argument("--json", metavar="FILE", help="write the fleet as JSON ('-' for stdout)")
    p.add_argument(
        "--out",
        metavar="DIR",
        help="write DIR/chunks/NNNN.json as chunks finish, and DIR/fleet.csv, DIR/fleet.parquet (pyarrow) at the end",
    )
    p.add_argument("--resume", action="store_true", help="skip the machines DIR/chunks already holds")
    p.add_argument("--plot", metavar="FILE", help="draw the flagged machines' histories into FILE (PNG, PDF, SVG)")
    p.add_argument("--quiet", action="store_true", help="no progress line (shown on a terminal only)")
    add_force(p)
    p.set_defaults(func=run_fleet)


def _summary(fl) -> str:
    s = fl.summary
    lines = [
        f"{s['machines']} machines, {s['records']} records: {s['converged']} converged, {s['failed']} unreadable, "
        f"{s['searched']} by the single-machine search; {s['flagged']} machines drifted (family-wise "
        f"{fl.alpha:g} per machine); {fl.wall_s:.1f} s ({fl.engine})"
    ]
    bad = [r for r in fl.records if not r.converged]
    for r in bad:
        lines.append(f"  {r.machine} record {r.index}: {r.reason}")
    if fl.ranking:
        lines.append(
            table(
                ["machine", "|z|", "largest significant drift"],
                [(n, f"{z:.1f}", p) for n, z, p in fl.ranking],
            )
        )
    return "\n".join(lines)


def run_fleet(args):
    from ..identify import fleet, fleet_json, plot_fleet, write_fleet_csv, write_fleet_parquet

    check_writable(args.json, args.force, "--json")
    check_writable(args.plot, args.force, "--plot")
    if args.out:
        d = Path(args.out)
        if d.exists() and not d.is_dir():
            raise OutputExists(f"--out: {args.out} exists and is not a directory")
        if not d.exists() and not d.parent.exists():
            raise OutputExists(f"--out: directory {d.parent} does not exist")
        for f in ("fleet.csv", "fleet.parquet", "fleet.json"):
            if (d / f).exists() and not (args.force or args.resume):
                raise OutputExists(f"--out: {d / f} exists; pass --resume or --force")
    if args.resume and not args.out:
        raise OutputExists("--resume: needs --out DIR (the folder of the run to resume)")
    fl = fleet(
        args.manifest,
        study=args.study,
        engine=args.engine,
        address=args.address,
        workers=args.workers,
        chunk=args.chunk,
        out=args.out,
        resume=args.resume,
        force=args.force,
        quiet=args.quiet,
    )
    doc = fleet_json(fl)
    if args.json:
        write_json(doc, args.json)
    if args.out:
        d = Path(args.out)
        write_fleet_csv(fl, d / "fleet.csv")
        write_json(doc, str(d / "fleet.json"))
        if not write_fleet_parquet(fl, d / "fleet.parquet"):
            print("rotorjax fleet: no Parquet table (pyarrow is not installed: pip install pyarrow)", file=sys.stderr)
    if args.plot:
        plot_fleet(fl, args.plot)
    if args.json != "-":
        out(_summary(fl))
    return 0 if all(r.converged for r in fl.records) else 1
