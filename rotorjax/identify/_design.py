"""Optimal test design (`design`): which of a list of candidate measurements to make next so
that the study's fitted parameters become determined, and how precisely.

Information. For Gaussian noise the Fisher information of the fitted parameters, in their
natural coordinates z (ln x for log scale), is F = J^T J over the weighted residual rows
((predicted - measured) / sigma), J = d rows / dz at the current estimate (the study's fit).
The rows of every candidate come from one Jacobian of one `Problem` holding the existing
measurements and all candidates (one compiled `jax.jacfwd` pass); a candidate's F_i is its rows'
J_i^T J_i. The existing measurements' F0 and the priors' information add to every set.

Criterion. D-optimality in the dimensionless coordinates of the identifiability report (1
ln-unit for log scale, the bound width for linear): maximise log det(F0 + Fp + sum F_i + eps I)
per unit cost. eps (`EPS` = 1e-6) keeps log det finite while some direction is still unseen
(without it every set that sees fewer than P directions is -inf and no step is better than
another); it is the information of a prior of std 1000 dimensionless units, far wider than any
bound, six decades below the singular value 1 that decides "determined", so it changes no
choice once the directions are seen. log det(A + sum F_i) is monotone and submodular in the
set, so the greedy choice is within (1 - 1/e) of the best set of its size (Nemhauser, Wolsey &
Fisher 1978), for equal costs; greedy per unit cost is the usual heuristic for unequal ones.
It is cheap (one batched log det over the candidates per step) and reports each step's gain,
which a convex relaxation does not.

Greedy with a check. log det counts information in every direction, also below the singular
value 1 that decides "determined": a candidate that lifts a large eigenvalue further can beat
one that completes a direction, so the D-optimal greedy set of a small budget may determine
fewer parameters than another set of that cost (seen on synthetic studies:
benchmarks/design_vs_random.py). A second greedy pass takes, at each step, the candidate that
adds most determined parameters per unit cost, the log det gain per unit cost deciding among
equals; of the two sets the one that determines more is chosen (then the cheaper, then the one
with the larger log det).

Determined: as in the identification report (`rotorjax.identify.analyse`): a parameter is
determined when its std is finite and it loads no direction of the dimensionless data
sensitivity whose singular value is below 1.

The information is local (at one estimate); `verify` checks the chosen design by simulation.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ._candidates import Candidate, load_candidates
from ._fit import FitOptions, fit
from ._problem import make_problem
from ._tables import ConfigError
from ._uncertainty import RTOL, ArrayLike, analyse, covariance_from_jacobian

#: the ridge of the log det criterion (dimensionless information; see the module docstring)
EPS = 1e-6
#: two-sided 90 % normal quantile
Z90 = 1.6448536269514722
#: a step that adds less log det than this adds no information (the greedy stops)
MIN_GAIN = 1e-9


@dataclasses.dataclass(frozen=True)
class Step:
    """One greedy choice.

    Fields:
        index: the candidate's index into `Design.candidates`.
        entry: its [[measurement]] table.
        cost, total_cost: its cost and the set's so far.
        gain: the log det it adds (dimensionless information).
        std_before, std_after: (P,) std of every parameter in its units, before and after.
        determined: paths that become determined with it.
    """

    index: int
    entry: dict
    cost: float
    total_cost: float
    gain: float
    std_before: np.ndarray
    std_after: np.ndarray
    determined: tuple


@dataclasses.dataclass(frozen=True, eq=False)
class Design:
    """The outcome of `design`.

    Fields:
        paths: fitted parameter paths; values: the estimate (their units), (P,).
        candidates: the expanded `Candidate`s; chosen: indices of the chosen ones, in order.
        steps: one `Step` per chosen candidate.
        cost: the chosen set's cost; budget: the budget (None: none given).
        std_before, std_after: (P,) std in the parameters' units (x * std(ln x) for log
            scale; inf: undetermined) with the existing measurements, and with the chosen.
        interval_90_after: (P, 2) the 90 % interval after (multiplicative for log scale).
        determined_before, determined: (P,) bool.
        undeterminable: ((path, why), ...): parameters no set of the candidates determines.
        message: one line: what the design achieves.
        information: (K, P, P) each candidate's F_i (natural coordinates).
        existing_information: (P, P) F0 of the existing measurements; prior_information: (P, P).
        predicted: per candidate, its predicted rows at the estimate (what it would measure).
        problem, z, data, jacobian: the candidates' `Problem`, the estimate (natural
            coordinates), the candidates' data (pairing) and their weighted rows' d / dz there.
        existing, existing_jacobian, pairing: the study's `Problem`, its Jacobian at the
            estimate (data rows, then priors) and its pairing.
    """

    paths: tuple
    values: np.ndarray
    candidates: tuple
    chosen: tuple
    steps: tuple
    cost: float
    budget: float | None
    std_before: np.ndarray
    std_after: np.ndarray
    interval_90_after: np.ndarray
    determined_before: np.ndarray
    determined: np.ndarray
    undeterminable: tuple
    message: str
    information: np.ndarray
    existing_information: np.ndarray
    prior_information: np.ndarray
    predicted: tuple
    problem: object
    z: np.ndarray
    data: dict
    existing: object
    existing_jacobian: np.ndarray
    pairing: dict
    jacobian: np.ndarray

    @property
    def entries(self) -> list:
        """The chosen measurements as [[measurement]] tables."""
        return [self.candidates[k].entry for k in self.chosen]


def log_det(information: ArrayLike, column_scales: ArrayLike, *, eps: float = EPS) -> np.ndarray:
    """log det(S F S + eps I) of information matrices F (..., P, P) in natural coordinates
    (S: the dimensionless units); stacks are evaluated at once."""
    S = np.asarray(column_scales, dtype=float)
    A = np.asarray(information) * S[:, None] * S[None, :] + eps * np.eye(S.shape[0])
    return np.linalg.slogdet(A)[1]


class _Rows:
    """Jacobian rows of the existing data, the priors and every candidate; the status
    (std, determined) of any chosen set from them (`analyse`)."""

    def __init__(self, existing, prior, candidates, slices, parameterisation, values):
        self.existing, self.prior, self.J, self.slices = existing, prior, candidates, slices
        self.param, self.values = parameterisation, values
        self.S = parameterisation.column_scales

    def candidate(self, k):
        return self.J[self.slices[k]]

    def status(self, chosen):
        Jd = np.concatenate([self.existing] + [self.candidate(k) for k in chosen])
        unc = analyse(np.concatenate([Jd, self.prior]), Jd.shape[0], self.S)
        det = np.isfinite(unc.std) & ~np.isin(np.arange(self.S.shape[0]), unc.poorly_determined)
        return self.to_units(unc.std), det, unc.std

    def to_units(self, std_z):
        log = np.array([p.scale == "log" for p in self.param.parameters])
        return np.where(log, self.values * std_z, std_z)


def _greedy(info_s, base_s, costs, budget, done, count=None, eps=EPS):
    """Greedy choice: indices, until `done` (chosen -> bool), the budget or no gain; info_s
    (K, P, P) and base_s dimensionless. Each step takes the candidate with the largest log det
    gain per unit cost (D-optimal); with `count` (chosen -> number of determined parameters),
    the largest gain in that number per unit cost first, the log det gain per unit cost among
    equals."""
    K, P = info_s.shape[0], base_s.shape[0]
    chosen, spent, current = [], 0.0, base_s + eps * np.eye(P)
    n_now = count(chosen) if count is not None else 0
    while not done(chosen):
        free = np.array([k not in chosen and spent + costs[k] <= budget * (1 + 1e-12) for k in range(K)])
        if not free.any():
            break
        ld0 = np.linalg.slogdet(current)[1]
        gain = np.where(free, np.linalg.slogdet(current[None] + info_s)[1] - ld0, -np.inf)
        more = np.zeros(K)
        if count is not None:
            more = np.array([count([*chosen, k]) - n_now if free[k] else 0 for k in range(K)], dtype=float)
        order = np.lexsort((-(gain / costs), -(more / costs)))  # the count first, then the information
        k = int(order[0])
        if not (gain[k] > MIN_GAIN or more[k] > 0):
            break
        chosen.append(k)
        spent += costs[k]
        current = current + info_s[k]
        n_now += int(more[k])
    return chosen


def design(
    study: Any, candidates: Any, *, budget: float | None = None, identification: Any = None, quiet: bool = True
) -> Design:
    """Choose the measurements to make next (greedy D-optimal; see the module docstring).

    Arguments:
        study: a `Study` (`load_study`).
        candidates: a candidate file (path) or `Candidate`s (`rotorjax.identify.load_candidates`).
        budget: the total cost allowed; None: the smallest greedy set that determines every
            parameter that any set of the candidates determines (a chosen candidate that is not
            needed in the end is dropped again).
        identification: the study's `Identification` (None: `identify(study)` is run, without
            the walk of the family of acceptable fits); the information is evaluated at its
            estimate.
        quiet: no progress line from `identify`.

    Returns:
        A `Design`; `Design.message` answers first whether and how every parameter is
        determined, or "no candidate set determines X: X does not enter any candidate".
    """
    from ._study import identify

    if budget is not None and not (isinstance(budget, (int, float)) and budget > 0 and math.isfinite(budget)):
        raise ConfigError(f"budget: must be a finite number > 0, got {budget!r}")
    if not isinstance(candidates, (tuple, list)):
        candidates = load_candidates(candidates, study)
    candidates = tuple(candidates)
    bad = [c for c in candidates if not isinstance(c, Candidate)]
    if bad or not candidates:
        raise ConfigError(f"candidates: expected at least one Candidate (load_candidates), got {(bad or [[]])[0]!r}")
    if identification is None:  # the estimate only: the family of acceptable fits is not walked
        quick = dataclasses.replace(study, family=False) if dataclasses.is_dataclass(study) else study
        identification = identify(quick, quiet=quiet)
    ident = identification
    param = ident.problem.parameterisation
    existing = ident.problem
    z = np.asarray(ident.z, dtype=float)
    J0 = np.asarray(ident.uncertainty.jacobian)
    # the candidates in one problem of their own (a candidate may repeat an existing measurement,
    # which one problem's one-to-one pairing would refuse), one Jacobian of all their rows
    problem = make_problem(study.rotor, param, tuple(c.measurement for c in candidates), reduction="full")
    pairing, _ = problem.pair_at(ident.u)
    data = problem.data(pairing)
    e = problem.evaluate_and_jacobian_z(jnp.asarray(z), data)
    J, hz = np.asarray(e.jacobian)[: problem.n_data], np.asarray(e.predicted)
    slices = problem.plan.slices
    rows = _Rows(J0[: existing.n_data], J0[existing.n_data :], J, slices, param, np.asarray(ident.values, dtype=float))
    K, P = len(candidates), param.size
    info = np.stack([rows.candidate(k).T @ rows.candidate(k) for k in range(K)]) if K else np.zeros((0, P, P))
    common = dict(
        paths=tuple(param.paths),
        values=np.asarray(ident.values, dtype=float),
        candidates=candidates,
        information=info,
        existing_information=rows.existing.T @ rows.existing,
        prior_information=rows.prior.T @ rows.prior,
        predicted=tuple(hz[slices[k]] for k in range(K)),
        problem=problem,
        z=z,
        data=data,
        existing=existing,
        existing_jacobian=J0,
        pairing=ident.pairing,
        jacobian=J,
    )
    return _choose(common, rows, budget)


def with_budget(d: Design, budget: float | None) -> Design:
    """The design of `d`'s candidates for another budget (None: the smallest set that
    determines every determinable parameter), from `d`'s information: no new Jacobian."""
    if budget is not None and not (isinstance(budget, (int, float)) and budget > 0 and math.isfinite(budget)):
        raise ConfigError(f"budget: must be a finite number > 0, got {budget!r}")
    common = {f.name: getattr(d, f.name) for f in dataclasses.fields(Design) if f.name in _COMMON}
    return _choose(common, _rows_of(d), budget)


