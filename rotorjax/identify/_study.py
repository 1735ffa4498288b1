"""A study end to end: residuals, pairing, the multi-start fit, re-pairing, uncertainty and
the diagnosis of unreachable targets."""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ..model import Rotor, get_value, replace_values, value_paths
from ._config import Study
from ._fit import CONVERGED_REASONS, REASONS, FitOptions, fit, starting_points
from ._measurements import (
    Layout,
    Measurement,
    PairingError,
    check_measurements,
    describe_pairing,
    layout,
    pair,
    predict,
    spectra,
)
from ._parameters import Parameterisation, parameterise
from ._uncertainty import Uncertainty, analyse


@dataclasses.dataclass(frozen=True, eq=False)
class Problem:
    """Weighted residuals of one study as pure functions (hashable by identity, so the
    compiled fit loop is reused for every pairing and every data set of the problem).

    The data argument is a dict: "hz" (measured values, shape (M,)) and "pairing" (the
    arrays of `rotorjax.identify.pair`). `residuals_z(z, data)` takes natural coordinates,
    `residuals_u(u, data)` unconstrained ones. The first `n_data` residuals are
    (predicted - measured) / sigma, then the priors.
    """

    rotor: object
    parameterisation: Parameterisation
    measurements: tuple
    layout: Layout

    @property
    def n_data(self) -> int:
        return len(self.measurements)

    @property
    def sigma(self) -> np.ndarray:
        return np.array([m.sigma_hz for m in self.measurements], dtype=float)

    @property
    def measured(self) -> np.ndarray:
        return np.array([m.hz for m in self.measurements], dtype=float)

    def rotor_at(self, z):
        p = self.parameterisation
        return p.apply_values(self.rotor, p.values_from_natural(z))

    def predict_z(self, z, pairing):
        """(predicted Hz, 0-based paired positions) at natural coordinates z."""
        return predict(self.rotor_at(z), self.layout, pairing)

    def residuals_z(self, z, data):
        hz, _ = self.predict_z(z, data["pairing"])
        r = (hz - data["hz"]) / self.sigma
        return jnp.concatenate([r, self.parameterisation.prior_residuals(z)])

    def residuals_u(self, u, data):
        return self.residuals_z(self.parameterisation.natural_from_u(u), data)

    # compiled helpers (one compilation per problem)
    @functools.cached_property
    def spectra_u(self):
        return jax.jit(lambda u: spectra(self.parameterisation.apply(self.rotor, u), self.layout))

    @functools.cached_property
    def evaluate_z(self):
        """jit: (z, data) -> (predicted Hz, positions, residuals)."""

        def ev(z, data):
            hz, pos = self.predict_z(z, data["pairing"])
            return hz, pos, self.residuals_z(z, data)

        return jax.jit(ev)

    @functools.cached_property
    def jacobian_z(self):
        """jit: (z, data) -> d residuals / dz (forward mode)."""
        return jax.jit(jax.jacfwd(self.residuals_z))

    def pair_at(self, u):
        """Pairing arrays and start positions on the model at unconstrained u.

        Raises PairingError also for a response peak on a model without damping (every
        bearing c = 0 there): its run-up peaks are infinite (use critical speeds)."""
        if self.layout.peak_index:
            rotor = self.parameterisation.apply(self.rotor, jnp.asarray(u, dtype=float))
            c = [float(np.asarray(getattr(b, f))) for b in rotor.bearings for f in ("cxx", "cyy", "cxy", "cyx")]
            if not any(c):
                m = self.measurements[self.layout.peak_index[0]]
                raise PairingError(
                    f"measurement {m.name!r}: the model has no damping (every bearing cxx, cyy, cxy, cyx is 0), "
                    "so its unbalance response peaks are infinite; give "
                    'the bearings damping or use kind = "critical_speed"'
                )
        return pair(self.spectra_u(jnp.asarray(u, dtype=float)), self.measurements, self.layout)

    def data(self, pairing, hz=None):
        return {
            "hz": jnp.asarray(self.measured if hz is None else hz),
            "pairing": jax.tree_util.tree_map(jnp.asarray, pairing),
        }


def make_problem(rotor: Rotor, parameterisation: Parameterisation, measurements: Sequence[Measurement]) -> Problem:
    """The `Problem` of fitting `parameterisation` on `rotor` to `measurements`."""
    measurements = tuple(measurements)
    check_measurements(measurements, rotor)
    return Problem(rotor, parameterisation, measurements, layout(measurements, rotor.n_dof))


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
    """Whirl code (+1/-1/0) of each paired mode at z."""
    sp = jax.tree_util.tree_map(
        np.asarray, jax.jit(lambda zz: spectra(problem.rotor_at(zz), problem.layout))(jnp.asarray(z))
    )
    lay = problem.layout
    out = [0] * problem.n_data
    for j, i in enumerate(lay.freq_index):
        out[i] = int(sp["freq"][1][lay.freq_group[j], position[i]])
    for j, i in enumerate(lay.crit_index):
        c, w = sp["crit"]
        g = lay.crit_group[j]
        finite = np.isfinite(c[g])
        wf = w[g][finite][np.argsort(c[g][finite])]
        out[i] = int(wf[position[i]]) if position[i] < len(wf) else 0
    for j, i in enumerate(lay.peak_index):
        out[i] = int(sp["peak"][3][lay.peak_group[j]])
    return out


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
        hz, _ = predict(rr, problem.layout, data["pairing"])
        return (hz - data["hz"]) / problem.sigma

    J = np.asarray(jax.jit(jax.jacfwd(res))(jnp.zeros(len(paths)), jnp.asarray(z)))
    rd = np.asarray(r)[: problem.n_data]
    grad = 2.0 * J.T @ rd
    out = []
    for i in np.argsort(-np.abs(grad)):
        jj = J[:, i] @ J[:, i]
        step = -(J[:, i] @ rd) / jj if jj > 0 else 0.0
        out.append((paths[i], float(grad[i]), float(np.exp(np.clip(step, -50, 50)))))
    return out


def identify(study: Study, *, quiet: bool = False, options: FitOptions | None = None) -> Identification:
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
    param = parameterise(study.parameters, rotor)
    options = dataclasses.replace(options or study.options, quiet=quiet)
    problem = make_problem(rotor, param, study.measurements)
    u_starts = starting_points(param, study.starts, seed=study.seed)
    u_init = np.asarray(param.init())
    start_pairing, _ = problem.pair_at(u_init)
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
        res = fit(problem.residuals_u, jnp.asarray(u_starts), batch, problem.n_data, options=options)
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
        for m, a, b, fa, fb in zip(study.measurements, pos_old, pos_new, hz_old, hz_new):
            if not np.isclose(fa, fb, rtol=1e-9, atol=0.0):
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
    within = np.abs(hz - measured) <= study.accept_sigma * problem.sigma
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
    n = len(measured)
    worst = np.max(np.abs(hz - measured) / problem.sigma)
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
    missed = [
        f"{m.name!r} {p:.4g} {m.unit} vs measured {m.hz:.4g} {m.unit} ({(p - m.hz) / m.sigma_hz:+.1f} sigma)"
        for m, p, ok in zip(study.measurements, hz, within)
        if not ok
    ]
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
