"""`rotorjax frf | ucs | stability`: receptances, the undamped critical speed map, the onset of
instability."""

from __future__ import annotations

import argparse
import math

import jax
import numpy as np

from .. import analyses
from ..analyses import WHIRL_LABELS
from ..model import get_value, load_model, replace_values, value_paths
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


def point_spec(text: str):
    """Parse AT:DIR (m, x or y)."""
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        at = float(parts[0])
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected AT:DIR (m, x or y), e.g. 0.6:x, got {text!r}") from None
    if not math.isfinite(at):
        raise argparse.ArgumentTypeError(f"AT must be finite (m), got {text!r}")
    if parts[1] not in ("x", "y"):
        raise argparse.ArgumentTypeError(f"DIR must be x or y, got {parts[1]!r} in {text!r}")
    return at, parts[1]


def _grid_parts(text: str, unit: str, example: str):
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        return float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected START:STOP:NUM ({unit}), e.g. {example}, got {text!r}") from None


def hz_grid(text: str):
    """Parse START:STOP:NUM (Hz) into a linear grid, 0 <= START < STOP (START = STOP for NUM = 1)."""
    start, stop, num = _grid_parts(text, "Hz", "1:400:400")
    ok = math.isfinite(start) and math.isfinite(stop) and num >= 1 and start >= 0 and stop >= start
    if not ok or (num > 1 and stop == start) or (num == 1 and stop != start):
        raise argparse.ArgumentTypeError(f"expected 0 <= START < STOP finite and NUM >= 1 (Hz), got {text!r}")
    return np.linspace(start, stop, num)


def stiffness_grid(text: str):
    """Parse START:STOP:NUM (N/m) into a log-spaced grid, 0 < START < STOP, NUM >= 2."""
    start, stop, num = _grid_parts(text, "N/m", "1e6:1e10:41")
    if not (math.isfinite(start) and math.isfinite(stop) and 0 < start < stop and num >= 2):
        raise argparse.ArgumentTypeError(f"expected 0 < START < STOP finite and NUM >= 2 (N/m), got {text!r}")
    return np.logspace(math.log10(start), math.log10(stop), num)


def register(sub):
    p = sub.add_parser("frf", help="frequency response (receptance) at a fixed spin speed")
    add_model(p)
    p.add_argument("--rpm", type=finite_float("rpm", nonnegative=True), required=True, help="spin speed (rpm)")
    p.add_argument(
        "--input", type=point_spec, required=True, metavar="AT:DIR", help="force at axial position AT (m), x or y"
    )
    p.add_argument(
        "--output",
        type=point_spec,
        action="append",
        required=True,
        metavar="AT:DIR",
        help="displacement at AT (m), x or y; repeatable",
    )
    p.add_argument("--hz", type=hz_grid, required=True, metavar="START:STOP:NUM", help="excitation frequencies (Hz)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--plot", metavar="FILE.png", help="Bode plot (magnitude and phase)")
    add_force(p)
    p.set_defaults(func=run_frf)

    p = sub.add_parser("ucs", help="undamped critical speed map (natural frequencies against bearing stiffness)")
    add_model(p)
    p.add_argument(
        "--stiffness",
        type=stiffness_grid,
        required=True,
        metavar="START:STOP:NUM",
        help="isotropic bearing stiffness range (N/m), NUM log-spaced values",
    )
    p.add_argument("--count", type=positive_int, default=4, help="frequencies per stiffness (default 4)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--plot", metavar="FILE.png", help="plot the map with the bearings' stiffness")
    add_force(p)
    p.set_defaults(func=run_ucs)

    p = sub.add_parser("stability", help="log decrements over speed and the onset speed of instability")
    add_model(p)
    p.add_argument("--rpm", type=speed_grid, required=True, metavar="START:STOP:NUM", help="speed grid (rpm)")
    p.add_argument("--count", type=positive_int, default=6, help="lowest modes watched (default 6)")
    p.add_argument("--top", type=positive_int, default=8, help="sensitivity rows shown (default 8)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--plot", metavar="FILE.png", help="plot log decrements against speed")
    add_force(p)
    p.set_defaults(func=run_stability)


def run_frf(args):
    check_writable(args.plot, args.force, "--plot")
    rotor = load_model(args.model)
    r = analyses.frf(rotor, args.rpm, args.hz, inputs=[args.input], outputs=args.output)
    mag, ph = np.asarray(r.magnitude), np.asarray(r.phase_deg)
    at_in, d_in = args.input
    if args.json:
        write_json(
            {
                "rpm": float(args.rpm),
                "hz": [float(v) for v in args.hz],
                "responses": [
                    {
                        "input": {"at": at_in, "direction": d_in},
                        "output": {"at": at, "direction": d},
                        "magnitude": mag[:, o, 0].tolist(),
                        "phase_deg": ph[:, o, 0].tolist(),
                    }
                    for o, (at, d) in enumerate(args.output)
                ],
            },
            None,
        )
    else:
        out(f"{rotor.name or args.model}: receptance at {args.rpm:g} rpm, force {d_in} at z = {at_in:g} m (m/N)")
        idx = sorted(set(np.linspace(0, len(args.hz) - 1, min(len(args.hz), 11)).round().astype(int)))
        heads = ["Hz"] + [f"|H| {d}@{at:g}" for at, d in args.output] + [f"phase {d}@{at:g}" for at, d in args.output]
        rows = [
            [f"{args.hz[i]:.6g}"]
            + [f"{mag[i, o, 0]:.4e}" for o in range(len(args.output))]
            + [f"{ph[i, o, 0]:.2f}" for o in range(len(args.output))]
            for i in idx
        ]
        out(table(heads, rows))
    if args.plot:
        from ..plots import plot_frf

        plot_frf(r, args.plot, title=f"{rotor.name or args.model}: receptance at {args.rpm:g} rpm")
    return 0