#: the fields of a `Design` that do not depend on the budget
_COMMON = (
    "paths", "values", "candidates", "information", "existing_information", "prior_information", "predicted",
    "problem", "z", "data", "existing", "existing_jacobian", "pairing", "jacobian",
)  # fmt: skip


def _rows_of(d):
    n0 = d.existing.n_data
    J0 = d.existing_jacobian
    return _Rows(J0[:n0], J0[n0:], d.jacobian, d.problem.plan.slices, d.existing.parameterisation, d.values)


def _choose(common, rows, budget):
    """The greedy choice for `budget` and its report (a `Design`)."""
    candidates, info, paths = common["candidates"], common["information"], common["paths"]
    F0, Fp = common["existing_information"], common["prior_information"]
    param = rows.param
    S = rows.S
    K, P = len(candidates), param.size
    costs = np.array([c.cost for c in candidates], dtype=float)
    scale2 = S[:, None] * S[None, :]
    info_s, base_s = info * scale2, (F0 + Fp) * scale2

    std0, det0, _ = rows.status([])
    _, det_all, _ = rows.status(list(range(K)))
    undeterminable = []
    seen = np.max(np.abs(np.concatenate([rows.existing, rows.J])), axis=0)
    for i in np.nonzero(~det_all)[0]:
        if not seen[i] > RTOL * max(float(seen.max(initial=0.0)), 1e-300):
            why = f"{paths[i]} does not enter any candidate (nor the existing measurements)"
        else:
            why = f"all candidates together leave {paths[i]} poorly determined (a singular value below 1)"
        undeterminable.append((paths[i], why))

    # greedy with a check: the D-optimal greedy set and the one that counts determined parameters
    # first; the set that determines more is taken (then the cheaper, then the larger log det)
    count = lambda ch: int(rows.status(ch)[1].sum())
    done = lambda ch: bool(np.all(rows.status(ch)[1][det_all]))
    sets = []
    for counted in (None, count):
        if budget is None:
            ch = _greedy(info_s, base_s, costs, math.inf, done, counted)
            for k in list(reversed(ch))[1:]:  # drop what the later choices made unnecessary
                rest = [j for j in ch if j != k]
                if done(rest):
                    ch = rest
        else:
            ch = _greedy(info_s, base_s, costs, float(budget), lambda ch: False, counted)
        ld = float(log_det(F0 + Fp + info[ch].sum(0), S)) if ch else float(log_det(F0 + Fp, S))
        sets.append((-count(ch), float(costs[ch].sum()) if budget is None else 0.0, -ld, ch))
    chosen = min(sets, key=lambda t: t[:3])[3]

    steps, total = [], 0.0
    std_prev, det_prev = std0, det0
    ld_prev = float(log_det(F0 + Fp, S))
    for n, k in enumerate(chosen):
        std_k, det_k, _ = rows.status(chosen[: n + 1])
        ld = float(log_det(F0 + Fp + info[chosen[: n + 1]].sum(0), S))
        total += costs[k]
        new = tuple(p for p, a, b in zip(paths, det_prev, det_k) if b and not a)
        steps.append(Step(k, candidates[k].entry, float(costs[k]), total, ld - ld_prev, std_prev, std_k, new))
        std_prev, det_prev, ld_prev = std_k, det_k, ld
    std1, det1, stdz1 = rows.status(chosen)
    x = rows.values
    log = np.array([p.scale == "log" for p in param.parameters])
    with np.errstate(over="ignore", invalid="ignore"):
        lo = np.where(log, x * np.exp(-Z90 * stdz1), x - Z90 * stdz1)
        hi = np.where(log, x * np.exp(Z90 * stdz1), x + Z90 * stdz1)
    for i, p in enumerate(param.parameters):  # an interval never leaves the bounds
        lo[i], hi[i] = max(lo[i], p.lower), min(hi[i], p.upper)

    n_det, cost = int(det1.sum()), float(sum(costs[k] for k in chosen))
    what = f"{len(chosen)} measurement{'s' if len(chosen) != 1 else ''} (cost {cost:g})"
    verb = "determines" if len(chosen) == 1 else "determine"
    if undeterminable:
        message = "; ".join(f"no candidate set determines {p}: {why}" for p, why in undeterminable)
        message += f"; the greedy set of {what} determines {n_det} of {P}"
    elif n_det == P:
        message = f"{what} {verb} all {P} parameters"
        if budget is not None:
            message += f" (budget {budget:g})"
    else:
        miss = ", ".join(p for p, d in zip(paths, det1) if not d)
        message = f"within the budget {budget:g}: {what} {verb} {n_det} of {P} parameters; undetermined: {miss}"
    return Design(
        **common,
        chosen=tuple(chosen),
        steps=tuple(steps),
        cost=cost,
        budget=None if budget is None else float(budget),
        std_before=std0,
        std_after=std1,
        interval_90_after=np.stack([lo, hi], axis=1),
        determined_before=det0,
        determined=det1,
        undeterminable=tuple(undeterminable),
        message=message,
    )


