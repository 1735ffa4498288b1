"""`rotorjax modes | campbell | critical`."""

from __future__ import annotations

import argparse

import numpy as np

from .. import analyses
from ..analyses import CAMPBELL_COLORS, WHIRL_LABELS, whirl_labels
from ..model import STRUCTURES, load_model
from ._io import (
    add_force,
    add_model,
    check_writable,
    finite_float,
    out,
    positive_int,
    speed_grid,
    table,
    write_json,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("modes", help="natural frequencies, whirl and damping at one speed")
    add_model(p)
    p.add_argument("--rpm", type=finite_float("rpm", nonnegative=True), default=0.0, help="spin speed (rpm), default 0")
    p.add_argument("--count", type=positive_int, default=6, help="number of modes (default 6)")
    p.add_argument("--solver", choices=STRUCTURES, help="force a solver path")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--plot", metavar="FILE.png", help="plot the mode shapes")
    add_force(p)
    p.set_defaults(func=run_modes)

    p = sub.add_parser("campbell", help="Campbell diagram over a speed grid")
    add_model(p)
    p.add_argument("--rpm", type=speed_grid, required=True, metavar="START:STOP:NUM", help="speed grid (rpm)")
    p.add_argument("--count", type=positive_int, default=6, help="number of branches (default 6)")
    p.add_argument("--solver", choices=STRUCTURES, help="force a solver path")
    p.add_argument("--json", metavar="FILE", help="write the diagram as JSON ('-' for stdout)")
    p.add_argument("--plot", metavar="FILE.png", help="plot the diagram")
    p.add_argument(
        "--color", choices=CAMPBELL_COLORS, default="whirl", help="colour branches by whirl (default) or log decrement"
    )
    add_force(p)
    p.set_defaults(func=run_campbell)

    p = sub.add_parser("critical", help="critical speeds (computed directly)")
    add_model(p)
    p.add_argument(
        "--max-rpm",
        type=finite_float("max-rpm", positive=True),
        default=10000.0,
        help="highest speed (rpm), default 10000",
    )
    p.add_argument(
        "--order", type=finite_float("order", positive=True), default=1.0, help="excitation order (1 = 1X, default)"
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run_critical)


def _method(result) -> dict:
    """The model a result came from: "full" or the reduced basis, and its estimated error."""
    return {"method": result.method, "error_estimate": float(result.error_estimate)}


def _method_text(result) -> str:
    if result.method == "full":
        return "full model"
    return f"{result.method}, estimated error {float(result.error_estimate):.1e}"


def run_modes(args: argparse.Namespace) -> int:
    check_writable(args.plot, args.force, "--plot")
    rotor = load_model(args.model)
    m = analyses.modes(rotor, args.rpm, count=min(args.count, rotor.n_dof), solver=args.solver)
    f = np.asarray(m.frequency_hz)
    z = np.asarray(m.damping_ratio)
    ld = np.asarray(m.log_decrement)
    labels = m.whirl_labels()
    if args.json:
        write_json(
            {
                "rpm": float(args.rpm),
                "solver": m.solver,
                **_method(m),
                "modes": [
                    {"frequency_hz": float(fi), "whirl": w, "damping_ratio": float(zi), "log_dec": float(di)}
                    for fi, w, zi, di in zip(f, labels, z, ld)
                ],
            },
            None,
        )
    else:
        out(f"{rotor.name or args.model} at {args.rpm:g} rpm (solver: {m.solver}, {_method_text(m)})")
        out(
            table(
                ["mode", "frequency [Hz]", "whirl", "damping ratio", "log dec"],
                [
                    (i + 1, f"{fi:.6f}", w, f"{zi:.4g}", f"{di:.4g}")
                    for i, (fi, w, zi, di) in enumerate(zip(f, labels, z, ld))
                ],
            )
        )
    if args.plot:
        from ..plots import plot_mode_shapes

        plot_mode_shapes(rotor, m, args.plot)
    return 0


def campbell_document(c: analyses.Campbell) -> dict:
    """The `--json` document of `rotorjax campbell`: arrays go to the serializer as they are
    (one vectorised write, no Python object per speed but the whirl labels)."""
    return {
        "rpm": np.asarray(c.rpm, dtype=float),
        "solver": c.solver,
        **_method(c),
        "frequency_hz": np.asarray(c.frequency_hz),
        "whirl": whirl_labels(np.asarray(c.whirl)),
    }


def run_campbell(args: argparse.Namespace) -> int:
    check_writable(args.json, args.force, "--json")
    check_writable(args.plot, args.force, "--plot")
    rotor = load_model(args.model)
    c = analyses.campbell(rotor, args.rpm, count=min(args.count, rotor.n_dof), solver=args.solver)
    f = np.asarray(c.frequency_hz)
    whirl = np.asarray(c.whirl)
    if args.json:
        write_json(campbell_document(c), args.json)
    if not args.json or args.json != "-":
        idx = sorted(set(np.linspace(0, len(args.rpm) - 1, min(len(args.rpm), 11)).round().astype(int)))
        labels = dict(zip(idx, whirl_labels(whirl[idx])))
        out(
            f"{rotor.name or args.model}: Campbell diagram, {len(args.rpm)} "
            f"speeds (solver: {c.solver}, {_method_text(c)})"
        )
        heads = ["rpm"] + [f"branch {j + 1}" for j in range(f.shape[1])]
        rows = [
            [f"{args.rpm[i]:.6g}"] + [f"{f[i, j]:.4f} {labels[i][j][0].upper()}" for j in range(f.shape[1])]
            for i in idx
        ]
        out(table(heads, rows))
        out("(" + ", ".join(f"{name[0].upper()} {name}" for name in WHIRL_LABELS.values()) + ")")
    if args.plot:
        from ..plots import plot_campbell

        crit = analyses.critical_speeds(rotor, max_rpm=float(args.rpm[-1]))
        plot_campbell(c, crit, args.plot, title=rotor.name or args.model, color=args.color)
    return 0


def run_critical(args: argparse.Namespace) -> int:
    rotor = load_model(args.model)
    c = analyses.critical_speeds(rotor, order=args.order, max_rpm=args.max_rpm)
    listed = c.listed()
    if args.json:
        write_json(
            {
                "order": args.order,
                "solver": c.solver,
                "undamped": c.undamped,
                **_method(c),
                "critical_speeds": [{"rpm": r, "whirl": w} for r, w in listed],
            },
            None,
        )
    else:
        out(
            f"{rotor.name or args.model}: critical speeds for {args.order:g}X excitation "
            f"up to {args.max_rpm:g} rpm (solver: {c.solver}, {_method_text(c)})"
        )
        if c.undamped:
            out("(undamped critical speeds: the bearings' damping and cross-coupled stiffness are ignored)")
        out(
            table(
                ["#", "rpm", "Hz", "whirl"],
                [(i + 1, f"{r:.2f}", f"{r / 60:.4f}", w) for i, (r, w) in enumerate(listed)],
            )
            if listed
            else "none"
        )
    return 0
