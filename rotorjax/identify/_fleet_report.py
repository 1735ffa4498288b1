"""A fleet's results: drift between consecutive records, the ranking, the table (CSV, Parquet),
the JSON document and the history plot (`rotorjax.identify.fleet`).

The drift test. For every machine, fitted parameter and pair of consecutive fitted records
(a failed record is skipped: the pair is the records on either side), the change
d = x_to - x_from (phase changes wrapped into (-180, 180] degrees) has the std
s = sqrt(s_from^2 + s_to^2): the two records are independent runs, so their fits' Laplace
covariances add (first order, in the parameters' units). z = d / s is tested two-sided
against N(0, 1) with a Bonferroni correction over the machine's m = P x (pairs) tests: a
change is significant when |z| > z_crit = Phi^-1(1 - alpha / (2 m)), which keeps the
probability that a machine that did not drift is flagged at all at or below alpha (the
family-wise level, `ALPHA` = 1 % by default).

Which records are tested: those whose optimiser stopped at an optimum with a chi-square per
degree of freedom chi2 / (rows - P) of at most `DRIFT_CHI2_LIMIT` (a record in a false
minimum has tens); their stds are widened by the Birge ratio sqrt(max(1, chi2 / (rows - P))),
so noise a little above the stated sigmas widens the test instead of dropping the record. A
record accepted by every measurement's test (`converged`) and one that just misses it
(a curve's chi-square above 1 + accept_sigma sqrt(2 / n): about one curve in a thousand by
chance at accept_sigma = 3) are tested alike.
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import math
import os
from pathlib import Path
from statistics import NormalDist

import numpy as np

from ._fleet_fit import RecordFit

#: family-wise level of the drift test per machine (Bonferroni over parameters and pairs)
ALPHA = 0.01
#: largest chi-square per degree of freedom of a record the drift test uses
DRIFT_CHI2_LIMIT = 2.0


def birge(r: RecordFit) -> float:
    """sqrt(max(1, chi2 / dof)) of a record (inf where it has no degrees of freedom)."""
    dof = r.n_data - len(r.values)
    if dof <= 0 or not math.isfinite(r.loss):
        return math.inf
    return math.sqrt(max(1.0, r.loss / dof))


def testable(r: RecordFit) -> bool:
    """Does the drift test use this record (module docstring)?"""
    return (not r.failed) and (r.converged or r.at_optimum) and birge(r) ** 2 <= DRIFT_CHI2_LIMIT


@dataclasses.dataclass(frozen=True)
class Drift:
    """The change of one value between two records of a machine (`index_from` -> `index_to`)."""

    path: str
    index_from: int
    index_to: int
    change: float
    std: float
    z: float
    z_critical: float
    significant: bool


@dataclasses.dataclass(frozen=True)
class MachineFit:
    """One machine: its records' fits (time order) and the drift between consecutive ones."""

    name: str
    records: tuple
    drift: tuple

    @property
    def flagged(self) -> bool:
        return any(d.significant for d in self.drift)

    @property
    def max_z(self) -> float:
        """Largest |z| of the significant changes (0 when none)."""
        return max((abs(d.z) for d in self.drift if d.significant), default=0.0)


@dataclasses.dataclass(frozen=True)
class Fleet:
    """The outcome of `rotorjax.identify.fleet`.

    Fields:
        paths: the fitted parameters' paths (the order of every record's values).
        machines: `MachineFit`s in manifest order.
        alpha: family-wise level of the drift test per machine.
        engine: "local" or "ray"; wall_s: the run's wall time; fitted_s: seconds spent in
            fits this run (resumed machines excluded); resumed: machines read back from a
            previous run's chunks.
        ranking: (name, |z|, path) of flagged machines, largest significant drift first.
    """

    paths: tuple
    machines: tuple
    alpha: float
    engine: str
    wall_s: float
    fitted_s: float = 0.0
    resumed: int = 0

    @property
    def records(self) -> list:
        return [r for m in self.machines for r in m.records]

    @property
    def flagged(self) -> list:
        return [m.name for m in self.machines if m.flagged]

    @property
    def ranking(self) -> list:
        out = []
        for m in self.machines:
            sig = [d for d in m.drift if d.significant]
            if sig:
                top = max(sig, key=lambda d: abs(d.z))
                out.append((m.name, abs(top.z), top.path))
        return sorted(out, key=lambda t: -t[1])

    @property
    def summary(self) -> dict:
        recs = self.records
        return {
            "machines": len(self.machines),
            "records": len(recs),
            "converged": sum(r.converged for r in recs),
            "failed": sum(r.failed for r in recs),
            "searched": sum(r.searched for r in recs),
            "flagged": len(self.flagged),
            "test": (
                "two-sided z-test of each change between consecutive records, z = change / sqrt(std_from^2 + "
                "std_to^2), Bonferroni over parameters and pairs per machine"
            ),
            "alpha": self.alpha,
            "engine": self.engine,
            "wall_s": self.wall_s,
            "fitted_s": self.fitted_s,
            "resumed": self.resumed,
            "ranking": [{"name": n, "z": z, "path": p} for n, z, p in self.ranking],
        }


