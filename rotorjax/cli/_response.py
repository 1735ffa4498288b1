"""`rotorjax response`: steady-state unbalance response over a speed grid at a probe."""

from __future__ import annotations

import argparse
import math

import numpy as np

from .. import analyses
from ..analyses import Unbalance, node_index, whirl_labels
from ..model import load_model
from ._io import add_force, add_model, check_writable, finite_float, out, speed_grid, table, write_json


def unbalance_spec(text: str) -> Unbalance:
    """Parse AT:KG_M[:DEG] (m, kg m, degrees)."""
    parts = text.split(":")
    try:
        if len(parts) not in (2, 3):
            raise ValueError
        vals = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected AT:KG_M[:DEG] (m, kg m, degrees), e.g. 1.2:1e-3:90, got {text!r}"
        ) from None
    if not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"AT, KG_M and DEG must be finite, got {text!r}")
    if vals[1] <= 0:
        raise argparse.ArgumentTypeError(f"KG_M (mass x eccentricity) must be > 0, got {text!r}")
    return Unbalance(at=vals[0], kg_m=vals[1], phase_deg=vals[2] if len(vals) == 3 else 0.0)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("response", help="unbalance response (run-up curve, phase, orbit) at a probe")
    add_model(p)
    p.add_argument(
        "--unbalance",
        type=unbalance_spec,
        action="append",
        required=True,
        metavar="AT:KG_M[:DEG]",
        help=(
            "unbalance at axial position AT (m, on a node): mass x eccentricity KG_M (kg m), "
            "phase DEG (default 0); repeatable"
        ),
    )
    p.add_argument("--rpm", type=speed_grid, required=True, metavar="START:STOP:NUM", help="speed grid (rpm)")
    p.add_argument(
        "--probe", type=finite_float("probe"), required=True, metavar="AT", help="axial position of the probed node (m)"
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--plot", metavar="FILE.png", help="plot amplitude and phase against speed")
    add_force(p)
    p.set_defaults(func=run_response)


def run_response(args: argparse.Namespace) -> int:
    check_writable(args.plot, args.force, "--plot")
    rotor = load_model(args.model)
    positions = rotor.node_positions()
    for u in args.unbalance:
        node_index(positions, u.at, f"--unbalance {u.at:g}:{u.kg_m:g}:{u.phase_deg:g}")
    node = node_index(positions, args.probe, "--probe")
    rpm = args.rpm
    r = analyses.unbalance_response(rotor, args.unbalance, rpm)
    amp = {d: np.asarray(r.amplitude(args.probe, d)) for d in ("x", "y")}
    vel = {d: np.asarray(r.amplitude(args.probe, d, kind="velocity")) for d in ("x", "y")}
    ph = {d: np.asarray(r.phase_deg(args.probe, d)) for d in ("x", "y")}
    orb = r.orbit(args.probe)
    major, minor = np.asarray(orb.major), np.asarray(orb.minor)
    whirl = whirl_labels(orb.whirl)
    peaks = r.peaks(args.probe).listed()
    if args.json:
        write_json(
            {
                "model": rotor.name or args.model,
                "rpm": [float(v) for v in rpm],
                "probe": float(args.probe),
                "probe_node": int(node),
                "unbalance": [{"at": u.at, "kg_m": u.kg_m, "phase_deg": u.phase_deg} for u in args.unbalance],
                "amplitude_m": {d: amp[d].tolist() for d in amp},
                "phase_deg": {d: ph[d].tolist() for d in ph},
                "velocity_m_s": {d: vel[d].tolist() for d in vel},
                "orbit": {
                    "major_m": major.tolist(),
                    "minor_m": minor.tolist(),
                    "inclination_deg": np.asarray(orb.inclination_deg).tolist(),
                    "whirl": whirl,
                },
                "peaks_of": "orbit major semi-axis",
                "peaks": [{"rpm": pr, "amplitude_m": pa} for pr, pa in peaks],
            },
            None,
        )
    else:
        us = ", ".join(f"{u.kg_m:g} kg m at {u.at:g} m, {u.phase_deg:g} deg" for u in args.unbalance)
        out(f"{rotor.name or args.model}: unbalance response at z = {args.probe:g} m (node {node}); unbalance {us}")
        idx = sorted(set(np.linspace(0, len(rpm) - 1, min(len(rpm), 11)).round().astype(int)))
        rows = [
            (
                f"{rpm[i]:.6g}",
                f"{amp['x'][i] * 1e6:.4g}",
                f"{ph['x'][i]:.2f}",
                f"{amp['y'][i] * 1e6:.4g}",
                f"{ph['y'][i]:.2f}",
                f"{major[i] * 1e6:.4g}",
                f"{minor[i] * 1e6:.4g}",
                whirl[i],
            )
            for i in idx
        ]
        out(
            table(
                ["rpm", "|x| [um]", "x phase [deg]", "|y| [um]", "y phase [deg]", "major [um]", "minor [um]", "whirl"],
                rows,
            )
        )
        out(
            "peaks of the orbit major semi-axis: "
            + (", ".join(f"{pr:.2f} rpm ({pa * 1e6:.4g} um)" for pr, pa in peaks) or "none")
        )
    if args.plot:
        from ..plots import plot_response

        crit = analyses.critical_speeds(rotor, max_rpm=float(rpm[-1])) if rpm[-1] > 0 else None
        plot_response(r, args.probe, args.plot, critical=crit, title=rotor.name or args.model)
    return 0
