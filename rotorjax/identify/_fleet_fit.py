"""The batched fit of a fleet's records (`rotorjax.identify.fleet`).

Records of one template whose measurements have the same shape (the same speeds, sigmas and
layout: `shape_key`) are one `Problem` with different measured rows, and the fit loop
(`rotorjax.identify.fit`) is already vmapped over a leading axis of its data: identify's
multi-start puts starts there, a fleet puts records there. Per shape:

1. a reference: the full single-machine identification (`identify`: the global search) of
   the first record of that shape, done once;
2. per record, a start at the reference's optimum with the unbalances solved linearly for the
   record's own curves (the variable projection of `rotorjax.identify.kinds._search`, one
   vmapped call): a machine's unbalance (amount and phase) is its own, its supports near
   the design's;
3. one compiled Levenberg-Marquardt loop over all records of a chunk (padded to a power of
   two, so that chunks share the program), then one vmapped Jacobian for the Laplace
   covariance of every record;
4. a record whose batched fit does not converge to an acceptable chi-square is fitted
   again by the full single-machine identification (`RecordFit.searched`).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from ._config import ConfigError, study_from_dict
from ._fit import CONVERGED_REASONS, REASONS, FitOptions, fit
from ._fleet_manifest import RecordSpec, record_measurements, record_tables
from ._parameters import parameterise
from ._problem import make_problem
from ._uncertainty import analyse
from .kinds import _search, make_plan, within

#: z of a two-sided 90 % interval
Z90 = 1.6448536269514722
#: measured-value fields of a measurement (they differ between records of one shape)
MEASURED_FIELDS = ("file", "amplitude", "phase_deg", "value", "hz", "real", "imag", "magnitude", "shape")


@dataclasses.dataclass(frozen=True)
class RecordFit:
    """The fit of one record.

    Fields:
        machine, index: the machine and the record's place in its history (0 first).
        files: the record's files as the manifest names them.
        converged: the optimiser converged and every measurement is within accept_sigma
            (as `identify` decides); False for a record that could not be read.
        reason: the optimiser's stop reason, or the one-line reason the record failed.
        loss: chi-square at the optimum (NaN when failed); n_data: residual rows.
        values, std: fitted values and first-order std in the parameters' units.
        lower, upper: 90 % intervals (Laplace, in the fit's coordinates: log scale
            multiplicative).
        iterations: Levenberg-Marquardt iterations; searched: fitted by the full
            single-machine search (the reference, or a record the batched fit missed).
    """

    machine: str
    index: int
    files: tuple
    converged: bool
    reason: str
    loss: float = math.nan
    n_data: int = 0
    values: tuple = ()
    std: tuple = ()
    lower: tuple = ()
    upper: tuple = ()
    iterations: int = 0
    searched: bool = False

    @property
    def failed(self) -> bool:
        return not self.values


def _freeze(v):
    if isinstance(v, np.ndarray):
        return ("array", v.shape, v.tobytes())
    if isinstance(v, (tuple, list)):
        return tuple(_freeze(x) for x in v)
    return repr(v)


def shape_key(measurements, plan) -> tuple:
    """What records must share to share a program: every measurement field except the measured
    values, and the rows' sigmas (a kind with other measured fields is keyed by them too: it
    is batched only with records of equal values, never wrongly)."""
    parts = []
    for m in measurements:
        fields = []
        for f in dataclasses.fields(m):
            v = getattr(m, f.name)
            if f.name in MEASURED_FIELDS:
                fields.append((f.name, v is None, np.shape(v)))
            else:
                fields.append((f.name, _freeze(v)))
        parts.append((type(m).__name__, tuple(fields)))
    return (tuple(parts), np.asarray(plan.sigma).tobytes())


_SHAPES = {}  # template identity -> (problems, references)


class Template:
    """A fleet's study template in one process: the template table, the study (its model,
    parameters, options), and per shape the `Problem` and the reference start (compiled
    programs are per `Problem`, so every chunk of a shape reuses them)."""

    def __init__(self, data, name, base, manifest_base, first: RecordSpec):
        self.data, self.name, self.base, self.manifest_base, self.first = data, name, base, manifest_base, first
        try:
            self.study = study_from_dict(record_tables(data, first, manifest_base), source=name, base=base)
        except ConfigError as exc:
            raise ConfigError(f"record {first.machine}[{first.index}]: {exc}") from None
        s = self.study
        self.parameterisation = parameterise(s.parameters, s.rotor, s.unbalances)
        # per shape: the Problem and the reference, shared by every fleet of this template in
        # the process (their compiled programs with them)
        shared = _SHAPES.setdefault((name, str(base), repr(data)), ({}, {}))
        self.problems = shared[0]  # shape key -> Problem
        self.references = shared[1]  # shape key -> (u or None, RecordFit, (manifest folder, RecordSpec))
        self.loaded = {}  # (machine, index) -> (measurements, rows, key) or an error line

    @property
    def paths(self) -> tuple:
        return tuple(p.path for p in self.parameterisation.parameters)

    def load(self, rec: RecordSpec):
        """(measurements, measured rows, shape key) of a record, or its one-line error (str)."""
        k = (rec.machine, rec.index)
        if k not in self.loaded:
            try:
                ms = record_measurements(self.study, self.data, rec, self.manifest_base, self.name)
                plan = make_plan(ms, self.study.rotor, self.parameterisation.unbalances)
                self.loaded[k] = (ms, np.asarray(plan.measured), shape_key(ms, plan))
            except ConfigError as exc:
                self.loaded[k] = str(exc)
        return self.loaded[k]

    def problem(self, key, measurements):
        if key not in self.problems:
            self.problems[key] = make_problem(self.study.rotor, self.parameterisation, measurements)
        return self.problems[key]

    def study_for(self, measurements):
        return dataclasses.replace(self.study, measurements=tuple(measurements))


def _intervals(param, z, s_nat):
    """(values, std, lower, upper) in the parameters' units from natural z and its std."""
    x = np.asarray(param.values_from_natural(jnp.asarray(z)))
    std, lo, hi = [], [], []
    for p, xi, si in zip(param.parameters, x, s_nat):
        if p.scale == "log":
            std.append(float(xi * si))
            lo.append(float(xi * math.exp(-Z90 * si)) if math.isfinite(si) else 0.0)
            hi.append(float(xi * math.exp(Z90 * si)) if math.isfinite(si) else math.inf)
        else:
            std.append(float(si))
            lo.append(float(xi - Z90 * si))
            hi.append(float(xi + Z90 * si))
    return tuple(float(v) for v in x), tuple(std), tuple(lo), tuple(hi)