def z_critical(alpha: float, tests: int) -> float:
    """|z| above which one of `tests` two-sided tests is significant at family-wise `alpha`."""
    return NormalDist().inv_cdf(1.0 - alpha / (2.0 * max(tests, 1)))


def _wrapped(path, d):
    return (d + 180.0) % 360.0 - 180.0 if path.endswith("phase_deg") else d


def drift(records, paths, alpha: float = ALPHA) -> tuple:
    """`Drift`s of one machine's records (time order), tested as the module says."""
    good = [r for r in records if not r.failed]
    pairs = list(itertools.pairwise(good))
    tested = [(a, b) for a, b in pairs if testable(a) and testable(b)]
    zc = z_critical(alpha, len(paths) * len(tested))
    out = []
    for a, b in pairs:
        ok = testable(a) and testable(b)
        wa, wb = (birge(r) if ok else 1.0 for r in (a, b))
        for k, path in enumerate(paths):
            d = _wrapped(path, b.values[k] - a.values[k])
            s = math.hypot(wa * a.std[k], wb * b.std[k])
            z = d / s if s > 0 else (math.inf if d else 0.0)
            out.append(Drift(path, a.index, b.index, d, s, z, zc, bool(ok and math.isfinite(s) and abs(z) > zc)))
    return tuple(out)


def machines(names_records, paths, alpha=ALPHA) -> tuple:
    return tuple(MachineFit(n, tuple(rs), drift(rs, paths, alpha)) for n, rs in names_records)


# --- the table -----------------------------------------------------------------------------
def columns(paths) -> list:
    cols = ["machine", "record", "file", "converged", "at_optimum", "searched", "chi_square", "rows", "iterations"]
    for p in paths:
        cols += [p, f"{p}.std", f"{p}.lower90", f"{p}.upper90"]
    return [*cols, "reason"]


def rows(fleet: Fleet) -> list:
    """One dict per machine and record (the `columns`)."""
    out = []
    for r in fleet.records:
        row = {
            "machine": r.machine,
            "record": r.index,
            "file": "+".join(r.files),
            "converged": r.converged,
            "at_optimum": r.at_optimum,
            "searched": r.searched,
            "chi_square": r.loss,
            "rows": r.n_data,
            "iterations": r.iterations,
        }
        for k, p in enumerate(fleet.paths):
            got = not r.failed
            row[p] = r.values[k] if got else math.nan
            row[f"{p}.std"] = r.std[k] if got else math.nan
            row[f"{p}.lower90"] = r.lower[k] if got else math.nan
            row[f"{p}.upper90"] = r.upper[k] if got else math.nan
        row["reason"] = r.reason
        out.append(row)
    return out


def write_fleet_csv(fleet: Fleet, path: str | os.PathLike) -> None:
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=columns(fleet.paths))
        w.writeheader()
        for row in rows(fleet):
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})


def parquet_available() -> bool:
    try:
        import pyarrow
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return False
    return True


def write_fleet_parquet(fleet: Fleet, path: str | os.PathLike) -> bool:
    """The table as Parquet (pyarrow); False (nothing written) without pyarrow."""
    if not parquet_available():
        return False
    import pyarrow as pa
    import pyarrow.parquet as pq

    rs = rows(fleet)
    cols = columns(fleet.paths)
    pq.write_table(pa.table({c: [r[c] for r in rs] for c in cols}), str(path))
    return True


