"""The batched fit of a fleet's records (`rotorjax.identify.fleet`).

Records of one template whose measurements have the same shape (the same speeds, sigmas and
layout: `shape_key`) are one `Problem` with different measured rows, and the fit loop
(`rotorjax.identify.fit`) is already vmapped over a leading axis of its data: identify's
multi-start puts starts there, a fleet puts records there. Per shape:

1. a reference: the full single-machine identification (`identify`: the global search) of
   the first record of that shape, done once;
2. per record, its own start by the run-up search batched over the records (`_Search`:
   the unbalances eliminated by variable projection, a shared screening, coordinate scans
   around two centres, a projected fit), every step one vmapped program;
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

#: the optimiser's stop reasons that mean an optimum (text, as `Identification.reason`)
OPTIMUM_REASONS = frozenset(REASONS[c] for c in CONVERGED_REASONS)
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
        at_optimum: the optimiser stopped at an optimum (a convergence reason), whether or
            not every measurement passed its acceptance test (`converged` needs both): a
            record whose noise is a little above its sigmas is at its optimum but not
            accepted, and the drift test still uses it (`_fleet_report`).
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
    at_optimum: bool = False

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
        res.reason in OPTIMUM_REASONS,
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


_PROGRAMS = {}  # Problem -> compiled helpers (the batched search, Jacobians)

#: (record, candidate) pairs per call of the compiled screening programs
SCREEN_BATCH = 256
#: coordinate scans: points per scan, half-width in the bound fraction q (each fitted value
#: between its bounds as q in (0, 1)), and sweeps over the coordinates of a record's own scans
SCAN_POINTS = 41
SCAN_HALF_WIDTH = 0.08
SCAN_SWEEPS = 2
#: a record's projected fit is a start when its chi-square per row is at most this (a record in
#: a false minimum of a run-up curve has tens to hundreds)
PROJECTED_ACCEPT = 2.0
#: iterations of a projected fit (from a start in its basin it takes 5-15; the vmapped loop
#: runs until its slowest member stops)
PROJECTED_ITERATIONS = 40


def _logit(q):
    return np.log(q) - np.log1p(-q)


def _sigmoid(u):
    return 1.0 / (1.0 + np.exp(-u))


class _Search:
    """The run-up search of `kinds._search` batched over records, with the unbalances
    eliminated by variable projection (the projected problem has only the support values).

    A run-up curve's loss has a basin a few percent wide around each peak's true speed (a
    predicted peak beside the measured one sees a false minimum across a ridge), narrower
    than a fleet's machine-to-machine scatter: neither the shape's reference optimum nor a
    Latin hypercube over the bounds lands in it reliably. Per chunk of records:

    1. shared designs (their models do not depend on the record, so each costs one forced
       response per candidate for the whole chunk, vmap batching only what depends on the
       data): the search's Latin hypercube over the bounds, and a coordinate scan around the
       reference's optimum (`SCAN_POINTS` points within +-`SCAN_HALF_WIDTH` of each value's
       bound fraction, the others held);
    2. per record a start: the reference with every coordinate moved to its own scan's best
       for this record (the peaks' basins are nearly separate coordinates: a stiffness per
       peak), and a projected Levenberg-Marquardt fit from it on the thinned curves;
    3. a record whose projected chi-square per row is above `PROJECTED_ACCEPT`: a projected fit
       from its best Latin-hypercube point; if still above, its own coordinate scans
       (`SCAN_SWEEPS` sweeps from the better point, moving to each scan's best) and another
       projected fit;
    4. the full-curve start with its unbalances solved linearly.
    """

    def __init__(self, problem, found):
        _gone, kept, cols = found
        self.kept, self.cols = np.asarray(kept), cols
        self.thin = _search._thinned(problem, make_problem)
        ev, res = _search._projected(self.thin, cols, kept)
        self.residuals = res

        def loss(u_kept, data):
            r = res(u_kept, data)
            return r @ r

        per_record = {"hz": 0, "pairing": None}
        # shared (C, k) candidates x (N records) -> (N, C) losses
        self.screen = jax.jit(jax.vmap(jax.vmap(loss, in_axes=(0, None)), in_axes=(None, per_record)))
        # per-record (N, C, k) candidates -> (N, C) losses
        self.screen_each = jax.jit(jax.vmap(jax.vmap(loss, in_axes=(0, None)), in_axes=(0, per_record)))
        self.values = jax.jit(jax.vmap(lambda u, d: ev(u, d)[1:], in_axes=(0, per_record)))

    def thin_rows(self, measurements, rotor, unbalances):
        return np.asarray(make_plan(_search.thinned_measurements(measurements), rotor, unbalances).measured)

    def _losses(self, fn, cands, data, n, shared):
        """fn over candidates in slices of about SCREEN_BATCH (record, candidate) pairs (shared
        candidates: SCREEN_BATCH candidates a call)."""
        c = cands.shape[0] if shared else cands.shape[1]
        step = min(c, SCREEN_BATCH if shared else max(1, SCREEN_BATCH // n))
        axis = 0 if shared else 1
        pad = np.concatenate([cands, np.repeat(np.take(cands, [-1], axis=axis), (-c) % step, axis=axis)], axis=axis)
        parts = [
            np.asarray(fn(jnp.asarray(np.take(pad, np.arange(i, i + step), axis=axis)), data))
            for i in range(0, pad.shape[axis], step)
        ]
        loss = np.concatenate(parts, axis=1)[:, :c]
        return np.where(np.isfinite(loss), loss, np.inf)

    def _projected_fit(self, u0, hz, tpair):
        """Projected fits from u0 (M, k) on rows hz (M, rows): (u (M, k), loss (M,))."""
        m = u0.shape[0]
        batch = {
            "hz": jnp.asarray(hz),
            "pairing": jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (m, *a.shape)), tpair),
        }
        opts = FitOptions(tolerance=1e-8, max_iterations=PROJECTED_ITERATIONS, quiet=True)
        res = fit(self.residuals, jnp.asarray(u0), batch, self.thin.n_data, options=opts)
        loss = np.asarray(res.loss)
        return np.array(res.u), np.where(np.isfinite(loss), loss, np.inf)  # writable copies

    def _grid(self, centres, j, offsets):
        """(M, G, k): each centre with coordinate j on the grid (bound fraction +- offsets)."""
        grid = np.clip(_sigmoid(centres[:, j])[:, None] + offsets[None], 1e-4, 1 - 1e-4)
        cands = np.repeat(centres[:, None], len(offsets), axis=1)
        cands[:, :, j] = _logit(grid)
        return cands

    def starts(self, problem, u_ref, thin_hz, pairing, seed=0):
        """(N, P) starts of the full fit, one per record (thinned rows `thin_hz` (N, rows)), and
        the number of records that needed their own scans."""
        par = problem.parameterisation
        k = len(self.kept)
        n = thin_hz.shape[0]
        tpair = jax.tree_util.tree_map(jnp.asarray, pairing)
        data = {"hz": jnp.asarray(thin_hz), "pairing": tpair}
        scanned = 0
        if k:
            ref = np.asarray(u_ref)[self.kept]
            offsets = np.linspace(-SCAN_HALF_WIDTH, SCAN_HALF_WIDTH, SCAN_POINTS)
            # 1. shared designs: the Latin hypercube, and the scans around the reference
            q = _search._latin_hypercube(_search.screen_size(problem), k, np.random.default_rng(seed))
            lhs = _logit(q)
            scans = [self._grid(ref[None], j, offsets)[0] for j in range(k)]  # k x (G, k)
            loss = self._losses(self.screen, np.concatenate([lhs, *scans]), data, n, shared=True)
            best_lhs = lhs[np.argmin(loss[:, : len(lhs)], axis=1)]
            moved = np.repeat(ref[None], n, axis=0)
            for j in range(k):
                part = loss[:, len(lhs) + j * SCAN_POINTS : len(lhs) + (j + 1) * SCAN_POINTS]
                moved[:, j] = scans[j][np.argmin(part, axis=1), j]
            # 2. a projected fit from the scans' start
            u_kept, l_kept = self._projected_fit(moved, thin_hz, tpair)
            limit = PROJECTED_ACCEPT * self.thin.n_data
            # 3. the records still in a false minimum: from their best Latin-hypercube point,
            # then their own coordinate scans from the better of the two
            bad = np.nonzero(l_kept > limit)[0]
            if len(bad):
                u3, l3 = self._projected_fit(best_lhs[bad], thin_hz[bad], tpair)
                better = l3 < l_kept[bad]
                u_kept[bad[better]], l_kept[bad[better]] = u3[better], l3[better]
                bad = np.nonzero(l_kept > limit)[0]
            scanned = len(bad)
            if scanned:
                centres = u_kept[bad]
                sub = {"hz": jnp.asarray(thin_hz[bad]), "pairing": tpair}
                for _ in range(SCAN_SWEEPS):
                    for j in range(k):
                        cands = self._grid(centres, j, offsets)
                        ls = self._losses(self.screen_each, cands, sub, len(bad), shared=False)
                        centres = cands[np.arange(len(bad)), np.argmin(ls, axis=1)]
                u3, l3 = self._projected_fit(centres, thin_hz[bad], tpair)
                better = l3 < l_kept[bad]
                u_kept[bad[better]] = u3[better]
        else:
            u_kept = np.zeros((n, 0))
        got = self.values(jnp.asarray(u_kept), data)
        xs, kgs, phs = (np.asarray(a) for a in got)
        U = np.repeat(np.asarray(u_ref)[None], n, axis=0)
        for i in range(n):
            u = _search.with_unbalances(par, self.cols, xs[i], kgs[i], phs[i])
            if np.all(np.isfinite(u)) and np.all(np.isfinite(xs[i])):
                U[i] = u
        return U, scanned


def _programs(problem):
    if problem in _PROGRAMS:
        return _PROGRAMS[problem]
    found = _search._unbalance_columns(problem)
    search = None
    if found is not None and problem.plan.response is not None and problem.plan.response.phased:
        search = _Search(problem, found)
    full = problem.full_model
    jac = jax.jit(jax.vmap(jax.jacfwd(full.residuals_z)))
    res = jax.jit(jax.vmap(full.residuals_z))
    nat = jax.jit(jax.vmap(problem.parameterisation.natural_from_u))
    _PROGRAMS[problem] = (search, jac, res, nat)
    return _PROGRAMS[problem]


def _padded(n):
    return 1 << max(n - 1, 0).bit_length()


def fit_group(template: Template, key, items, options: FitOptions, *, search=True, pad_to=1) -> list:
    """RecordFits of records of one shape, `items` [(RecordSpec, measurements, rows)], fitted
    as one vmapped batch (padded to a power of two, at least `pad_to`: chunks of one run share
    the compiled loop), each record from its own start (`_Search.starts`; the shape's
    reference where no unbalance is fitted with a phased curve: the spectral kinds' losses are
    smooth in the supports)."""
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
    search_ = _programs(problem)[0]
    if search_ is None:  # no unbalance to project away: every record from the reference
        U0 = np.repeat(np.asarray(u_ref)[None], N, axis=0)
    else:
        rows = [search_.thin_rows(ms, template.study.rotor, param.unbalances) for _, ms, _ in items]
        U0, _scanned = search_.starts(problem, u_ref, np.stack(rows + [rows[-1]] * (N - n)), pairing)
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
                int(reasons[i]) in CONVERGED_REASONS,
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
