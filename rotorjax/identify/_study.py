"""A study end to end: residuals, pairing, the multi-start fit, re-pairing, uncertainty and
the diagnosis of unreachable targets."""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Sequence
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .._compile import compile_bound_jit
from ..eigen import choose_solver
from ..model import Rotor, get_value, replace_values, value_paths
from ..reduction import frozen_basis
from . import kinds
from ._fit import (
    ABANDONED_REASONS,
    CONVERGED_REASONS,
    PROGRESS,
    REASONS,
    FitOptions,
    chi2_quantile,
    cluster,
    default_candidates,
    default_starts,
    design_u,
    distinct_best,
    fit,
    screen,
    starting_points,
)
from ._parameters import Parameterisation, parameterise
from ._peaks import QUANTITIES, band_peaks
from ._uncertainty import Uncertainty, analyse
from .kinds import describe_pairing, kind_of
from .kinds.response_peak import peak_spec
from .kinds.spectral import Layout, PairingError, check_measurements, nearest, pair, spectra

#: |d chi-square / d z| (z: the fitted coordinate) above which a bound at the fit counts as binding
BINDING_GRADIENT = 1e-6


class Evaluation(NamedTuple):
    """One evaluation of a problem at natural coordinates z (`Problem.evaluate_and_jacobian_z`)."""

    predicted: jax.Array  # predicted rows
    position: jax.Array  # 0-based position of each measurement's paired mode (0: none)
    whirl: jax.Array  # whirl code of each paired mode, critical speed or peak (+1 / -1, 0: none)
    residuals: jax.Array  # weighted residuals, measurement rows then priors
    jacobian: jax.Array  # d residuals / dz


@dataclasses.dataclass(frozen=True, eq=False)
class Problem:
    """Weighted residuals of one study as pure functions (hashable by identity, so the
    compiled fit loop is reused for every pairing and every data set of the problem).

    Every measurement contributes residual rows (`rotorjax.identify.kinds`: one for a
    frequency or a peak, one or two per point of a curve). The data argument is a dict: "hz"
    (measured rows, shape (R,): Hz, m, ln amplitude, phase in radians, as the kinds lay them
    out) and "pairing" (the arrays of `rotorjax.identify.pair`). `residuals_z(z, data)` takes
    natural coordinates, `residuals_u(u, data)` unconstrained ones. The first `n_data`
    residuals are (predicted - measured) / sigma (angle rows wrapped), then the priors.
    """

    rotor: object
    parameterisation: Parameterisation
    measurements: tuple
    plan: kinds.Plan
    reduction: object = "full"  # "full" or the basis size of the modes / critical speeds (`fit_basis`)

    @property
    def layout(self) -> Layout:
        """The spectral measurements' `Layout` (indices relative to `plan.spectral`)."""
        return self.plan.layout

    @property
    def n_data(self) -> int:
        """Number of measurement residual rows."""
        return int(self.plan.measured.shape[0])

    @property
    def sigma(self) -> np.ndarray:
        return self.plan.sigma

    @property
    def measured(self) -> np.ndarray:
        return self.plan.measured

    def rotor_at(self, z):
        p = self.parameterisation
        return p.apply_values(self.rotor, p.values_from_natural(z))

    def unbalance_at(self, z):
        p = self.parameterisation
        return p.unbalance_values(p.values_from_natural(z))

    def predict_z(self, z, pairing, *, with_whirl: bool = False):
        """(predicted rows, 0-based paired positions per measurement) at natural coordinates z.

        On a reduced problem the modes are projected on the basis of the model at z, rebuilt
        from its values but differentiated as a frozen basis (`rotorjax.reduction.FrozenBasis`):
        the values are the rebuilt basis's (accurate at every iterate), and a Jacobian no longer
        carries the derivative of a full-size rest-mode solve, which made most of a fit
        iteration's cost and of its compilation. The frozen derivative differs from the exact one
        to first order in the basis error (~1e-5 relative where the frequencies agree to 1e-11),
        which only slows the Gauss-Newton step by as much; the optimum is the reduced model's,
        and the covariance is computed on the full model."""
        rotor = self.rotor_at(z)
        reduction = self.reduction
        if reduction != "full":
            frozen = jax.tree_util.tree_map(jax.lax.stop_gradient, rotor)
            reduction = frozen_basis(frozen, choose_solver(rotor, None), reduction)
        return kinds.predict(self.plan, rotor, self.unbalance_at(z), pairing, reduction, with_whirl=with_whirl)

    def residuals_z(self, z, data):
        rows, _ = self.predict_z(z, data["pairing"])
        r = kinds.weighted(self.plan, rows, data["hz"])
        return jnp.concatenate([r, self.parameterisation.prior_residuals(z)])

    def residuals_u(self, u, data):
        return self.residuals_z(self.parameterisation.natural_from_u(u), data)

    def weighted_rows(self, rows) -> np.ndarray:
        """(predicted - measured) / sigma of predicted rows (numpy)."""
        return np.asarray(kinds.weighted(self.plan, jnp.asarray(rows), jnp.asarray(self.measured)))

    def spectral_at_u(self, u):
        p = self.parameterisation
        x = p.values(u)
        return spectra(p.apply_values(self.rotor, x), self.layout, p.unbalance_values(x), self.reduction)

    def self_paired_residuals_z(self, z):
        """Weighted residuals at z with every measurement paired on the model at z itself
        (no pairing data): a named `mode` by its position, otherwise the nearest predicted
        natural frequency or critical speed (of the named whirl; not one-to-one, so a lower
        bound of the paired loss); response peaks as always (searched in their window). What
        the global screen evaluates at thousands of candidates in one call."""
        sp = spectra(self.rotor_at(z), self.layout, self.unbalance_at(z), self.reduction)
        hz = nearest(sp, self.layout, self.plan.spectral, jnp.asarray(self.measured)[self.plan.spectral_rows])
        rows, _ = kinds.predict(self.plan, self.rotor_at(z), self.unbalance_at(z), None, self.reduction, spectral=False)
        rows = rows.at[self.plan.spectral_rows].set(hz)
        r = kinds.weighted(self.plan, rows, jnp.asarray(self.measured))
        return jnp.concatenate([r, self.parameterisation.prior_residuals(z)])

    @functools.cached_property
    def screen_loss_u(self):
        """u -> the self-paired loss (`self_paired_residuals_z`); a stable function object
        for `rotorjax.identify.screen`."""

        def loss(u):
            r = self.self_paired_residuals_z(self.parameterisation.natural_from_u(u))
            return r @ r

        return loss

    # compiled helpers (one compilation per problem)
    @functools.cached_property
    def spectra_u(self):
        return compile_bound_jit(self.spectral_at_u)

    @functools.cached_property
    def full_model(self):
        """The same problem on the full model (itself if it is one)."""
        return self if self.reduction == "full" else dataclasses.replace(self, reduction="full")

    @functools.cached_property
    def evaluate_and_jacobian_z(self):
        """jit: (z, data) -> `Evaluation` (predicted, positions, whirl codes, residuals,
        d residuals / dz), one pass."""

        def ev(z, data):
            def res(zz):
                hz, pos, whirl = self.predict_z(zz, data["pairing"], with_whirl=True)
                r = jnp.concatenate(
                    [kinds.weighted(self.plan, hz, data["hz"]), self.parameterisation.prior_residuals(zz)]
                )
                return r, (hz, pos, whirl, r)

            J, (hz, pos, whirl, r) = jax.jacfwd(res, has_aux=True)(z)
            return Evaluation(hz, pos, whirl, r, J)

        return compile_bound_jit(ev)

    @functools.cached_property
    def evaluate_z(self):
        """jit: (z, data) -> (predicted Hz, positions, residuals)."""

        def ev(z, data):
            hz, pos = self.predict_z(z, data["pairing"])
            return hz, pos, self.residuals_z(z, data)

        return compile_bound_jit(ev)

    @functools.cached_property
    def jacobian_z(self):
        """jit: (z, data) -> d residuals / dz (forward mode)."""
        return compile_bound_jit(jax.jacfwd(self.residuals_z))

    def pair_at(self, u, *, check: bool = True):
        """Pairing arrays and start positions (per measurement) on the model at unconstrained u.
        A study of response peaks alone has nothing to pair: with `check`, the model at u must
        have each peak in its window (PairingError), else nothing is evaluated (positions 0).

        Raises PairingError also for a response peak or curve on a model without damping
        (every bearing c = 0 there): its run-up peaks are infinite (use critical speeds)."""
        responses = [m for m in self.plan.spectral if kind_of(m).needs_damping]
        responses += [self.measurements[i] for i in self.plan.response_index]
        if responses:
            rotor = self.parameterisation.apply(self.rotor, jnp.asarray(u, dtype=float))
            # a bearing's coefficient may be a table over speed; a damped housing damps too
            if not any(s.is_damped for s in rotor.supports):
                m = responses[0]
                raise PairingError(
                    f"measurement {m.name!r}: the model has no damping (every support cxx, cyy, cxy, cyx is 0), "
                    "so its unbalance response peaks are infinite; give "
                    'the bearings damping or use kind = "critical_speed"'
                )
        lay = self.layout
        if not lay.pairs:
            # response peaks only: nothing to pair (each peak is searched in its window at every
            # iterate), so no program of its own; that the model at u has every peak is read off
            # the full-model evaluation that every check after a fit runs (`evaluate_and_jacobian_z`)
            pairing = {}
            if not (check and lay.parts):
                return pairing, (0,) * len(self.measurements)
            z = self.parameterisation.natural_from_u(jnp.asarray(u, dtype=float))
            e = self.full_model.evaluate_and_jacobian_z(z, self.data(pairing))
            hz, pos = np.asarray(e.predicted), np.asarray(e.position)
            for i, m in zip(self.plan.spectral_index, self.plan.spectral):
                if not np.all(np.isfinite(hz[self.plan.slices[i]])):
                    raise kind_of(m).missing(m)
            return pairing, tuple(int(k) for k in pos)
        pairing, start = pair(self.spectra_u(jnp.asarray(u, dtype=float)), self.plan.spectral, lay)
        full = [0] * len(self.measurements)
        for j, i in enumerate(self.plan.spectral_index):
            full[i] = start[j]
        return pairing, tuple(full)

    def data(self, pairing, hz=None):
        return {
            "hz": jnp.asarray(self.measured if hz is None else hz),
            "pairing": jax.tree_util.tree_map(jnp.asarray, pairing),
        }


