"""A study end to end: the global search, the multi-start fit, re-pairing, uncertainty, the
other solutions and the diagnosis of unreachable targets (`identify`). The residuals are the
`Problem`'s (`_problem`); the band condition of response peaks is `_band`'s, the distinct
solutions and the x/y mirror `_solutions`'."""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from . import kinds
from ._band import band_check, best_in_band
from ._family import SolutionFamily, solution_family
from ._fit import ABANDONED_REASONS, CONVERGED_REASONS, PROGRESS, REASONS, FitOptions, fit, starting_points
from ._global import chi2_quantile, default_candidates, default_starts, design_u, distinct_best, screen
from ._parameters import parameterise
from ._problem import FIT_BASIS_TOLERANCE_SIGMA, Problem, make_problem, sensitivity_to_others
from ._solutions import distinct_solutions
from ._uncertainty import Uncertainty, analyse
from .kinds import describe_pairing
from .kinds.spectral import PairingError

#: |d chi-square / d z| (z: the fitted coordinate) above which a bound at the fit counts as binding
BINDING_GRADIENT = 1e-6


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
    family: SolutionFamily | None = None  # the family of acceptable fits (`solution_family`)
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


#: probability of the chi-square test that decides whether a solution fits acceptably
ACCEPT_PROBABILITY = 0.95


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
    best = best_in_band(problem, study, res, best, threshold)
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
    solutions = distinct_solutions(problem, study, res, pairings, best, z, J, loss, hz, optimiser_ok, threshold, within)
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

    family = None
    if getattr(study, "family", True) and any(s["acceptable"] for s in solutions):
        if not options.quiet:
            PROGRESS.note("exploring the family of acceptable fits (the data leave directions free)")
        family = solution_family(
            problem, study, solutions, unc, threshold, progress=None if options.quiet else PROGRESS.note
        )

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
    if family is not None:
        n_det = int(np.sum(family.determined))
        n_read = sum(r.explored for r in family.readings)
        message += (
            f"; but the data leave {family.free_directions} of {param.size} directions free "
            f"({n_det} of {param.size} parameters determined; {n_read} reading{'s' if n_read != 1 else ''} "
            "of the peaks): the fitted values are one member of a family (see its report)"
        )
    elif n_ok > 1 and np.any(np.asarray(unc.singular_values) < 1.0):
        message += (
            f"; the starts ended at {n_ok} acceptable optima, but the data leave directions free and the family "
            "was not explored ([fit] family = false): the fitted values are one member of it"
        )
    elif n_ok > 1:
        message += f"; the data admit {n_ok} distinct solutions (best first in the report)"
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
        family=family,
    )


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
    "BINDING_GRADIENT",
    "Identification",
    "identify",
]
