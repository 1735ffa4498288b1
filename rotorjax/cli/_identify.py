"""`rotorjax identify CONFIG [--json FILE] [--plot DIR] [--posterior] [--quiet] [--force]`.

Exit codes: 0 the fit converged and reached every target; 1 it ran but did not (the
report says why); 2 bad input (one line naming the field and value).
"""

from __future__ import annotations

from pathlib import Path

from ._io import OutputExists, add_force, check_writable, out, write_json


def register(sub):
    p = sub.add_parser(
        "identify",
        help="fit model values to measurements (frequencies, critical speeds, run-up peaks, curves, FRFs, mode shapes)",
        description="Fit bearing stiffnesses, disk inertias or any model value to measured natural frequencies, "
        "critical speeds, run-up peaks, run-up curves, FRFs and mode shapes (the study file's [[measurement]] kinds), "
        "with uncertainty and an identifiability report.",
    )
    p.add_argument("config", help="identification config (TOML), e.g. identify/acww1000.toml")
    p.add_argument("--json", metavar="FILE", help="write the result as JSON ('-' for stdout)")
    p.add_argument(
        "--plot",
        metavar="DIR",
        help="write the report's figures into DIR (Campbell, convergence and posterior; Bode / FRF before-after "
        "for curve measurements)",
    )
    p.add_argument(
        "--posterior",
        action="store_true",
        help="sample the posterior of the parameters (NUTS) after the fit, with the study's [posterior] table "
        "or, without one, its defaults (4 chains, 500 warmup, 1000 draws, seed 0)",
    )
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress (otherwise one updating line on a terminal, a line every few seconds elsewhere)",
    )
    add_force(p)
    p.set_defaults(func=run_identify)


def run_identify(args):
    from ..identify import PosteriorOptions, identify, load_study, plot_files, plots, posterior, text, to_json

    check_writable(args.json, args.force, "--json")
    if args.plot:
        d = Path(args.plot)
        if d.exists() and not d.is_dir():
            raise OutputExists(f"--plot: {args.plot} exists and is not a directory")
        if not d.exists() and not d.parent.exists():
            raise OutputExists(f"--plot: directory {d.parent} does not exist")
        if d.is_dir():
            for f in plot_files(d):
                check_writable(str(f), args.force, "--plot")
    study = load_study(args.config)
    result = identify(study, quiet=args.quiet)
    options = study.posterior or (PosteriorOptions() if args.posterior else None)
    post = None
    if options is not None:
        post = posterior(
            study, result, chains=options.chains, warmup=options.warmup, samples=options.samples, seed=options.seed
        )
    if args.json:
        write_json(to_json(result, post), args.json)
    if args.json != "-":
        out(text(result, post))
    if args.plot:
        Path(args.plot).mkdir(exist_ok=True)
        files = plots(result, args.plot, posterior=post)
        if args.json != "-":
            out("figures: " + ", ".join(files))
    return 0 if result.converged else 1
