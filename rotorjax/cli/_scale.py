"""`rotorjax sensitivity | montecarlo`."""

from __future__ import annotations

import argparse
import time

import jax
import numpy as np

from .. import analyses
from .._errors import RotorjaxError
from ..analyses import WHIRL_LABELS
from ..model import check_path, field_of_path, get_value, load_model
from ._io import add_force, add_model, check_writable, finite_float, out, positive_int, table, write_json


class SampleError(RotorjaxError):
    """A bad --vary specification or samples outside the physical range."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sensitivity", help="normalised sensitivities d ln f / d ln p of modes and critical speeds")
    add_model(p)
    p.add_argument("--rpm", type=finite_float("rpm", nonnegative=True), default=0.0, help="speed of the modes (rpm)")
    p.add_argument("--count", type=positive_int, default=6, help="number of modes (default 6)")
    p.add_argument(
        "--max-rpm", type=finite_float("max-rpm", positive=True), default=10000.0, help="critical speeds up to (rpm)"
    )
    p.add_argument("--top", type=positive_int, default=8, help="rows per mode in the table and plot (default 8)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--plot", metavar="FILE.png", help="tornado plot per mode")
    add_force(p)
    p.set_defaults(func=run_sensitivity)

    p = sub.add_parser("montecarlo", help="spread of frequencies and critical speeds over sampled model variants")
    add_model(p)
    p.add_argument("--samples", type=positive_int, required=True, help="number of variants")
    p.add_argument(
        "--vary",
        action="append",
        required=True,
        metavar="PATH=DIST",
        help="e.g. bearing.lower.kxx,bearing.lower.kyy=lognormal:20%%, disk.separator.Id=normal:19.95:0.5, "
        "shaft.0.od=uniform:0.069:0.071; relative forms normal:5%% "
        "(std), lognormal:20%% (sigma of ln), uniform:10%% (half-width)",
    )
    p.add_argument("--rpm", type=finite_float("rpm", nonnegative=True), default=0.0, help="speed of the modes (rpm)")
    p.add_argument("--count", type=positive_int, default=6, help="number of modes (default 6)")
    p.add_argument(
        "--max-rpm", type=finite_float("max-rpm", positive=True), default=10000.0, help="critical speeds up to (rpm)"
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--chunk", type=positive_int, default=2048, help="samples per compiled call (memory bound)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--plot", metavar="FILE.png", help="histograms of the frequencies and critical speeds")
    add_force(p)
    p.set_defaults(func=run_montecarlo)


# --------------------------------------------------------------------------------------
def run_sensitivity(args: argparse.Namespace) -> int:
    check_writable(args.plot, args.force, "--plot")
    rotor = load_model(args.model)
    s = analyses.sensitivity(rotor, args.rpm, count=min(args.count, rotor.n_dof), max_rpm=args.max_rpm)
    f = np.asarray(s.frequency_hz)
    wh = [WHIRL_LABELS[int(w)] for w in np.asarray(s.whirl)]
    vals = dict(zip(s.paths, np.asarray(s.values).tolist()))
    crit_idx = [i for i, ok in enumerate(np.asarray(s.critical_valid)) if ok]

    def rows(i, crit=False, top=None):
        return [
            {"path": p, "value": vals[p], "normalised": n, "derivative": d}
            for p, n, d in s.ranked(i, critical_speed=crit, top=top)
        ]

    if args.json:
        write_json(
            {
                "rpm": float(args.rpm),
                "solver": s.solver,
                "modes": [
                    {"frequency_hz": float(f[i]), "whirl": wh[i], "sensitivities": rows(i)} for i in range(len(f))
                ],
                "critical_speeds": [
                    {
                        "rpm": float(s.critical_rpm[i]),
                        "whirl": WHIRL_LABELS[int(s.critical_whirl[i])],
                        "sensitivities": rows(i, True),
                    }
                    for i in crit_idx
                ],
            },
            None,
        )
    else:
        out(f"{rotor.name or args.model}: sensitivities d ln f / d ln p at {args.rpm:g} rpm (solver: {s.solver})")
        for i in range(len(f)):
            out(f"\nmode {i + 1}: {f[i]:.6f} Hz {wh[i]}")
            out(
                table(
                    ["path", "value", "d ln f/d ln p", "df/dp [Hz/unit]"],
                    [
                        (
                            r["path"],
                            f"{r['value']:.6g}",
                            "-" if r["normalised"] is None else f"{r['normalised']:+.4f}",
                            f"{r['derivative']:+.4g}",
                        )
                        for r in rows(i, top=args.top)
                    ],
                )
            )
        for i in crit_idx:
            out(f"\ncritical speed {float(s.critical_rpm[i]):.2f} rpm {WHIRL_LABELS[int(s.critical_whirl[i])]}")
            out(
                table(
                    ["path", "value", "d ln n/d ln p", "dn/dp [rpm/unit]"],
                    [
                        (
                            r["path"],
                            f"{r['value']:.6g}",
                            "-" if r["normalised"] is None else f"{r['normalised']:+.4f}",
                            f"{r['derivative']:+.4g}",
                        )
                        for r in rows(i, True, args.top)
                    ],
                )
            )
    if args.plot:
        from ..plots import plot_tornado

        plot_tornado(s, args.plot, top=args.top, title=rotor.name or args.model)
    return 0


# --------------------------------------------------------------------------------------
def parse_distribution(spec: str, nominal: float, where: str) -> tuple:
    """(sampler(key, n) -> array, description) for a DIST string."""
    parts = spec.split(":")
    kind = parts[0]
    nums = parts[1:]

    def num(t):
        rel = t.endswith("%")
        try:
            v = float(t[:-1] if rel else t)
        except ValueError:
            raise SampleError(f"{where}: bad number {t!r} in {spec!r}") from None
        if not np.isfinite(v):
            raise SampleError(f"{where}: bad number {t!r} in {spec!r}")
        return v, rel

    if kind not in ("normal", "lognormal", "uniform") or len(nums) not in (1, 2):
        raise SampleError(f"{where}: expected normal|lognormal|uniform with :A:B or :R%, got {spec!r}")
    if len(nums) == 1:
        v, rel = num(nums[0])
        if not rel or v <= 0:
            raise SampleError(f"{where}: a single parameter must be a positive percentage, got {spec!r}")
        if nominal == 0:
            raise SampleError(f"{where}: relative spread of a value that is 0 in the model; give absolute bounds")
        r = v / 100.0
        if kind == "normal":
            a, b = nominal, abs(nominal) * r
        elif kind == "lognormal":
            a, b = nominal, r
        else:
            a, b = nominal - abs(nominal) * r, nominal + abs(nominal) * r
    else:
        (a, ra), (b, rb) = num(nums[0]), num(nums[1])
        if ra or rb:
            raise SampleError(f"{where}: percentages are only allowed in the one-parameter form, got {spec!r}")
    if kind == "normal" and not b > 0:
        raise SampleError(f"{where}: normal std must be > 0, got {spec!r}")
    if kind == "lognormal" and not (a > 0 and b > 0):
        raise SampleError(f"{where}: lognormal needs median > 0 and sigma > 0, got {spec!r}")
    if kind == "uniform" and not b > a:
        raise SampleError(f"{where}: uniform needs low < high, got {spec!r}")

    def sample(key, n):
        if kind == "normal":
            return a + b * jax.random.normal(key, (n,))
        if kind == "lognormal":
            return a * np.exp(b * np.asarray(jax.random.normal(key, (n,))))
        return jax.random.uniform(key, (n,), minval=a, maxval=b)

    return sample, f"{kind}({a:.6g}, {b:.6g})"


def _samples(rotor, specs, n, seed):
    key = jax.random.PRNGKey(seed)
    samples, described = {}, {}
    for spec in specs:
        if "=" not in spec:
            raise SampleError(f"--vary: expected PATH=DIST, got {spec!r}")
        paths, dist = spec.split("=", 1)
        plist = [p.strip() for p in paths.split(",")]
        for p in plist:
            check_path(rotor, p)
        where = f"--vary {paths}"
        if paths in samples:
            raise SampleError(f"{where}: given twice")
        nominal = float(get_value(rotor, plist[0]))
        sampler, desc = parse_distribution(dist, nominal, where)
        key, sub = jax.random.split(key)
        x = np.asarray(sampler(sub, n), dtype=float)
        ranges = [f for f in (field_of_path(p) for p in plist) if f is not None]
        bad = int(np.sum(np.any([f.violations(x) for f in ranges], axis=0))) if ranges else 0
        if bad:
            raise SampleError(
                f"{where}: {desc} gives {bad} of {n} samples outside "
                "the physical range; use lognormal or a narrower spread"
            )
        samples[",".join(plist)] = x
        described[",".join(plist)] = desc
    return samples, described


def _stats(x):
    x = np.asarray(x, dtype=float)
    return {
        "mean": float(np.mean(x)),
        "std": float(np.std(x, ddof=1)) if x.size > 1 else 0.0,
        "p5": float(np.percentile(x, 5)),
        "p50": float(np.percentile(x, 50)),
        "p95": float(np.percentile(x, 95)),
    }


def run_montecarlo(args: argparse.Namespace) -> int:
    check_writable(args.plot, args.force, "--plot")
    rotor = load_model(args.model)
    samples, described = _samples(rotor, args.vary, args.samples, args.seed)
    count = min(args.count, rotor.n_dof)
    t0 = time.time()
    m = analyses.batch_modes(rotor, samples, rpm=args.rpm, count=count, chunk_size=args.chunk, progress=None)
    c = analyses.batch_critical_speeds(rotor, samples, chunk_size=args.chunk, progress=None)
    elapsed = time.time() - t0
    f, w = m.frequency_hz, m.whirl
    crit, cw = c.rpm, c.whirl
    names = WHIRL_LABELS
    modes = []
    for i in range(count):
        vals, counts = np.unique(w[:, i], return_counts=True)
        modes.append(
            {
                "mode": i + 1,
                "whirl": names[int(vals[np.argmax(counts)])],
                **{f"{k}_hz": v for k, v in _stats(f[:, i]).items()},
            }
        )
    nominal = analyses.critical_speeds(rotor, max_rpm=args.max_rpm)
    n_crit = int(np.sum(np.asarray(nominal.valid)))
    n_crit = max(n_crit, int(np.max(np.sum(crit <= args.max_rpm, axis=1), initial=0)))
    crits = []
    for k in range(min(n_crit, crit.shape[1])):
        below = crit[:, k] <= args.max_rpm
        entry = {"index": k + 1, "fraction_below_max": float(np.mean(below))}
        if np.any(below):
            vals, counts = np.unique(cw[below, k], return_counts=True)
            entry.update(
                {
                    "whirl": names[int(vals[np.argmax(counts)])],
                    **{f"{kk}_rpm": v for kk, v in _stats(crit[below, k]).items()},
                }
            )
        crits.append(entry)
    result = {
        "samples": args.samples,
        "seed": args.seed,
        "rpm": float(args.rpm),
        "max_rpm": float(args.max_rpm),
        "vary": described,
        "modes": modes,
        "critical_speeds": crits,
        "elapsed_s": elapsed,
    }
    if args.json:
        write_json(result, None)
    else:
        out(f"{rotor.name or args.model}: Monte Carlo, {args.samples} variants ({elapsed:.2f} s), seed {args.seed}")
        for k, d in described.items():
            out(f"  {k} ~ {d}")
        out(f"\nmodes at {args.rpm:g} rpm [Hz]")
        out(
            table(
                ["mode", "whirl", "mean", "std", "p5", "p50", "p95"],
                [
                    (r["mode"], r["whirl"], *(f"{r[k + '_hz']:.4f}" for k in ("mean", "std", "p5", "p50", "p95")))
                    for r in modes
                ],
            )
        )
        out(f"\n1X critical speeds up to {args.max_rpm:g} rpm [rpm]")
        out(
            table(
                ["#", "whirl", "below max", "mean", "std", "p5", "p50", "p95"],
                [
                    (
                        r["index"],
                        r.get("whirl", "-"),
                        f"{r['fraction_below_max']:.1%}",
                        *(
                            f"{r[k + '_rpm']:.2f}" if k + "_rpm" in r else "-"
                            for k in ("mean", "std", "p5", "p50", "p95")
                        ),
                    )
                    for r in crits
                ],
            )
        )
    if args.plot:
        from ..plots import plot_montecarlo

        plot_montecarlo(f, crit, args.max_rpm, args.plot, title=rotor.name or args.model)
    return 0