def determined_by(d: Design, chosen: Sequence[int]) -> np.ndarray:
    """(P,) bool: the parameters the existing measurements and the candidates `chosen`
    (indices) determine (the same test as `Design.determined`)."""
    return _rows_of(d).status(list(chosen))[1]


def verify(d: Design, n: int, *, seed: int = 0, start: str = "estimate", max_iterations: int = 100) -> dict:
    """Simulate the existing and the chosen measurements `n` times from the estimate (taken as
    the truth) with their stated noise (seeded), fit each data set (Levenberg-Marquardt, all data
    sets in one vmapped loop), and count how often the truth lies inside each fit's own 90 %
    interval (first-order, as reported).

    `start`: "estimate" (the fits start at the truth: a check of the predicted precision, the
    local question the information answers) or "initial" (the study's initial values: a local
    fit without the global search, which on a multimodal study may end in another basin). No
    global search runs either way.

    Returns {"runs", "seed", "start", "covered": {path: count}, "all_covered": count,
    "converged": count, "recovered": {path: [value per run]}, "truth": {path: value}}."""
    if start not in ("estimate", "initial"):
        raise ConfigError(f"verify start: must be one of estimate, initial, got {start!r}")
    p0 = d.existing.full_model
    param = p0.parameterisation
    z = jnp.asarray(d.z)
    data0 = p0.data(d.pairing)
    n0 = p0.n_data
    truth0 = np.asarray(p0.evaluate_z(z, data0)[0])
    if d.chosen:
        p1 = make_problem(p0.rotor, param, [d.candidates[k].measurement for k in d.chosen], reduction="full")
        pairing1, _ = p1.pair_at(param.u_from_natural(z))
        data1 = p1.data(pairing1)
        truth1 = np.asarray(p1.evaluate_z(z, data1)[0])
        sigma = np.concatenate([p0.sigma, p1.sigma])
    else:
        p1, data1, truth1, sigma = None, {}, np.zeros(0), p0.sigma

    def residuals_z(zz, dat):
        r0 = p0.residuals_z(zz, dat[0])  # existing rows, then the priors
        if p1 is None:
            return r0
        return jnp.concatenate([r0[:n0], p1.residuals_z(zz, dat[1])[: p1.n_data], r0[n0:]])

    def residuals_u(u, dat):
        return residuals_z(param.natural_from_u(u), dat)

    rng = np.random.default_rng(seed)
    truth = np.concatenate([truth0, truth1])
    hz = truth[None, :] + rng.standard_normal((n, truth.shape[0])) * sigma[None, :]
    batch = lambda tree: jax.tree_util.tree_map(lambda a: jnp.stack([jnp.asarray(a)] * n), tree)
    data = (dict(batch(data0), hz=jnp.asarray(hz[:, :n0])), dict(batch(data1), hz=jnp.asarray(hz[:, n0:])))
    u_start = param.u_from_natural(z) if start == "estimate" else jnp.asarray(param.init())
    u0 = jnp.stack([jnp.asarray(u_start)] * n)
    options = FitOptions(quiet=True, max_iterations=max_iterations)
    res = fit(residuals_u, u0, data, n0 + (p1.n_data if p1 else 0), options=options)
    from ._fit import CONVERGED_REASONS

    zs = jax.vmap(param.natural_from_u)(res.u)
    Js = np.asarray(jax.jit(jax.vmap(jax.jacfwd(residuals_z)))(zs, data))
    zs = np.asarray(zs)
    std = np.stack([covariance_from_jacobian(Jk, param.column_scales)[1] for Jk in Js])
    inside = np.abs(zs - d.z[None, :]) <= Z90 * std
    values = np.asarray(jax.vmap(param.values_from_natural)(jnp.asarray(zs)))
    return {
        "runs": int(n),
        "seed": int(seed),
        "start": start,
        "truth": dict(zip(d.paths, d.values.tolist())),
        "covered": dict(zip(d.paths, inside.sum(0).astype(int).tolist())),
        "all_covered": int(np.all(inside, axis=1).sum()),
        "converged": int(np.isin(np.asarray(res.reason), CONVERGED_REASONS).sum()),
        "recovered": {path: values[:, i].tolist() for i, path in enumerate(d.paths)},
    }


__all__ = ["EPS", "Design", "Step", "design", "determined_by", "log_det", "verify", "with_budget"]
