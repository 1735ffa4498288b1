"""Starting points for fits to run-up curves: the unbalance eliminated, a screening, local fits.

A curve fit from a nominal model is strongly non-convex in the stiffnesses and damping (a
predicted peak a few percent off the measured one leaves the residuals of the whole
resonance flat), and the unbalance multiplies everything. What this search does, before the
ordinary fit:

1. variable projection: the response is linear in the complex unbalances c = kg_m e^{i phase},
   so at every model (stiffness, damping, ...) the c that best explain the phased curves
   follow from a small linear least-squares problem (`_response.linear_unbalance`, on the
   linearised residuals (P - Y) / Y). The remaining problem has only the other parameters,
   and its residuals never suffer from a wrong unbalance;
2. screening: a Latin-hypercube design over the bounds of the other parameters (natural
   coordinates, `SCREEN_PER_PARAMETER` x P candidates), evaluated by one compiled, vmapped
   program (in chunks of `CHUNK`) on every `THIN`-th point of the curves;
3. local fits: Levenberg-Marquardt on the projected problem (thinned curves) from the
   `LOCAL_STARTS` best distinct candidates, all in one vmapped loop;
4. the best of them and the next distinct one (optima that coincide count once), with their
   projected unbalances (from the screening's program), become the starting points of the
   ordinary fit of every parameter on the full curves (which then ends at the optimum of the
   stated residuals, and gives the Laplace intervals).

It applies when every study unbalance has both its amount and its phase fitted (and no link
ties them to other values) and at least one curve has a phase.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from ..._compile import compile_bound_jit
from .._fit import FitOptions, fit
from .._parameters import unbalance_path
from . import _response
from ._plan import predict, weighted

#: screening candidates per projected parameter (at least MIN_SCREEN)
SCREEN_PER_PARAMETER = 64
MIN_SCREEN = 128
#: every THIN-th point of each curve in the screening and the projected fits
THIN = 3
#: local fits of the projected problem
LOCAL_STARTS = 6
#: two local optima closer than this in every coordinate (fraction of the range) are one
DISTINCT = 1e-3
#: candidates per call of the compiled screening program (the same program then gives the
#: unbalances of the local optima)
CHUNK = 32


def _unbalance_columns(problem):
    """(projected-away indices, kept indices, per unbalance (kg index, phase index)) or None."""
    par = problem.parameterisation
    if not par.unbalances:
        return None
    where = {}
    for i, p in enumerate(par.parameters):
        hits = [unbalance_path(q) for q in p.paths]
        if any(h is not None for h in hits):
            if len(p.paths) != 1:
                return None
            where[hits[0]] = i
    cols = []
    for u in par.unbalances:
        if (u[0], "kg_m") not in where or (u[0], "phase_deg") not in where:
            return None
        cols.append((where[(u[0], "kg_m")], where[(u[0], "phase_deg")]))
    gone = sorted(i for pair in cols for i in pair)
    kept = [i for i in range(par.size) if i not in gone]
    return gone, kept, cols


def thinned_measurements(measurements) -> list:
    """The measurements with every THIN-th point of each run-up curve (the others as they are)."""
    ms = []
    for m in measurements:
        if getattr(m, "excitation", None) == "unbalance" and m.points >= 3 * THIN:
            keep = slice(None, None, THIN)
            m = dataclasses.replace(
                m,
                rpm=m.rpm[keep],
                amplitude=m.amplitude[keep],
                phase_deg=None if m.phase_deg is None else m.phase_deg[keep],
                sigma_log=m.sigma_log[keep],
            )
        ms.append(m)
    return ms


def _thinned(problem, make_problem):
    """The problem on every THIN-th point of each curve (the spectral measurements kept)."""
    return make_problem(problem.rotor, problem.parameterisation, thinned_measurements(problem.measurements))


def _projected(problem, cols, kept):
    """evaluate(u_kept, data) -> (residuals, values x, kg_m (U,), phase_deg (U,)) with the
    unbalances solved linearly (one forced-response solve per evaluation), and residuals(u_kept,
    data), its first part."""
    par = problem.parameterisation
    plan = problem.plan
    kept = np.asarray(kept)
    u_base = jnp.asarray(par.init())
    lo = np.array([p.lower for p in par.parameters])
    hi = np.array([p.upper for p in par.parameters])
    ik = np.array([a for a, _ in cols])

    def evaluate(u_kept, data):
        u = u_base.at[kept].set(u_kept)
        x = par.values(u)
        rotor = par.apply_values(problem.rotor, x)
        bs = _response.bases(rotor, plan.response)
        c = _response.linear_unbalance(plan.response, bs, data["hz"], plan.sigma, plan.response_slices)
        kg, ph = _response.unbalance_values(c)
        kg = jnp.clip(kg, lo[ik] * (1 + 1e-9), hi[ik] * (1 - 1e-9))
        rows, _ = predict(plan, rotor, (kg, ph), data["pairing"], bases=bs)
        return weighted(plan, rows, data["hz"]), x, kg, ph

    def residuals(u_kept, data):
        return evaluate(u_kept, data)[0]

    return evaluate, residuals


def screen_size(problem) -> int:
    found = _unbalance_columns(problem)
    if found is None or problem.plan.response is None or not problem.plan.response.phased:
        return 0
    k = len(found[1])
    return max(MIN_SCREEN, SCREEN_PER_PARAMETER * k) if k else 0


def _latin_hypercube(n, d, rng):
    q = (np.argsort(rng.random((n, d)), axis=0) + rng.random((n, d))) / n
    return 0.02 + 0.96 * q


def starts(problem, data, make_problem, *, seed=0, quiet=True, tolerance=1e-8):
    """Starting points u (K, P) of the full problem from the search above, best first, or None
    where it does not apply."""
    plan = problem.plan
    if plan.response is None or not plan.response.phased:
        return None
    found = _unbalance_columns(problem)
    if found is None:
        return None
    _gone, kept, cols = found
    par = problem.parameterisation
    thin = _thinned(problem, make_problem)
    tdata = thin.data(data["pairing"])
    ev_thin, res_thin = _projected(thin, cols, kept)
    k = len(kept)
    if k == 0:
        u_cands = np.zeros((1, 0))
    else:
        rng = np.random.default_rng(seed)
        n = screen_size(problem)
        q = _latin_hypercube(n, k, rng)
        u_cands = np.log(q) - np.log1p(-q)
        u_cands = np.concatenate([np.asarray(par.init())[kept][None], u_cands], axis=0)

    # one compiled program for the screening (in chunks of CHUNK candidates) and for the
    # unbalances of the local optima: (loss, values, kg_m, phase_deg) per candidate
    def one(u):
        r, x, kg, ph = ev_thin(u, tdata)
        return r @ r, x, kg, ph

    chunk = compile_bound_jit(jax.vmap(one))

    def evaluate(U):
        U = np.asarray(U, dtype=float)
        n = U.shape[0]
        pad = np.concatenate([U, np.repeat(U[-1:], (-n) % CHUNK, axis=0)])
        parts = [chunk(jnp.asarray(pad[i : i + CHUNK])) for i in range(0, pad.shape[0], CHUNK)]
        return [np.concatenate([np.asarray(p[j]) for p in parts])[:n] for j in range(4)]

    loss = evaluate(u_cands)[0]
    loss = np.where(np.isfinite(loss), loss, np.inf)
    order = np.argsort(loss)
    chosen = []
    for i in order:  # distinct: at least 10 % of the range apart in some coordinate
        q = 1.0 / (1.0 + np.exp(-u_cands[i]))
        if all(np.max(np.abs(q - 1.0 / (1.0 + np.exp(-u_cands[j])))) > 0.1 for j in chosen):
            chosen.append(i)
        if len(chosen) == LOCAL_STARTS:
            break
    u0 = jnp.asarray(u_cands[np.array(chosen)])
    B = u0.shape[0]
    batch = jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (B, *a.shape)), tdata)
    options = FitOptions(tolerance=tolerance, max_iterations=100, quiet=quiet)
    if k:
        res = fit(res_thin, u0, batch, thin.n_data, options=options)
        u_loc, l_loc = np.asarray(res.u), np.asarray(res.loss)
    else:
        u_loc, l_loc = np.asarray(u0), np.zeros(1)
    best = [int(i) for i in np.argsort(np.where(np.isfinite(l_loc), l_loc, np.inf))]
    # the two best distinct optima (local fits that ended at the same point count once)
    sig = lambda u: 1.0 / (1.0 + np.exp(-u))
    picked = [best[0]]
    for i in best[1:]:
        if np.isfinite(l_loc[i]) and np.max(np.abs(sig(u_loc[i]) - sig(u_loc[best[0]])), initial=0.0) > DISTINCT:
            picked.append(i)
            break
    _, xs, kgs, phs = evaluate(u_loc[np.array(picked)])
    return np.stack([with_unbalances(par, cols, x, kg, ph) for x, kg, ph in zip(xs, kgs, phs)])


def with_unbalances(par, cols, x, kg, ph):
    """The unconstrained start u of values x with the projected unbalances (kg_m, phase_deg per
    unbalance, `cols` their parameter indices) put in, each phase moved by whole turns into its
    bounds (not finite where a value is not)."""
    x = np.array(x)
    for (a, b), g, p in zip(cols, kg, ph):
        lo, hi = par.parameters[b].lower, par.parameters[b].upper
        p = p + 360.0 * max(np.ceil((lo - p) / 360.0), 0.0) - 360.0 * max(np.ceil((p - hi) / 360.0), 0.0)
        x[a], x[b] = g, min(max(p, lo + 1e-9 * (hi - lo)), hi - 1e-9 * (hi - lo))
    return np.asarray(par.init(x))


__all__ = ["starts", "with_unbalances"]