#: a reduced basis is used inside fits from this many DOFs (smaller models are solved in full)
FIT_BASIS_MIN_DOF = 64
#: reduced-basis predictions must agree with the full model's within this many sigma at the
#: optimum, else the fit is finished on the full model
FIT_BASIS_TOLERANCE_SIGMA = 0.01


def fit_basis(rotor: Rotor, lay: Layout, *, structure: str | None = None) -> int | str:
    """Basis size of the reduced model used inside fits: the smallest whose model has 4 modes
    more than the fit computes (`Modes.count` of the natural frequencies), or "full" for small models (fewer than
    `FIT_BASIS_MIN_DOF` DOFs), when no basis would be smaller than half the model, and when
    the full model is the cheaper one: critical speeds (one pencil of the DOFs' size) and
    natural frequencies at rest of an undamped rotor (the real pencil K q = w^2 M q) cost less
    than the rebuilt basis, whose rest modes need that very solve (measured on the ACWW model at
    24 / 96 elements: 2.9 / 74 ms against 16 / 321 ms per Jacobian at rest, 8.2 / 236 ms against
    14 / 318 ms for critical speeds). Spinning natural frequencies are reduced. The basis is
    rebuilt from every iterate's model (its rest modes and their gyroscopic corrections), and
    `identify` checks the optimum on the full model."""
    from ..eigen import choose_solver, solver_path
    from ..reduction import capacity, max_size

    solver = structure or choose_solver(rotor, None)
    modes = lay.part("freq")  # `natural_frequency.Modes`: the speeds and the modes per speed
    speeds = modes.speeds if modes is not None else ()
    spinning = [s for s in speeds if s != 0.0 or not solver_path(solver).real_at_rest]
    if rotor.n_dof < FIT_BASIS_MIN_DOF or not spinning:
        return "full"
    for m in range(2, max_size(rotor, solver) // 2 + 1):
        if capacity(rotor, solver, m) >= modes.count + 4:
            return m
    return "full"


def make_problem(
    rotor: Rotor, parameterisation: Parameterisation, measurements: Sequence, *, reduction: Any = "auto"
) -> Problem:
    """The `Problem` of fitting `parameterisation` on `rotor` to `measurements` (the study's
    unbalances come with the parameterisation: `parameterise(..., unbalances)`); `reduction`:
    "auto" (`fit_basis`), "full", or a basis size."""
    measurements = tuple(measurements)
    check_measurements(measurements, rotor)
    plan = kinds.make_plan(measurements, rotor, parameterisation.unbalances)
    lay = plan.layout
    if reduction == "auto":  # sized on the model as the fit traces it (its solver path)
        seen = []
        jax.eval_shape(lambda u: seen.append(parameterisation.apply(rotor, u)) or 0.0, parameterisation.init())
        reduction = fit_basis(rotor, lay, structure=seen[0].structure)
    return Problem(rotor, parameterisation, measurements, plan, reduction)


@dataclasses.dataclass
class Identification:
    """The outcome of `identify` (everything the reports need)."""

    study: object
    problem: Problem
    converged: bool
    message: str
    loss: float
    iterations: int
    reason: str
    u: np.ndarray
    z: np.ndarray
    values: np.ndarray
    initial: np.ndarray
    at_bound: list
    predicted_start: np.ndarray
    predicted: np.ndarray
    position: np.ndarray
    whirl: list
    uncertainty: Uncertainty
    history: np.ndarray  # (iterations + 1, starts), NaN after each start stopped
    start_losses: np.ndarray
    start_converged: np.ndarray
    best_start: int
    repaired: list
    helpers: list  # [(path, dloss/dln x, suggested factor)] for unreached targets
    binding: list  # [(path, "lower"|"upper", wants "higher"|"lower")]
    wall_s: float
    pairing: dict = None
    solutions: list = dataclasses.field(default_factory=list)  # distinct acceptable solutions, best first
    threshold: float = float("nan")  # chi-square below which a solution is acceptable
    candidates: int = 0  # candidates screened
    screen_s: float = 0.0
    search: str = ""  # how the starts were found (the report's global-search line)
    band: list = dataclasses.field(default_factory=list)  # `band_check` at the fit
    start_reasons: np.ndarray = None  # `REASONS` code of every start

    @property
    def abandoned_starts(self) -> int:
        """Starts the global search gave up beside a better one (`ABANDONED_REASONS`)."""
        if self.start_reasons is None:
            return 0
        return int(np.sum(np.isin(np.asarray(self.start_reasons), ABANDONED_REASONS)))

    @property
    def residual_hz(self):
        return self.predicted - self.problem.measured

    @property
    def std_values(self):
        """First-order std in the parameters' units (x * std(ln x) for log scale)."""
        out = []
        for p, x, s in zip(self.problem.parameterisation.parameters, self.values, self.uncertainty.std):
            out.append(float(x * s) if p.scale == "log" else float(s))
        return np.array(out)


def sensitivity_to_others(problem: Problem, z: jax.Array, data: Any, r: jax.Array) -> list:
    """Loss gradient w.r.t. ln x of every non-fitted, non-zero model value at z.

    Returns [(path, dloss/dln x, factor)], largest |gradient| first; `factor` is the
    first-order (Gauss-Newton) change of that value alone that would cancel the part of the
    residual it can see.
    """
    fitted = {q for p in problem.parameterisation.parameters for q in p.paths}
    rotor = problem.rotor_at(jnp.asarray(z))
    cands = []
    for path in value_paths(rotor):
        if path in fitted:
            continue
        v = float(np.asarray(get_value(rotor, path)))
        if v != 0.0 and np.isfinite(v):
            cands.append((path, v))
    if not cands:
        return []
    paths = [c[0] for c in cands]
    base = np.array([c[1] for c in cands])

    def res(t, zz):
        rr = problem.rotor_at(zz)
        rr = replace_values(rr, {p: base[i] * jnp.exp(t[i]) for i, p in enumerate(paths)})
        hz, _ = kinds.predict(problem.plan, rr, problem.unbalance_at(zz), data["pairing"], problem.reduction)
        return kinds.weighted(problem.plan, hz, data["hz"])

    J = np.asarray(compile_bound_jit(jax.jacfwd(res))(jnp.zeros(len(paths)), jnp.asarray(z)))
    rd = np.asarray(r)[: problem.n_data]
    grad = 2.0 * J.T @ rd
    out = []
    for i in np.argsort(-np.abs(grad)):
        jj = J[:, i] @ J[:, i]
        step = -(J[:, i] @ rd) / jj if jj > 0 else 0.0
        out.append((paths[i], float(grad[i]), float(np.exp(np.clip(step, -50, 50)))))
    return out


#: probability of the chi-square test that decides whether a solution fits acceptably
ACCEPT_PROBABILITY = 0.95
#: x/y mirror of a bearing field (x <-> y swaps kxx with kyy and kxy with kyx)
_MIRROR_FIELD = {
    "kxx": "kyy",
    "kyy": "kxx",
    "kxy": "kyx",
    "kyx": "kxy",
    "cxx": "cyy",
    "cyy": "cxx",
    "cxy": "cyx",
    "cyx": "cxy",
}


def _mirror_path(path: str) -> str:
    parts = path.split(".")
    if parts[0] == "bearing" and parts[-1] in _MIRROR_FIELD:
        return ".".join([*parts[:-1], _MIRROR_FIELD[parts[-1]]])
    return path


def mirror_permutation(parameterisation: Parameterisation) -> np.ndarray | None:
    """The x/y mirror as a permutation of the fitted parameters (parameter i takes the value
    of parameter perm[i]), or None when the parameters have no such image (a fitted kxx
    without its kyy, other bounds or scale) or the mirror moves nothing."""
    params = parameterisation.parameters
    key = {frozenset(p.paths): j for j, p in enumerate(params)}
    perm = []
    for p in params:
        j = key.get(frozenset(_mirror_path(q) for q in p.paths))
        if j is None:
            return None
        o = params[j]
        if (o.lower, o.upper, o.scale) != (p.lower, p.upper, p.scale):
            return None
        perm.append(j)
    if perm == list(range(len(params))):
        return None
    return np.array(perm)


def _unit_cube(u):
    return 1.0 / (1.0 + np.exp(-np.asarray(u, dtype=float)))


#: at most this many rounds of local fits (each from the next best distinct candidates) until
#: the best optimum fits acceptably, or a round after the second finds nothing better
MAX_ROUNDS = 4


def _start_rounds(problem: Problem, study, u_init, quiet=True) -> tuple:
    """Rounds of starting points, each (B, P): the initial values and the best distinct
    candidates of the screen first, then the next best distinct ones (see `identify`); and the
    number of candidates screened."""
    param = problem.parameterisation
    P = param.size
    B = study.starts if study.starts is not None else default_starts(P)
    n_cand = study.candidates if study.candidates is not None else default_candidates(P)
    u_init = np.asarray(u_init, dtype=float)
    if B <= 1:
        return [u_init[None, :]], 0
    if n_cand == 0:
        return [starting_points(param, B, seed=study.seed)], 0
    U = design_u(n_cand, P, study.seed)
    if not quiet:
        PROGRESS.note(f"screening {n_cand} candidates over the bounds")
    L = np.asarray(screen(problem.screen_loss_u, jnp.asarray(U)))
    q = _unit_cube(U)
    ranked = distinct_best(q, L, n_cand, min_distance=n_cand ** (-1.0 / P), exclude=[_unit_cube(u_init)])
    rest = [int(i) for i in np.argsort(L, kind="stable") if np.isfinite(L[i]) and int(i) not in set(ranked)]
    order = ranked + rest  # the distinct ones first, then the others by loss
    rounds = [np.stack([u_init] + [U[i] for i in order[: B - 1]])] if len(order) >= B - 1 else []
    k = B - 1
    while len(rounds) < MAX_ROUNDS and k + B <= len(order) and k < len(ranked):
        rounds.append(np.stack([U[i] for i in order[k : k + B]]))
        k += B
    if not rounds:  # the screen found too few finite candidates
        rounds = [starting_points(param, B, seed=study.seed)]
    return rounds, n_cand


def _local_round(problem: Problem, study, u_starts, pairings, options, repaired, reference=np.inf):
    """One vmapped local fit from `u_starts` (one pairing each), with the re-pairing and
    bound-release refits of its best start; `reference`: the best loss of earlier rounds
    (creeping starts above it are abandoned, `rotorjax.identify.ABANDON_PACE`); returns (res,
    losses, conv, best, u_best, pairing, pairings)."""
    param = problem.parameterisation
    previous = None
    for _round in range(3):
        stacked = jax.tree_util.tree_map(lambda *a: np.stack(a), *pairings)
        batch = {
            "hz": jnp.broadcast_to(jnp.asarray(problem.measured), (len(pairings), problem.n_data)),
            "pairing": jax.tree_util.tree_map(jnp.asarray, stacked),
        }
        if not options.quiet:
            PROGRESS.start(f"local fits from {len(pairings)} starts", options.max_iterations)
        try:
            res = fit(
                problem.residuals_u,
                jnp.asarray(u_starts),
                batch,
                problem.n_data,
                options=options,
                reference_loss=jnp.asarray(reference, dtype=float),
            )
            jax.block_until_ready(res)
        finally:
            PROGRESS.close()
        losses = np.asarray(res.loss)
        conv = np.isin(np.asarray(res.reason), CONVERGED_REASONS)
        best = int(np.argmin(np.where(np.isfinite(losses), losses, np.inf)))
        u_best = np.asarray(res.u[best])
        z_best = param.natural_from_u(jnp.asarray(u_best))
        # one compiled program for predictions, residuals and Jacobians (`evaluate_and_jacobian_z`),
        # on the full model, as every check after a fit: each further program costs its own
        # compilation, most of a cold run's time
        ev = problem.full_model.evaluate_and_jacobian_z
        hz_old, pos_old, _, r_old, J_best = (np.asarray(a) for a in ev(z_best, problem.data(pairings[best])))
        loss_full = float(r_old @ r_old)
        if previous is not None and not loss_full < previous[0]:
            # the refit found nothing better: keep the previous optimum
            _, res, losses, conv, best, u_best, pairing, pairings = previous
            repaired.append("the refit did not lower the loss; the previous optimum is kept")
            break
        pairing = pairings[best]
        previous = (loss_full, res, losses, conv, best, u_best, pairing, list(pairings))
        # would nearest pairing at the optimum choose other modes than the fit tracked?
        again, _ = problem.pair_at(u_best, check=False)
        hz_new, pos_new, _, _, _ = (np.asarray(a) for a in ev(z_best, problem.data(again)))
        # a parameter saturated at a bound while the loss would fall moving back inside: the
        # bounded transform's derivative vanishes there, so the fit cannot return by itself
        g_best = 2.0 * J_best.T @ r_old
        # (only where moving 2 % of the range inside would lower the loss by more than 1e-6 of
        # max(loss, 1): at an exact fit, loss ~1e-20, the gradient's sign is round-off)
        width = np.array([p.natural_bounds[1] - p.natural_bounds[0] for p in param.parameters])
        worth = np.abs(g_best) * 0.02 * width > 1e-6 * max(float(losses[best]), 1.0)
        trapped = [
            i
            for i, b in enumerate(param.at_bound(np.asarray(z_best)))
            if worth[i] and ((b == "lower" and g_best[i] < 0) or (b == "upper" and g_best[i] > 0))
        ]
        same = np.allclose(hz_old, hz_new, rtol=1e-9, atol=0.0)
        if (same and not trapped) or _round == 2:
            break
        if trapped:
            u_best = np.array(u_best)
            for i in trapped:
                u_best[i] = -4.0 if u_best[i] < 0 else 4.0  # 2 % of the range inside
            repaired.append(
                "released from a bound and refitted: " + ", ".join(param.parameters[i].path for i in trapped)
            )
        for k, m in enumerate(study.measurements):
            a, b = pos_old[k], pos_new[k]
            s_ = problem.plan.slices[k]
            fa, fb = hz_old[s_][0], hz_new[s_][0]
            if not np.allclose(hz_old[s_], hz_new[s_], rtol=1e-9, atol=0.0):
                repaired.append(
                    f"{m.name}: {describe_pairing(m, int(a))} ({fa:.4g} Hz) -> "
                    f"{describe_pairing(m, int(b))} ({fb:.4g} Hz), refitted"
                )
        # refit: the best start from its optimum with the new pairing, the others from their optima
        pairings = list(pairings)
        pairings[best] = again
        u_starts = np.array(res.u)
        u_starts[best] = u_best
    return res, losses, conv, best, u_best, pairing, pairings


def _concat_results(results):
    """One `FitResult` (numpy) of several rounds' results, starts side by side."""
    n = max(r.history.shape[0] for r in results)
    pad = lambda h: np.concatenate([np.asarray(h), np.full((n - h.shape[0], h.shape[1]), np.nan)])
    return type(results[0])(
        u=np.concatenate([np.asarray(r.u) for r in results]),
        loss=np.concatenate([np.asarray(r.loss) for r in results]),
        residuals=np.concatenate([np.asarray(r.residuals) for r in results]),
        iterations=np.concatenate([np.asarray(r.iterations) for r in results]),
        reason=np.concatenate([np.asarray(r.reason) for r in results]),
        history=np.concatenate([pad(r.history) for r in results], axis=1),
    )


#: a fitted response peak is one of a band's peaks when they agree to this fraction of its sigma
BAND_MATCH_SIGMA = 0.1
#: and it is "clearly marked" only when it reaches this fraction of the band's largest peak (on
#: a linear resonance curve a maximum below a tenth of the largest is hardly seen)...
BAND_MIN_RELATIVE = 0.1
#: ...and stands out of its own valleys by this ratio (`prominence_ratio`): sqrt(2), the
#: half-power level, so that the peak is a resolved resonance and not the top of a nearly flat
#: stretch of the curve (exact fits of two peak speeds can otherwise put a "maximum" of a few
#: per cent on a flat curve, which no one reading a resonance curve would call a peak)
BAND_MIN_PROMINENCE = math.sqrt(2.0)


def band_check(problem: Problem, z: Any, predicted: Any) -> list:
    """The band condition of the response peaks that name a `band_hz`: the measured peaks of
    one curve (probe, of, quantity, unbalance) naming one band must be the curve's largest
    peaks in it, at the model at natural coordinates z with predicted rows `predicted`.

    Returns one dict per (curve, band): "band" (low, high) Hz, "curve" (a description),
    "measurements" (their names), "peaks" [(Hz, amplitude), ...] largest first (the
    quantity's unit), "unit", "ok" (each fitted peak is one of the n largest, n the number
    of measurements, at least `BAND_MIN_RELATIVE` of the largest and `BAND_MIN_PROMINENCE`
    above its valleys; a fitted peak matches a band peak within `BAND_MATCH_SIGMA` x its
    sigma), "text" (one line)."""
    groups = {}
    for i, m in enumerate(problem.measurements):
        if m.kind != "response_peak" or m.band_hz is None:
            continue
        sp = peak_spec(m)
        key = (dataclasses.replace(sp, window_hz=(0.0, 0.0), near_hz=0.0), m.band_hz)
        groups.setdefault(key, []).append(i)
    if not groups:
        return []
    z = jnp.asarray(z)
    rotor, unbalance = problem.rotor_at(z), problem.unbalance_at(z)
    pred = np.asarray(predicted)
    out = []
    for (sp, band), idx in groups.items():
        hz, amp, prom = band_peaks(rotor, sp, band, unbalance if sp.study_unbalance else None, prominence=True)
        n = len(idx)
        top = hz[:n]
        ok = len(top) == n
        for i in idx:
            p = pred[problem.plan.slices[i]][0]
            tol = BAND_MATCH_SIGMA * problem.measurements[i].sigma_hz
            ok = ok and bool(np.isfinite(p) and np.any(np.abs(top - p) <= tol))
        weak = ok and bool(amp[n - 1] < BAND_MIN_RELATIVE * amp[0])
        flat = ok and not weak and bool(np.min(prom[:n]) < BAND_MIN_PROMINENCE)
        ok = ok and not weak and not flat
        ms = [problem.measurements[i] for i in idx]
        unit = QUANTITIES[sp.quantity][0]
        scale, shown = (1e3, "mm/s") if unit == "m/s" else (1e6, "um") if unit == "m" else (1.0, unit)
        listed = ", ".join(f"{h:.2f} Hz ({scale * a:.3g} {shown})" for h, a in zip(hz, amp)) or "none"
        curve = f"{sp.quantity} {sp.of} at z = {sp.probe:g} m"
        if ok:
            verdict = f"the measured peaks are its {n} largest"
        elif weak:
            verdict = (
                f"its {n} largest, but the smallest of them is under {BAND_MIN_RELATIVE:g} of the largest "
                "(not clearly marked)"
            )
        elif flat:
            verdict = (
                f"its {n} largest, but one rises only {np.min(prom[:n]):.3g} x above its valleys, under "
                f"{BAND_MIN_PROMINENCE:.3g} (the half-power level: not clearly marked)"
            )
        else:
            verdict = f"NOT its {n} largest (the measured peaks must be the largest in the band)"
        out.append(
            {
                "band": tuple(band),
                "curve": curve,
                "measurements": [m.name for m in ms],
                "peaks": [(float(h), float(a)) for h, a in zip(hz, amp)],
                "unit": unit,
                "ok": bool(ok),
                "text": f"{band[0]:g}-{band[1]:g} Hz, {curve}: peaks {listed}; {verdict}",
            }
        )
    return out


def identify(study: Any, *, quiet: bool = False, options: FitOptions | None = None) -> Identification:
    """Run a study (`rotorjax.identify.load_study(...)`): the global search, uncertainty,
    the other solutions, diagnosis.

    Global search: a Latin hypercube of `candidates` points over the bounds (uniform in the
    natural coordinates) is screened with the self-paired loss in one compiled, vmapped
    call; the local fit (Levenberg-Marquardt by default) then runs from the initial values
    and the best candidates that are distinct (at least the design's spacing apart), all
    starts in one vmapped, compiled loop; the best (lowest loss) wins. The optima of all
    starts are clustered (`rotorjax.identify.cluster`) into distinct solutions; each is
    acceptable when its chi-square is below the `ACCEPT_PROBABILITY` quantile (M - P degrees
    of freedom, at least 1) and every measurement is within accept_sigma. The x/y mirror of
    the best solution is evaluated too (`mirror_permutation`): when it fits exactly as well,
    it is a twin the data cannot separate and is reported as such.
    Pairing: each start pairs the measurements on its own starting model and keeps that
    pairing fixed during its fit; if at the best optimum the nearest predicted mode /
    critical speed of a measurement is another one, the pairing is redone there and that
    start refitted from its optimum (at most twice, with the same compiled loop); the report
    lists every re-pairing.

    Arguments:
        study: a `Study` (from `load_study` / `study_from_dict`).
        quiet: no progress line.
        options: override the study's `FitOptions`.

    Returns:
        An `Identification`.

    Example (recover the lower bearing's stiffness of the ACWW 1000 rotor from its first
    natural frequency at rest, 9.805 Hz at 1e8 N/m, starting from 3e7 N/m)::

        >>> import rotorjax.identify as rid
        >>> study = rid.study_from_dict({
        ...     "model": "acww1000",
        ...     "fit": {"starts": 1},
        ...     "measurement": [{"kind": "natural_frequency", "hz": 9.805155, "sigma_hz": 0.01, "mode": 1}],
        ...     "parameter": [{"path": "bearing.lower.kxx", "link": ["bearing.lower.kyy"],
        ...                    "lower": 1e6, "upper": 1e10, "initial": 3e7}],
        ... })
        >>> result = rid.identify(study, quiet=True)
        >>> result.converged, f"{result.values[0]:.4g}"
        (True, '1e+08')
    """
    t0 = time.perf_counter()
    rotor = study.rotor
    param = parameterise(study.parameters, rotor, getattr(study, "unbalances", ()))
    options = dataclasses.replace(options or study.options, quiet=quiet)
    problem = make_problem(rotor, param, study.measurements)
    u_init = np.asarray(param.init())
    start_pairing, _ = problem.pair_at(u_init)
    threshold = chi2_quantile(ACCEPT_PROBABILITY, max(problem.n_data - param.size, 1))
    if len(study.parameters) and (study.starts is None or study.starts > 1):
        options = dataclasses.replace(options, acceptable_loss=float(threshold))
    t_screen = time.perf_counter()
    # a kind's own search (run-up curves: the unbalance solved linearly, a screening, local
    # fits on the projected problem) gives the starts when it applies
    proposed = kinds.search_starts(problem, problem.data(start_pairing), make_problem, seed=study.seed, quiet=quiet)
    if proposed is not None:
        rounds, n_screened = [np.asarray(proposed)], kinds.screened(problem)
        search = (
            "the unbalances solved linearly at every candidate; local fits of the remaining parameters from "
            "the best distinct candidates, then every parameter from "
            + ("the best optimum" if len(proposed) == 1 else f"the {len(proposed)} best distinct optima")
        )
    else:
        search = ""
        rounds, n_screened = _start_rounds(problem, study, u_init, quiet)
    t_screen = time.perf_counter() - t_screen
    repaired = []
    done = []  # (res, pairings) per round
    best_round = None
    for k, u_starts in enumerate(rounds):
        # every start pairs the measurements on its own starting model (start 0: the config's
        # initial values), so that multi-start also explores the pairings
        pairings = []
        for u in u_starts:
            try:
                pairings.append(problem.pair_at(u, check=False)[0])
            except PairingError:
                pairings.append(start_pairing)
        if k == 0:
            pairings[0] = start_pairing
        before = np.inf if best_round is None else best_round[1][1][best_round[1][3]]
        out = _local_round(problem, study, u_starts, pairings, options, repaired, reference=before)
        res_k, losses_k, _conv, best_k, _u, _p, pairings_k = out
        done.append((res_k, pairings_k))
        if losses_k[best_k] < before:
            best_round = (k, out)
        elif k > 1 and not losses_k[best_k] < 0.99 * before:
            break  # a third round that found nothing better: the search has settled
        r_best = np.asarray(res_k.residuals)[best_k, : problem.n_data]
        if losses_k[best_k] <= threshold and np.all(kinds.within(problem.plan, r_best, study.accept_sigma)):
            break
    k_best, (_res, _losses, _conv, best_in_round, u_best, pairing, _pairings) = best_round
    B = len(rounds[0])
    best = k_best * B + best_in_round
    res = _concat_results([d[0] for d in done])
    pairings = [p for d in done for p in d[1]]
    losses = np.asarray(res.loss)
    conv = np.isin(np.asarray(res.reason), CONVERGED_REASONS)
    best = _best_in_band(problem, study, res, best, threshold)
    u_best, pairing = np.asarray(res.u[best]), pairings[best]

    data = problem.data(pairing)
    reason_code = int(np.asarray(res.reason)[best])
    # the optimum on the full model: predictions, residuals and the Jacobian of the covariance
    full = problem.full_model
    z = np.asarray(param.natural_from_u(jnp.asarray(u_best)))
    hz, pos, whirl, r, J = (np.asarray(a) for a in full.evaluate_and_jacobian_z(jnp.asarray(z), data))
    if full is not problem:
        # the fit's own residuals at its optimum are the reduced model's (no program of its own)
        r_reduced = np.asarray(res.residuals)[best, : problem.n_data]
        sig = jnp.asarray(problem.sigma)  # the residuals' difference in sigma, angle rows wrapped
        off = float(jnp.max(jnp.abs(kinds.weighted(problem.plan, r[: problem.n_data] * sig, r_reduced * sig))))
        if not off <= FIT_BASIS_TOLERANCE_SIGMA:
            one = jax.tree_util.tree_map(lambda a: jnp.asarray(a)[None], data)
            if not options.quiet:
                PROGRESS.start("finishing on the full model", options.max_iterations)
            try:
                rf = jax.block_until_ready(
                    fit(full.residuals_u, jnp.asarray(u_best)[None], one, problem.n_data, options=options)
                )
            finally:
                PROGRESS.close()
            if float(rf.loss[0]) <= float(r @ r):
                u_best = np.asarray(rf.u[0])
                reason_code = int(rf.reason[0])
                z = np.asarray(param.natural_from_u(jnp.asarray(u_best)))
                hz, pos, whirl, r, J = (np.asarray(a) for a in full.evaluate_and_jacobian_z(jnp.asarray(z), data))
            repaired.append(
                f"the reduced model (basis {problem.reduction}) was {off:.2g} sigma off at the optimum; "
                "finished on the full model"
            )
    values = np.asarray(param.values_from_natural(jnp.asarray(z)))
    hz0 = full.evaluate_and_jacobian_z(param.natural_from_u(jnp.asarray(u_init)), problem.data(start_pairing))[0]
    unc = analyse(J, problem.n_data, param.column_scales)
    bounds = param.at_bound(z)
    loss = float(r @ r)
    measured = problem.measured
    optimiser_ok = reason_code in CONVERGED_REASONS
    within = kinds.within(problem.plan, r, study.accept_sigma)
    band = band_check(problem, z, hz)
    band_ok = all(b["ok"] for b in band)
    reached = bool(np.all(within))
    whirl = [int(w) for w in whirl]
    solutions = _solutions(problem, study, res, pairings, best, z, J, loss, hz, optimiser_ok, threshold, within)
    if band:  # the other acceptable solutions must meet the band condition too
        kept, dropped = [solutions[0]], 0
        for s in solutions[1:]:
            if all(b["ok"] for b in band_check(problem, s["z"], s["predicted"])):
                kept.append(s)
            else:
                dropped += 1
        if dropped:
            kept[0]["note"] += (
                f" ({dropped} other optim{'um' if dropped == 1 else 'a'} reached the peaks but failed the band "
                "condition: another peak in the band is larger, or a measured one is not clearly marked)"
            )
        solutions = kept

    binding, helpers = [], []
    grad_z = 2.0 * J.T @ r
    for i, (p, b) in enumerate(zip(param.parameters, bounds)):
        # a bound binds when the loss falls across it: the gradient points outward and is more than
        # round-off (at an exact fit, r ~ 1e-12, its sign is noise); a value merely sitting at its
        # bound is flagged in the parameter table
        outward = grad_z[i] > 0 if b == "lower" else grad_z[i] < 0
        if b is not None and outward and abs(grad_z[i]) > BINDING_GRADIENT:
            binding.append((p.path, b, b))
    if not reached:
        helpers = sensitivity_to_others(problem, z, data, r)

    iterations = int(np.asarray(res.iterations)[best])
    hist = np.asarray(res.history)[: int(np.max(np.asarray(res.iterations))) + 1]
    converged = optimiser_ok and reached and band_ok
    message = _message(
        study,
        problem,
        converged,
        optimiser_ok,
        reached,
        reason_code,
        iterations,
        hz,
        measured,
        within,
        binding,
        helpers,
        len(losses),
    )
    if optimiser_ok and reached and not band_ok:
        message = "not converged: the peaks are reached, but " + "; ".join(b["text"] for b in band if not b["ok"])
    n_ok = sum(s["acceptable"] for s in solutions)
    if n_ok > 1:
        message += f"; the data admit {n_ok} solutions (best first in the report)"
    return Identification(
        study=study,
        problem=problem,
        converged=converged,
        message=message,
        loss=loss,
        iterations=iterations,
        reason=REASONS[reason_code],
        u=u_best,
        z=z,
        values=values,
        initial=np.asarray(param.initial, dtype=float),
        at_bound=bounds,
        predicted_start=np.asarray(hz0),
        predicted=hz,
        position=pos,
        whirl=whirl,
        uncertainty=unc,
        history=hist,
        start_losses=losses,
        start_converged=conv,
        best_start=best,
        repaired=repaired,
        helpers=helpers,
        binding=binding,
        wall_s=time.perf_counter() - t0,
        pairing=pairing,
        solutions=solutions,
        threshold=threshold,
        candidates=n_screened,
        screen_s=t_screen,
        search=search,
        band=band,
        start_reasons=np.asarray(res.reason),
    )


def _best_in_band(problem: Problem, study, res, best: int, threshold: float) -> int:
    """The start reported as the best: `best` (the lowest loss), unless the study has response
    peaks with a band condition (`band_check`) that `best` fails while another start that fits
    acceptably (converged, chi-square <= threshold, every measurement within accept_sigma)
    meets it: then the lowest-loss such start. Exact fits differ in loss by rounding (~1e-23),
    so which of them is lowest must not decide whether the study succeeds."""
    if not any(m.kind == "response_peak" and m.band_hz is not None for m in problem.measurements):
        return best
    losses = np.asarray(res.loss)
    rows = np.asarray(res.residuals)[:, : problem.n_data]
    acceptable = [
        int(i)
        for i in np.argsort(np.where(np.isfinite(losses), losses, np.inf), kind="stable")
        if losses[i] <= threshold
        and int(np.asarray(res.reason)[i]) in CONVERGED_REASONS
        and np.all(kinds.within(problem.plan, rows[i], study.accept_sigma))
    ]
    if best not in acceptable:
        return best
    sigma, measured = np.asarray(problem.sigma), np.asarray(problem.measured)
    param = problem.parameterisation
    for i in [best] + [j for j in acceptable if j != best]:
        # predicted rows from the fit's residuals (the band reads peak rows in Hz: no wrapping)
        z = param.natural_from_u(jnp.asarray(res.u[i]))
        if all(b["ok"] for b in band_check(problem, z, measured + sigma * rows[i])):
            return i
    return best


MIRROR_NOTE = (
    "the x/y mirror of solution 1 (kxx <-> kyy, kxy <-> kyx, cxx <-> cyy on every bearing): it mirrors "
    "the rotor, so natural frequencies, critical speeds and orbit-major peaks are identical; to separate "
    "the twins, measure in one direction (a y-only sensor, a mode shape or response read in x or y), a "
    "phase, or a cross-coupled term"
)


def _solutions(problem, study, res, pairings, best, z_best, J_best, loss_best, hz_best, ok_best, threshold, within):
    """The distinct solutions, best first: dicts with z, values, loss, converged, predicted,
    acceptable, note (see `identify`)."""
    param = problem.parameterisation
    scales = param.column_scales
    B = len(pairings)
    zs = np.array(jax.vmap(param.natural_from_u)(res.u))
    zs[best] = z_best
    losses = np.array(res.loss, dtype=float)
    losses[best] = loss_best
    conv = np.isin(np.asarray(res.reason), CONVERGED_REASONS)
    Js, preds = [], []
    for b in range(B):
        d = problem.data(pairings[b])
        if b == best:
            Js.append(J_best)
            preds.append(hz_best)
            continue
        if not np.isfinite(losses[b]):
            Js.append(np.full_like(J_best, np.nan))
            preds.append(np.full(problem.n_data, np.nan))
            continue
        hz_b, _, _, r_b, J_b = problem.full_model.evaluate_and_jacobian_z(jnp.asarray(zs[b]), d)
        losses[b] = float(np.asarray(r_b) @ np.asarray(r_b))  # on the full model, as the best's
        Js.append(np.asarray(J_b))
        preds.append(np.asarray(hz_b))
    order = np.argsort(np.where(np.isfinite(losses), losses, np.inf), kind="stable")
    order = np.array([best] + [int(i) for i in order if i != best], dtype=int)
    groups = cluster(zs[order], losses[order], [Js[i] for i in order], scales=scales)
    groups = [[int(order[i]) for i in g] for g in groups]
    # the reported best (`_best_in_band` may pick another than the lowest loss) heads the first
    mine = next(k for k, g in enumerate(groups) if best in g)
    head = groups.pop(mine)
    groups.insert(0, [best] + [i for i in head if i != best])

    def acceptable(loss, pred):
        return bool(
            loss <= threshold and np.all(kinds.within(problem.plan, problem.weighted_rows(pred), study.accept_sigma))
        )

    out = []
    for g in groups:
        h = g[0]
        out.append(
            {
                "z": zs[h],
                "values": np.asarray(param.values_from_natural(jnp.asarray(zs[h]))),
                "loss": float(losses[h]),
                "converged": bool(ok_best if h == best else conv[h]),
                "predicted": preds[h],
                "acceptable": acceptable(losses[h], preds[h]),
                "starts": len(g),
                "note": "",
            }
        )
    perm = mirror_permutation(param)
    if perm is not None:
        zm = np.asarray(z_best)[perm]
        um = np.asarray(param.u_from_natural(jnp.asarray(zm)))
        try:
            pm, _ = problem.pair_at(um, check=False)
            ev = problem.full_model.evaluate_and_jacobian_z
            hm, _, _, rm, _ = (np.asarray(a) for a in ev(jnp.asarray(zm), problem.data(pm)))
            lm = float(rm @ rm)
        except PairingError:
            lm = np.inf
        distinct = np.max(np.abs(zm - z_best) / scales) > 1e-6
        if distinct and np.isfinite(lm) and abs(lm - loss_best) <= 1e-6 * loss_best + 1e-9:
            twin = None
            for k, s in enumerate(out[1:], start=1):
                d = zm - s["z"]
                if np.max(np.abs(d / scales)) <= 1e-4 or float(np.sum((J_best[:, perm] @ d) ** 2)) <= 1.0:
                    twin = k
                    break
            if twin is None:
                out.append(
                    {
                        "z": zm,
                        "values": np.asarray(param.values_from_natural(jnp.asarray(zm))),
                        "loss": lm,
                        "converged": bool(ok_best),
                        "predicted": hm,
                        "acceptable": acceptable(lm, hm),
                        "starts": 0,
                        "note": MIRROR_NOTE + " (constructed from solution 1; no start ended there)",
                    }
                )
                twin = len(out) - 1
            else:
                out[twin]["note"] = MIRROR_NOTE
            out[0]["note"] = f"best; solution {twin + 1} is its x/y mirror"
    if not out[0]["note"]:
        out[0]["note"] = "best" + ("" if out[0]["acceptable"] else " (its fit is not acceptable)")
    for s in out[1:]:
        if not s["note"]:
            s["note"] = f"another optimum that fits acceptably (chi-square {s['loss']:.3g} <= {threshold:.3g})"
    kept = [out[0]] + [s for s in out[1:] if s["acceptable"]]
    twin = next((j for j, t in enumerate(kept) if t["note"].startswith(MIRROR_NOTE)), None)
    if out[0]["note"].startswith("best; solution"):  # renumbered after dropping unacceptable optima
        out[0]["note"] = f"best; solution {twin + 1} is its x/y mirror" if twin is not None else "best"
    return kept


def _message(
    study, problem, converged, optimiser_ok, reached, code, iters, hz, measured, within, binding, helpers, n_starts
):
    n = len(problem.measurements)
    r = problem.weighted_rows(hz)
    worst = np.max(np.abs(r))
    if converged:
        return (
            f"converged: {REASONS[code]} after {iters} iterations; all {n} measurements within "
            f"{study.accept_sigma:g} sigma (worst {worst:.3g} sigma)"
        )
    if not optimiser_ok:
        head = f"not converged: {REASONS[code]} ({iters} iterations)"
        if reached:
            return head
    else:
        head = f"not converged: the targets were not reached inside the bounds (best of {n_starts} starts)"
    missed = []
    for m, s in zip(problem.measurements, problem.plan.slices):
        if np.all(within[s]):
            continue
        if m.size == 1:
            p = hz[s][0]
            missed.append(
                f"{m.name!r} {p:.4g} {m.unit} vs measured {m.value:.4g} {m.unit} ({(p - m.value) / m.sigma:+.1f} sigma)"
            )
        else:
            missed.append(
                f"{m.name!r} chi-square {np.sum(r[s] ** 2):.4g} for {m.size} rows "
                f"(rms {np.sqrt(np.mean(r[s] ** 2)):.3g} sigma)"
            )
    parts = [head, "missed: " + "; ".join(missed)]
    if binding:
        parts.append(
            "bounds binding: " + ", ".join(f"{p} at its {b} bound (the fit wants it {w})" for p, b, w in binding)
        )
    if helpers:
        path, g, _factor = helpers[0]
        parts.append(
            f"the model value that would help most: {path} "
            f"(dloss/dln = {g:.3g}; {'increase' if g < 0 else 'decrease'} it)"
        )
    return "; ".join(parts)


__all__ = [
    "ACCEPT_PROBABILITY",
    "BAND_MATCH_SIGMA",
    "BAND_MIN_RELATIVE",
    "FIT_BASIS_MIN_DOF",
    "FIT_BASIS_TOLERANCE_SIGMA",
    "Identification",
    "Problem",
    "band_check",
    "fit_basis",
    "identify",
    "make_problem",
    "mirror_permutation",
    "sensitivity_to_others",
]