def run_ucs(args):
    check_writable(args.plot, args.force, "--plot")
    rotor = load_model(args.model)
    u = analyses.ucs(rotor, args.stiffness, count=min(args.count, 2 * rotor.n_nodes))
    f = np.asarray(u.frequency_hz)
    from ..plots import bearing_stiffness_curves, ucs_intersections

    curves = bearing_stiffness_curves(rotor, 1.5 * 60.0 * float(f.max()))
    crossings = ucs_intersections(u, curves)
    if args.json:
        write_json(
            {"stiffness": [float(k) for k in args.stiffness], "frequency_hz": f.tolist(), "intersections": crossings},
            None,
        )
    else:
        out(f"{rotor.name or args.model}: undamped critical speed map (every bearing isotropic k, undamped, at rest)")
        out(
            table(
                ["k [N/m]"] + [f"f{j + 1} [Hz]" for j in range(f.shape[1])],
                [[f"{k:.4g}"] + [f"{v:.4f}" for v in row] for k, row in zip(args.stiffness, f)],
            )
        )
        if crossings:
            out("bearing stiffness crossings (log-log interpolation):")
            out(
                table(
                    ["bearing", "coef", "k [N/m]", "branch", "rpm"],
                    [
                        (c["bearing"], c["coefficient"], f"{c['stiffness']:.4g}", c["branch"] + 1, f"{c['rpm']:.1f}")
                        for c in crossings
                    ],
                )
            )
    if args.plot:
        from ..plots import plot_ucs

        plot_ucs(u, args.plot, curves=curves, title=f"{rotor.name or args.model}: undamped critical speed map")
    return 0


def onset_sensitivities(rotor, found, count):
    """[(path, value, d onset_rpm / d value, normalised d ln N / d ln p)] for every model value
    (implicit-function derivative of the found onset, `rotorjax.analyses.refine_onset`)."""
    paths = value_paths(rotor)
    values = np.array([float(get_value(rotor, p)) for p in paths])

    def onset(v):
        model = replace_values(rotor, dict(zip(paths, v)), structure=rotor.structure)
        return analyses.refine_onset(model, found, count=count)

    grad = np.asarray(jax.grad(onset)(values))
    n = float(found.rpm)
    return [(p, v, g, g * v / n if n else float("nan")) for p, v, g in zip(paths, values, grad)]


def run_stability(args):
    check_writable(args.plot, args.force, "--plot")
    rotor = load_model(args.model)
    count = min(args.count, rotor.n_dof)
    o = analyses.stability_onset(rotor, args.rpm, count=count)
    found = bool(o.found)
    sens = onset_sensitivities(rotor, o, count) if found else []
    ranked = sorted(sens, key=lambda s: -abs(s[3]))
    onset = None
    if found:
        onset = {
            "rpm": float(o.rpm),
            "frequency_hz": float(o.frequency_hz),
            "whirl": WHIRL_LABELS[int(o.whirl)],
            "mode": int(o.mode) + 1,
            "sensitivities": [
                {"path": p, "value": v, "derivative": g, "normalised": n} for p, v, g, n in ranked[: args.top]
            ],
        }
    if args.json:
        write_json(
            {
                "rpm": [float(r) for r in args.rpm],
                "log_dec": np.asarray(o.grid_log_dec).tolist(),
                "frequency_hz": np.asarray(o.grid_frequency_hz).tolist(),
                "unstable_at_start": bool(o.unstable_at_start),
                "onset": onset,
            },
            None,
        )
    else:
        name = rotor.name or args.model
        out(f"{name}: log decrements of the {count} lowest modes, {args.rpm[0]:g} to {args.rpm[-1]:g} rpm")
        ld = np.asarray(o.grid_log_dec)
        idx = sorted(set(np.linspace(0, len(args.rpm) - 1, min(len(args.rpm), 11)).round().astype(int)))
        out(
            table(
                ["rpm"] + [f"mode {j + 1}" for j in range(ld.shape[1])],
                [[f"{args.rpm[i]:.6g}"] + [f"{v:.4g}" for v in ld[i]] for i in idx],
            )
        )
        if bool(o.unstable_at_start):
            out(f"unstable already at {args.rpm[0]:g} rpm (a log decrement <= 0)")
        if found:
            out(
                f"onset of instability: {onset['rpm']:.3f} rpm (mode {onset['mode']}, "
                f"{onset['frequency_hz']:.4f} Hz, {onset['whirl']})"
            )
            out("sensitivities of the onset speed (normalised d ln N / d ln p):")
            rows = [(p, f"{v:.6g}", f"{g:.4g}", f"{n:+.4f}") for p, v, g, n in ranked[: args.top]]
            out(table(["path", "value", "d rpm / d p", "normalised"], rows))
        elif not bool(o.unstable_at_start):
            out("no onset of instability in the speed range")
    if args.plot:
        from ..plots import plot_stability

        plot_stability(o, args.plot, title=f"{rotor.name or args.model}: stability")
    return 0