def from_identification(rec: RecordSpec, res) -> RecordFit:
    """A `RecordFit` of a single-machine `Identification`."""
    param = res.problem.parameterisation
    values, std, lo, hi = _intervals(param, res.z, np.asarray(res.uncertainty.std))
    return RecordFit(
        rec.machine,
        rec.index,
        tuple(f for _, f in rec.files),
        bool(res.converged),
        res.reason if res.converged else res.message,
        float(res.loss),
        int(res.problem.n_data),
        values,
        std,
        lo,
        hi,
        int(res.iterations),
        True,
    )


def reference(template: Template, key, rec, measurements, quiet=True):
    """(u or None, its `RecordFit`, RecordSpec): the full single-machine identification of one
    record of a shape (the batch's start), once per shape (picklable: a Ray task takes it)."""
    from ._study import identify

    if key not in template.references:
        res = identify(template.study_for(measurements), quiet=quiet)
        template.references[key] = (
            np.asarray(res.u) if res.converged else None,
            from_identification(rec, res),
            (template.manifest_base, rec),
        )
    return template.references[key]


_PROGRAMS = {}  # Problem -> compiled helpers (vmapped starts, Jacobians)


def _programs(problem):
    if problem in _PROGRAMS:
        return _PROGRAMS[problem]
    par = problem.parameterisation
    found = _search._unbalance_columns(problem)
    starts = None
    if found is not None and problem.plan.response is not None and problem.plan.response.phased:
        _, kept, cols = found
        ev, _ = _search._projected(problem, cols, kept)
        kept = np.asarray(kept)

        def one(u_ref, data):
            _, x, kg, ph = ev(u_ref[kept], data)
            return x, kg, ph

        starts = (jax.jit(jax.vmap(one, in_axes=(None, 0))), cols)
    full = problem.full_model
    jac = jax.jit(jax.vmap(jax.jacfwd(full.residuals_z)))
    res = jax.jit(jax.vmap(full.residuals_z))
    nat = jax.jit(jax.vmap(par.natural_from_u))
    _PROGRAMS[problem] = (starts, jac, res, nat)
    return _PROGRAMS[problem]


