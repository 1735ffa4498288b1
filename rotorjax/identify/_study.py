"""A study end to end: residuals, pairing, the multi-start fit, re-pairing, uncertainty and
the diagnosis of unreachable targets."""

from __future__ import annotations

import dataclasses
import functools
import time

import jax
import jax.numpy as jnp
import numpy as np

from ..model import get_value, replace_values, value_paths
from . import kinds
from ._fit import CONVERGED_REASONS, REASONS, FitOptions, fit, starting_points
from ._measurements import Layout, PairingError, check_measurements, describe_pairing, pair, spectra
from ._parameters import Parameterisation, parameterise
from ._uncertainty import Uncertainty, analyse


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

    def predict_z(self, z, pairing):
        """(predicted rows, 0-based paired positions per measurement) at natural coordinates z."""
        return kinds.predict(self.plan, self.rotor_at(z), self.unbalance_at(z), pairing)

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
        return spectra(p.apply_values(self.rotor, x), self.layout, p.unbalance_values(x))

    # compiled helpers (one compilation per problem)
    @functools.cached_property
    def spectra_u(self):
        return jax.jit(self.spectral_at_u)

    @functools.cached_property
    def evaluate_z(self):
        """jit: (z, data) -> (predicted rows, positions, residuals)."""

        def ev(z, data):
            hz, pos = self.predict_z(z, data["pairing"])
            return hz, pos, self.residuals_z(z, data)

        return jax.jit(ev)

    @functools.cached_property
    def jacobian_z(self):
        """jit: (z, data) -> d residuals / dz (forward mode)."""
        return jax.jit(jax.jacfwd(self.residuals_z))

    def pair_at(self, u):
        """Pairing arrays and start positions (per measurement) on the model at unconstrained u.

        Raises PairingError also for a response peak or curve on a model without damping
        (every bearing c = 0 there): its run-up peaks are infinite (use critical speeds)."""
        responses = [self.plan.spectral[i] for i in self.layout.peak_index]
        responses += [self.measurements[i] for i in self.plan.response_index]
        if responses:
            rotor = self.parameterisation.apply(self.rotor, jnp.asarray(u, dtype=float))
            c = [float(np.asarray(getattr(b, f))) for b in rotor.bearings for f in ("cxx", "cyy", "cxy", "cyx")]
            if not any(c):
                m = responses[0]
                raise PairingError(
                    f"measurement {m.name!r}: the model has no damping (every bearing cxx, cyy, cxy, cyx is 0), "
                    "so its unbalance response peaks are infinite; give "
                    'the bearings damping or use kind = "critical_speed"'
                )
        pairing, start = pair(self.spectra_u(jnp.asarray(u, dtype=float)), self.plan.spectral, self.layout)
        full = [0] * len(self.measurements)
        for j, i in enumerate(self.plan.spectral_index):
            full[i] = start[j]
        return pairing, tuple(full)

    def data(self, pairing, hz=None):
        return {
            "hz": jnp.asarray(self.measured if hz is None else hz),
            "pairing": jax.tree_util.tree_map(jnp.asarray, pairing),
        }


def make_problem(rotor, parameterisation, measurements) -> Problem:
    """The `Problem` of fitting `parameterisation` on `rotor` to `measurements` (the study's
    unbalances come with the parameterisation: `parameterise(..., unbalances)`)."""
    measurements = tuple(measurements)
    check_measurements(measurements, rotor)
    return Problem(
        rotor, parameterisation, measurements, kinds.make_plan(measurements, rotor, parameterisation.unbalances)
    )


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


def _whirl_of(problem: Problem, z, position):
    """Whirl code (+1/-1/0) of each paired mode at z (0 for kinds that pair no mode)."""
    sp = jax.tree_util.tree_map(np.asarray, jax.jit(problem.spectral_at_u)(param_u(problem, z)))
    lay = problem.layout
    sub = problem.plan.spectral_index
    out = [0] * len(problem.measurements)
    for j, i in enumerate(lay.freq_index):
        out[sub[i]] = int(sp["freq"][1][lay.freq_group[j], position[sub[i]]])
    for j, i in enumerate(lay.crit_index):
        c, w = sp["crit"]
        g = lay.crit_group[j]
        finite = np.isfinite(c[g])
        wf = w[g][finite][np.argsort(c[g][finite])]
        out[sub[i]] = int(wf[position[sub[i]]]) if position[sub[i]] < len(wf) else 0
    for j, i in enumerate(lay.peak_index):
        out[sub[i]] = int(sp["peak"][3][lay.peak_group[j]])
    return out