# --- JSON ------------------------------------------------------------------------------------
def record_json(r: RecordFit, paths) -> dict:
    return {
        "index": r.index,
        "file": "+".join(r.files),
        "files": list(r.files),
        "converged": r.converged,
        "searched": r.searched,
        "at_optimum": r.at_optimum,
        "reason": r.reason,
        "loss": r.loss,
        "rows": r.n_data,
        "iterations": r.iterations,
        "parameters": {
            p: {"value": r.values[k], "std": r.std[k], "lower90": r.lower[k], "upper90": r.upper[k]}
            for k, p in enumerate(paths)
        }
        if not r.failed
        else {},
    }


def record_from_json(machine: str, d: dict, paths) -> RecordFit:
    par = d.get("parameters") or {}
    get = lambda key: tuple(float(par[p][key]) for p in paths) if par else ()
    return RecordFit(
        machine,
        int(d["index"]),
        tuple(d["files"]),
        bool(d["converged"]),
        d["reason"],
        float(d["loss"]) if d["loss"] is not None else math.nan,
        int(d["rows"]),
        get("value"),
        get("std"),
        get("lower90"),
        get("upper90"),
        int(d["iterations"]),
        bool(d["searched"]),
        bool(d.get("at_optimum", d["converged"])),
    )


def fleet_json(fleet: Fleet) -> dict:
    return {
        "parameters": list(fleet.paths),
        "machines": [
            {
                "name": m.name,
                "flagged": m.flagged,
                "records": [record_json(r, fleet.paths) for r in m.records],
                "drift": [
                    {
                        "path": d.path,
                        "from": d.index_from,
                        "to": d.index_to,
                        "change": d.change,
                        "std": d.std,
                        "z": d.z,
                        "z_critical": d.z_critical,
                        "significant": d.significant,
                    }
                    for d in m.drift
                ],
            }
            for m in fleet.machines
        ],
        "summary": fleet.summary,
    }


# --- the plot --------------------------------------------------------------------------------
def plot_fleet(fleet: Fleet, path: str | os.PathLike, *, most: int = 12) -> int:
    """Each flagged machine's history (up to `most`, largest drift first): one panel per
    parameter that changed significantly somewhere, value with its 90 % interval per record.
    Returns the number of machines drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ranked = [n for n, _, _ in fleet.ranking][:most]
    by = {m.name: m for m in fleet.machines}
    sig_paths = sorted({d.path for n in ranked for d in by[n].drift if d.significant}, key=fleet.paths.index)
    if not ranked:
        fig, ax = plt.subplots(figsize=(6, 2))
        ax.text(0.5, 0.5, "no machine drifted significantly", ha="center", va="center")
        ax.axis("off")
    else:
        fig, axes = plt.subplots(len(sig_paths), 1, figsize=(8, 2.6 * len(sig_paths)), squeeze=False)
        for ax, p in zip(axes[:, 0], sig_paths):
            k = fleet.paths.index(p)
            for n in ranked:
                rs = [r for r in by[n].records if not r.failed]
                x = np.array([r.index for r in rs])
                v = np.array([r.values[k] for r in rs])
                lo = np.array([r.lower[k] for r in rs])
                hi = np.array([r.upper[k] for r in rs])
                ax.errorbar(x, v, yerr=[v - lo, hi - v], marker="o", capsize=3, label=n)
            ax.set_ylabel(p)
            ax.set_xlabel("record")
            ax.legend(fontsize="small", ncol=3)
        fig.suptitle(f"flagged machines (family-wise level {fleet.alpha:g} per machine)")
    fig.tight_layout()
    fig.savefig(Path(path))
    plt.close(fig)
    return len(ranked)


__all__ = [
    "ALPHA",
    "Drift",
    "Fleet",
    "MachineFit",
    "drift",
    "fleet_json",
    "parquet_available",
    "plot_fleet",
    "rows",
    "write_fleet_csv",
    "write_fleet_parquet",
    "z_critical",
]