def _start_points(problem, u_ref, data):
    """(N, P) starts: the reference with each record's unbalances solved linearly."""
    starts, *_ = _programs(problem)
    n = data["hz"].shape[0]
    U = np.repeat(np.asarray(u_ref)[None], n, axis=0)
    if starts is None:
        return U
    fn, cols = starts
    xs, kgs, phs = (np.asarray(a) for a in fn(jnp.asarray(u_ref), data))
    par = problem.parameterisation
    for i in range(n):
        x = np.array(xs[i])
        ok = np.all(np.isfinite(x))
        for (a, b), g, p in zip(cols, kgs[i], phs[i]):
            lo, hi = par.parameters[b].lower, par.parameters[b].upper
            p = p + 360.0 * max(np.ceil((lo - p) / 360.0), 0.0) - 360.0 * max(np.ceil((p - hi) / 360.0), 0.0)
            x[a], x[b] = g, min(max(p, lo + 1e-9 * (hi - lo)), hi - 1e-9 * (hi - lo))
            ok = ok and np.isfinite(g) and np.isfinite(p)
        if ok:
            U[i] = np.asarray(par.init(x))
    return U


def _padded(n):
    return 1 << max(n - 1, 0).bit_length()


def fit_group(template: Template, key, items, options: FitOptions, *, search=True, pad_to=1) -> list:
    """RecordFits of records of one shape, `items` [(RecordSpec, measurements, rows)], fitted
    as one vmapped batch from the shape's reference (padded to a power of two, at least
    `pad_to`: chunks of one run share the compiled loop)."""
    problem = template.problem(key, items[0][1])
    param = problem.parameterisation
    u_ref, ref, ref_rec = reference(template, key, items[0][0], items[0][1])
    ref_rec = ref_rec[1] if ref_rec[0] == template.manifest_base else None
    if u_ref is None:  # no start for the batch: each record on its own search
        return [_searched(template, rec, ms, ref if rec == ref_rec else None) for rec, ms, _ in items]
    n = len(items)
    N = max(_padded(n), _padded(pad_to))
    hz = np.stack([rows for _, _, rows in items] + [items[-1][2]] * (N - n))
    pairing, _ = problem.pair_at(u_ref, check=False)
    data = {
        "hz": jnp.asarray(hz),
        "pairing": jax.tree_util.tree_map(lambda a: jnp.broadcast_to(jnp.asarray(a), (N, *np.shape(a))), pairing),
    }
    U0 = _start_points(problem, u_ref, data)
    res = jax.block_until_ready(
        fit(
            problem.residuals_u, jnp.asarray(U0), data, problem.n_data, options=dataclasses.replace(options, quiet=True)
        )
    )
    _, jac, resid, nat = _programs(problem)
    Z = nat(res.u)
    J = np.asarray(jac(Z, data))
    R = np.asarray(resid(Z, data))
    Z = np.asarray(Z)
    reasons = np.asarray(res.reason)
    out = []
    for i, (rec, ms, _) in enumerate(items):
        r = R[i]
        loss = float(r @ r)
        ok = int(reasons[i]) in CONVERGED_REASONS and bool(np.all(within(problem.plan, r, template.study.accept_sigma)))
        if not ok and search:
            out.append(_searched(template, rec, ms, ref if rec == ref_rec else None))
            continue
        unc = analyse(J[i], problem.n_data, param.column_scales)
        values, std, lo, hi = _intervals(param, Z[i], np.asarray(unc.std))
        reason = REASONS[int(reasons[i])]
        if not ok:
            reason = f"not converged: {reason}; chi-square {loss:.4g} for {problem.n_data} rows"
        out.append(
            RecordFit(
                rec.machine,
                rec.index,
                tuple(f for _, f in rec.files),
                ok,
                reason,
                loss,
                problem.n_data,
                values,
                std,
                lo,
                hi,
                int(np.asarray(res.iterations)[i]),
                False,
            )
        )
    return out


def _searched(template, rec, ms, done=None):
    from ._study import identify

    return done if done is not None else from_identification(rec, identify(template.study_for(ms), quiet=True))


def failed(rec: RecordSpec, reason: str) -> RecordFit:
    return RecordFit(rec.machine, rec.index, tuple(f for _, f in rec.files), False, reason)


def fit_records(template: Template, recs, options: FitOptions, *, search=True, pad_to=1) -> list:
    """RecordFits of `recs` (in their order): unreadable records fail alone with their line,
    the others are grouped by shape and fitted in batches."""
    groups, out = {}, {}
    for rec in recs:
        got = template.load(rec)
        if isinstance(got, str):
            out[(rec.machine, rec.index)] = failed(rec, got)
            continue
        ms, rows, key = got
        groups.setdefault(key, []).append((rec, ms, rows))
    for key, items in groups.items():
        for fitted in fit_group(template, key, items, options, search=search, pad_to=pad_to):
            out[(fitted.machine, fitted.index)] = fitted
    return [out[(r.machine, r.index)] for r in recs]


__all__ = ["MEASURED_FIELDS", "Z90", "RecordFit", "Template", "fit_group", "fit_records", "shape_key"]