def param_u(problem: Problem, z):
    return problem.parameterisation.u_from_natural(jnp.asarray(z))


def sensitivity_to_others(problem: Problem, z, data, r):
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
        hz, _ = kinds.predict(problem.plan, rr, problem.unbalance_at(zz), data["pairing"])
        return kinds.weighted(problem.plan, hz, data["hz"])

    J = np.asarray(jax.jit(jax.jacfwd(res))(jnp.zeros(len(paths)), jnp.asarray(z)))
    rd = np.asarray(r)[: problem.n_data]
    grad = 2.0 * J.T @ rd
    out = []
    for i in np.argsort(-np.abs(grad)):
        jj = J[:, i] @ J[:, i]
        step = -(J[:, i] @ rd) / jj if jj > 0 else 0.0
        out.append((paths[i], float(grad[i]), float(np.exp(np.clip(step, -50, 50)))))
    return out


def identify(study, *, quiet: bool = False, options: FitOptions | None = None) -> Identification:
    """Run a study (`rotorjax.identify.load_study(...)`): the fit, uncertainty, diagnosis.

    Multi-start: all starts run in one vmapped, compiled loop; the best (lowest loss) wins.
    Pairing: each start pairs the measurements on its own starting model (start 0: the
    config's initial values) and keeps that pairing fixed during its fit; if at the best
    optimum the nearest predicted mode / critical speed of a measurement is another one,
    the pairing is redone there and that start refitted from its optimum (at most twice,
    with the same compiled loop); the report lists every re-pairing.

    Arguments:
        study: a `Study` (from `load_study` / `study_from_dict`).
        quiet: no progress line.
        options: override the study's `FitOptions`.

    Returns:
        An `Identification`.
    """
    t0 = time.perf_counter()
    rotor = study.rotor
    param = parameterise(study.parameters, rotor, getattr(study, "unbalances", ()))
    options = dataclasses.replace(options or study.options, quiet=quiet)
    problem = make_problem(rotor, param, study.measurements)
    u_starts = starting_points(param, study.starts, study.seed)
    u_init = np.asarray(param.init())
    start_pairing, _ = problem.pair_at(u_init)
    # a kind's own search (run-up curves: the unbalance solved linearly, a screening, local
    # fits) replaces the random starts when it applies
    proposed = kinds.search_starts(problem, problem.data(start_pairing), make_problem, seed=study.seed, quiet=quiet)
    if proposed is not None:
        u_starts = np.asarray(proposed)
    # every start pairs the measurements on its own starting model (start 0: the config's
    # initial values), so that multi-start also explores the pairings
    pairings = [start_pairing]
    for u in u_starts[1:]:
        try:
            pairings.append(problem.pair_at(u)[0])
        except PairingError:
            pairings.append(start_pairing)
    repaired = []
    previous = None
    for _round in range(3):
        stacked = jax.tree_util.tree_map(lambda *a: np.stack(a), *pairings)
        batch = {
            "hz": jnp.broadcast_to(jnp.asarray(problem.measured), (len(pairings), problem.n_data)),
            "pairing": jax.tree_util.tree_map(jnp.asarray, stacked),
        }
        res = fit(problem.residuals_u, jnp.asarray(u_starts), batch, problem.n_data, options)
        losses = np.asarray(res.loss)
        conv = np.isin(np.asarray(res.reason), CONVERGED_REASONS)
        best = int(np.argmin(np.where(np.isfinite(losses), losses, np.inf)))
        if previous is not None and not losses[best] < previous[0]:
            # the refit found nothing better: keep the previous optimum
            _, res, losses, conv, best, u_best, pairing = previous
            repaired.append("the refit did not lower the loss; the previous optimum is kept")
            break
        u_best = np.asarray(res.u[best])
        pairing = pairings[best]
        previous = (losses[best], res, losses, conv, best, u_best, pairing)
        # would nearest pairing at the optimum choose other modes than the fit tracked?
        z_best = param.natural_from_u(jnp.asarray(u_best))
        again, _ = problem.pair_at(u_best)
        hz_old, pos_old, r_old = (np.asarray(a) for a in problem.evaluate_z(z_best, problem.data(pairing)))
        hz_new, pos_new, _ = (np.asarray(a) for a in problem.evaluate_z(z_best, problem.data(again)))
        # a parameter saturated at a bound while the loss would fall moving back inside: the
        # bounded transform's derivative vanishes there, so the fit cannot return by itself
        J_best = np.asarray(problem.jacobian_z(z_best, problem.data(pairing)))
        g_best = 2.0 * J_best.T @ r_old
        trapped = [
            i
            for i, b in enumerate(param.at_bound(np.asarray(z_best)))
            if (b == "lower" and g_best[i] < 0) or (b == "upper" and g_best[i] > 0)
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
            again = pairing if same else again
        for k, m in enumerate(study.measurements):
            a, b = pos_old[k], pos_new[k]
            s_ = problem.plan.slices[k]
            fa, fb = hz_old[s_][0], hz_new[s_][0]
            if not np.allclose(hz_old[s_], hz_new[s_], rtol=1e-9, atol=0.0):
                repaired.append(
                    f"{m.name}: {describe_pairing(m, int(a))} ({fa:.4g} Hz) -> "
                    f"{describe_pairing(m, int(b))} ({fb:.4g} Hz), refitted"
                )
        # refit: the best start from its optimum with the new pairing, the others as before
        pairings[best] = again
        u_starts = np.array(u_starts)
        u_starts[best] = u_best

    data = problem.data(pairing)
    z = np.asarray(param.natural_from_u(jnp.asarray(u_best)))
    values = np.asarray(param.values_from_natural(jnp.asarray(z)))
    hz, pos, r = (np.asarray(a) for a in problem.evaluate_z(jnp.asarray(z), data))
    hz0, _, _ = problem.evaluate_z(param.natural_from_u(jnp.asarray(u_init)), problem.data(start_pairing))
    J = np.asarray(problem.jacobian_z(jnp.asarray(z), data))
    unc = analyse(J, problem.n_data, param.column_scales)
    bounds = param.at_bound(z)
    loss = float(r @ r)
    measured = problem.measured
    reason_code = int(np.asarray(res.reason)[best])
    optimiser_ok = reason_code in CONVERGED_REASONS
    within = kinds.within(problem.plan, r, study.accept_sigma)
    reached = bool(np.all(within))
    whirl = _whirl_of(problem, z, pos)

    binding, helpers = [], []
    grad_z = 2.0 * J.T @ r
    for i, (p, b) in enumerate(zip(param.parameters, bounds)):
        if b is not None:
            binding.append((p.path, b, "lower" if grad_z[i] > 0 else "higher"))
    if not reached:
        helpers = sensitivity_to_others(problem, z, data, r)

    iterations = int(np.asarray(res.iterations)[best])
    hist = np.asarray(res.history)[: int(np.max(np.asarray(res.iterations))) + 1]
    converged = optimiser_ok and reached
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
    )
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
    )


def _message(study, problem, converged, optimiser_ok, reached, code, iters, hz, measured, within, binding, helpers):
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
        head = f"not converged: the targets were not reached inside the bounds (best of {study.starts} starts)"
    missed = []
    for m, s in zip(problem.measurements, problem.plan.slices):
        if np.all(within[s]):
            continue
        if m.size == 1:
            p = hz[s][0]
            missed.append(
                f"{m.name!r} {p:.4g} {m.unit} vs measured {m.hz:.4g} {m.unit} ({(p - m.hz) / m.sigma_hz:+.1f} sigma)"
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


__all__ = ["Identification", "Problem", "identify", "make_problem", "sensitivity_to_others"]
