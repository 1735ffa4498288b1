"""A synthetic fleet from a study template (tests and benchmarks/fleet.py): per machine
seeded values around nominal, seeded drifts on some machines, run-up curves predicted by the
template's model and measured with the template's noise (its sigma_rel and sigma_phase_deg,
exactly the noise model of the response-curve residuals), written as CSV records with a
manifest."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from .._float64 import float64
from ._fleet_manifest import PLACEHOLDER, FleetError, RecordSpec, template_keys
from ._tables import read_toml


@dataclasses.dataclass(frozen=True)
class SyntheticFleet:
    """What `synthetic_fleet` wrote: the manifest, the truth per machine and record
    ({name: ((value per parameter), ...)}), the drifting machines and what drifted."""

    manifest: Path
    paths: tuple
    truth: dict
    drifting: dict  # {name: (path, record index it changed at, factor)}


def _stub(path: Path, rpm):
    lines = ["rpm,amplitude,phase_deg"] + [f"{r:.10g},1e-6,0" for r in rpm]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


@float64
def synthetic_fleet(
    template,
    folder,
    *,
    machines: int = 20,
    records: int = 2,
    drifting: float = 0.2,
    seed: int = 0,
    rpm=None,
    nominal: dict | None = None,
    scatter: float = 0.1,
    drift: tuple = (0.1, 0.25),
) -> SyntheticFleet:
    """Write a fleet of `machines` x `records` run-up records of `template` into `folder`.

    Arguments:
        template: a study whose measurements read ``file = "{record.KEY}"`` (or "{record}"),
            all of kind response_curve with a phase.
        rpm: the speeds of every record (default 100..2800 rpm, 271 points).
        nominal: {path: value} of the design (default: the template model's values).
        scatter: machine-to-machine spread: log-normal std of log-scale values (10 %);
            unbalance phases uniform over the circle.
        drifting: the fraction of machines (rounded, at least 1) whose one support value
            (a parameter not of an unbalance) changes by a factor 1 +- U(drift) at one
            record after the first; the others keep their values.

    Returns:
        A `SyntheticFleet`.
    """
    from ._config import study_from_dict
    from ._fleet_manifest import record_tables
    from ._parameters import parameterise
    from ._problem import make_problem

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    data, tname, tbase = read_toml(template, "study")
    keys = sorted(template_keys(data, tname), key=lambda k: k or "")
    per = []  # the placeholder key of each templated measurement, in order
    for t in data["measurement"]:
        hit = PLACEHOLDER.match(t.get("file", "")) if isinstance(t.get("file"), str) else None
        if hit is None:
            raise FleetError(f"synthetic_fleet: {tname}: every measurement must read a record ({{record}})")
        per.append(hit.group(1))
    rpm = np.linspace(100.0, 2800.0, 271) if rpm is None else np.asarray(rpm, dtype=float)
    stub = RecordSpec("stub", 0, tuple((k or "", f"_stub_{k or 'x'}.csv") for k in keys))
    for _, f in stub.files:
        _stub(folder / f, rpm)
    study = study_from_dict(record_tables(data, stub, folder), source=tname, base=tbase)
    for m in study.measurements:
        if m.kind != "response_curve" or m.phase_deg is None:
            raise FleetError(f"synthetic_fleet: measurement {m.name!r}: only phased response curves are synthesised")
    param = parameterise(study.parameters, study.rotor, study.unbalances)
    problem = make_problem(study.rotor, param, study.measurements, reduction="full")
    paths = tuple(p.path for p in param.parameters)
    x0 = np.asarray(param.initial, dtype=float)
    for path, v in (nominal or {}).items():
        if path not in paths:
            raise FleetError(f"synthetic_fleet: nominal: {path!r} is not a fitted parameter ({', '.join(paths)})")
        x0[paths.index(path)] = v
    rng = np.random.default_rng(seed)
    n_drift = max(1, round(drifting * machines))
    drifters = set(rng.choice(machines, size=n_drift, replace=False).tolist())
    support = [k for k, p in enumerate(paths) if not p.startswith("unbalance.")]
    sig_log = [np.asarray(m.sigma_log) for m in study.measurements]
    sig_ph = [np.radians(m.sigma_phase_deg) for m in study.measurements]
    truth, drifted, lines = {}, {}, []
    pairing = problem.data(problem.pair_at(param.init(), check=False)[0])
    for i in range(machines):
        name = f"M-{i + 1:03d}"
        x = x0.copy()
        for k, p in enumerate(param.parameters):
            if paths[k].endswith("phase_deg"):
                x[k] = rng.uniform(-180.0, 180.0)
            elif p.scale == "log":
                x[k] = x0[k] * np.exp(scatter * rng.standard_normal())
            else:
                x[k] = x0[k] + scatter * abs(x0[k]) * rng.standard_normal()
            x[k] = min(max(x[k], p.lower * 1.01), p.upper * 0.99) if p.lower > 0 else x[k]
        hist = []
        at, k_d, factor = None, None, 1.0
        if i in drifters:
            at = int(rng.integers(1, records)) if records > 1 else None
            k_d = int(rng.choice(support))
            factor = 1.0 + rng.choice([-1.0, 1.0]) * rng.uniform(*drift)
            drifted[name] = (paths[k_d], at, factor)
        recs = []
        for j in range(records):
            xj = x.copy()
            if at is not None and j >= at:
                xj[k_d] *= factor
            hist.append(tuple(float(v) for v in xj))
            z = param.natural_from_values(jnp.asarray(xj))
            rows = np.asarray(problem.evaluate_z(z, pairing)[0])
            files = {}
            for m, s, sl, sp, key in zip(study.measurements, problem.plan.slices, sig_log, sig_ph, per):
                n = m.points
                ln_a = rows[s][:n] + sl * rng.standard_normal(n)
                ph = rows[s][n:] + sp * rng.standard_normal(n)
                f = f"{name}/r{j}_{key or 'x'}.csv"
                (folder / name).mkdir(exist_ok=True)
                body = [
                    f"{r:.10g},{a:.10e},{np.degrees(np.angle(np.exp(1j * q))):.8f}"
                    for r, a, q in zip(m.rpm, np.exp(ln_a), ph)
                ]
                (folder / f).write_text("rpm,amplitude,phase_deg\n" + "\n".join(body) + "\n", encoding="utf-8")
                files[key] = f
            recs.append(files)
        truth[name] = tuple(hist)
        if keys == [None]:
            plain = ", ".join(f'"{r[None]}"' for r in recs)
            lines.append(f'[[machine]]\nname = "{name}"\nrecords = [{plain}]\n')
        else:
            tables = ", ".join("{" + ", ".join(f'{k} = "{r[k]}"' for k in keys) + "}" for r in recs)
            lines.append(f'[[machine]]\nname = "{name}"\nrecords = [{tables}]\n')
    for _, f in stub.files:
        (folder / f).unlink()
    rel = os.path.relpath(Path(template).resolve(), folder.resolve())
    manifest = folder / "fleet.toml"
    manifest.write_text(f'study = "{rel}"\n\n' + "\n".join(lines), encoding="utf-8")
    return SyntheticFleet(manifest, paths, truth, drifted)


__all__ = ["SyntheticFleet", "synthetic_fleet"]
