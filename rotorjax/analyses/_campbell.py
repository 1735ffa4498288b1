"""Campbell diagrams: all speeds in one compiled, vmapped call; branches tracked by MAC."""

from __future__ import annotations

from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import AnalysisError
from .._pytree import pytree_dataclass, static
from ..eigen import choose_solver, frequencies, prepare, solve
from ..model import Rotor, warn_outside_tables
from ..reduction import DEFAULT_TOLERANCE, basis_name, reduced_pair
from ._common import ArrayLike, check_count, check_speeds, rpm_to_rad_s, whirl_labels
from ._reduce import plan_rungs


@pytree_dataclass
class Campbell:
    """Whirl frequencies of tracked mode branches over a speed grid.

    Fields:
        rpm: speeds (rpm), shape (S,).
        frequency_hz: damped natural frequency of each branch (Hz), shape (S, B).
        whirl: +1 forward / -1 backward / 0 none, shape (S, B); at 0 rpm, where whirl has no
            direction, each point carries its branch's label.
        damping_ratio: shape (S, B).
        branch_whirl: the label of each branch (its most common one), shape (B,).
        error_estimate: estimated max relative error of the reported frequencies against the
            full model (0 for the full model; see `rotorjax.reduction`).
        solver: the eigen-solver path used.
        method: "full" or "reduced(m=...)" or "reduced(m=...,q=...)" (`rotorjax.reduction.basis_spec`):
            pseudo-modal basis of m modes + gyroscopic correction.
    """

    rpm: jax.Array
    frequency_hz: jax.Array
    whirl: jax.Array
    damping_ratio: jax.Array
    branch_whirl: jax.Array
    error_estimate: jax.Array
    solver: str = static()
    method: str = static(default="full")

    def whirl_labels(self) -> list:
        """'forward' / 'backward' / 'none' per speed and branch, nested lists (S, B)."""
        return whirl_labels(self.whirl)


def _assign(mac, k: int):
    """Greedy one-to-one assignment maximising MAC: rows (tracked) -> columns (candidates)."""

    def body(_, carry):
        m, out = carry
        flat = jnp.argmax(m)
        r, c = flat // m.shape[1], flat % m.shape[1]
        out = out.at[r].set(c.astype(out.dtype))
        m = m.at[r, :].set(-1.0).at[:, c].set(-1.0)
        return m, out

    _, out = jax.lax.fori_loop(0, k, body, (mac, jnp.zeros(k, jnp.int32)))
    return out


def track(states: jax.Array, values: Any, k: int) -> Any:
    """Track `k` branches through a sequence of eigensolutions by the modal assurance criterion.

    Arguments:
        states: (S, N, D) unit eigenvectors per speed (modes ascending at each speed).
        values: pytree of (S, N, ...) arrays to reorder along the branches.
        k: number of branches, started from the k lowest modes at the first speed.

    Returns:
        `values` reordered to (S, k, ...) so that column j follows one branch.
    """
    first = jnp.arange(k, dtype=jnp.int32)

    def step(prev, cur_state):
        mac = jnp.abs(jnp.conj(prev) @ cur_state.T) ** 2  # (k, N)
        best = jnp.argmax(mac, axis=1).astype(jnp.int32)
        # the best match of every branch is usually distinct: then it is the optimal assignment;
        # only when two branches claim one mode run the greedy one-to-one assignment
        clash = jnp.any((best[:, None] == best[None, :]) & ~jnp.eye(k, dtype=bool))
        idx = jax.lax.cond(clash, lambda m: _assign(m, k), lambda m: best, mac)
        return cur_state[idx], idx

    _, idx = jax.lax.scan(step, states[0, :k], states[1:])
    idx = jnp.concatenate([first[None, :], idx], axis=0)  # (S, k)
    return jax.tree_util.tree_map(
        lambda v: jnp.take_along_axis(v, idx.reshape(idx.shape + (1,) * (v.ndim - 2)), axis=1), values
    )


def _campbell_core(f, rpm, count: int):
    """Sweep prepared factors over `rpm` and track branches: (frequency_hz, whirl, zeta, label)."""
    omegas = rpm_to_rad_s(rpm)
    sols = jax.vmap(solve, in_axes=(None, 0))(f, omegas)
    n = sols.omega_d.shape[1]
    k = min(n, 2 * count + 4)  # track a margin of extra branches, report the lowest `count`
    wd, wh, zeta = track(sols.state, (sols.omega_d, sols.whirl, sols.damping_ratio), k)
    # report branches ascending at the first speed; ties (pairs degenerate at rest) are broken
    # by the next speed, so the order does not depend on an arbitrary eigenvector basis
    bucket = jnp.round(wd[0] / (1e-8 * jnp.max(wd[0]) + 1e-300))
    nxt = wd[1] if wd.shape[0] > 1 else wd[0]
    keep = jnp.lexsort((nxt, bucket))[:count]
    wd, wh, zeta = wd[:, keep], wh[:, keep], zeta[:, keep]
    fwd = jnp.sum(wh == 1, axis=0)
    bwd = jnp.sum(wh == -1, axis=0)
    label = jnp.where(fwd > bwd, 1, jnp.where(bwd > fwd, -1, 0)).astype(jnp.int32)
    wh = jnp.where((omegas == 0)[:, None], label[None, :], wh)
    return wd / (2 * jnp.pi), wh, zeta, label


#: grid points the error estimate of a reduced Campbell diagram checks (both ends included)
CHECK_POINTS = 17
#: a basis is accepted when its estimate is below this fraction of the tolerance: the estimate
#: samples the grid and compares with a basis that has an error of its own
SAFETY = 0.5


def _branch_error(freq_hz, rpm, f2, idx):
    """Estimated relative error of the tracked branches `freq_hz` (S, B) of a reduced model:
    at the grid points `idx`, each branch against the nearest frequency of the doubled basis
    (factors `f2`). Branches, not the lowest frequencies at the check speeds: a forward branch
    that climbs above other modes is still a reported branch."""
    fc = freq_hz[idx]  # (C, B)
    ref = jax.vmap(lambda w: frequencies(f2, w))(rpm_to_rad_s(rpm[idx])) / (2 * jnp.pi)  # (C, N2)
    gap = jnp.min(jnp.abs(fc[:, :, None] - ref[:, None, :]), axis=2)
    scale = jnp.abs(fc)
    ok = jnp.isfinite(fc) & (scale > 0)
    rel = jnp.where(ok, gap / jnp.where(ok, scale, 1.0), 0.0)
    return jnp.where(jnp.all(ok | (fc == 0)), jnp.max(rel), jnp.inf)


@partial(jax.jit, static_argnames=("count", "solver", "m", "estimate"))
def _campbell(rotor, rpm, count, solver, m, estimate):
    """One compiled program: the basis (or full model), the sweep and, with `estimate`, the
    error estimate of the basis (`_branch_error` at `CHECK_POINTS` grid points against the
    doubled basis)."""
    f2 = None
    if m is None:
        f, err = prepare(rotor, solver), jnp.asarray(0.0)
    else:
        f, f2 = reduced_pair(rotor, solver, m)
        err = jnp.asarray(jnp.nan)  # no estimate under tracing
    freq, wh, zeta, label = _campbell_core(f, rpm, count)
    if m is not None and estimate:
        idx = jnp.asarray(np.unique(np.linspace(0, rpm.shape[0] - 1, CHECK_POINTS).round().astype(int)))
        err = jnp.asarray(0.0) if f2 is None else _branch_error(freq, rpm, f2, idx)
    return Campbell(
        rpm=jnp.asarray(rpm, dtype=float),
        frequency_hz=freq,
        whirl=wh,
        damping_ratio=zeta,
        branch_whirl=label,
        error_estimate=err,
        solver=solver,
        method="full" if m is None else basis_name(m),
    )


def campbell(
    rotor: Rotor,
    rpm: ArrayLike,
    *,
    count: int = 6,
    solver: str | None = None,
    reduction: str | int | tuple[int, int] = "auto",
    tolerance: float = DEFAULT_TOLERANCE,
) -> Campbell:
    """Campbell diagram of `rotor` over the speed grid `rpm` (one compiled call).

    Speed-dependent bearings enter with their coefficients at each speed of the grid (the
    matrices are rebuilt per speed; a reduced basis then carries attachment modes at those
    bearings, `rotorjax.reduction.attachment_dofs`, and the error estimate compares with the
    doubled basis at the per-speed matrices).

    Branches start from the `count` lowest modes at the first speed and are followed by
    the modal assurance criterion of their state vectors, so they stay continuous through
    crossings; a margin of further branches is tracked so that a branch is never lost when
    others cross it.

    Arguments:
        rotor: the model.
        rpm: 1-D array of speeds (rpm), in the order to track along.
        count: number of branches (static).
        solver: None (from the model) or a more general path.
        reduction: "auto" (reduced when the model is large enough for it to pay and the
            estimated error meets `tolerance`), "full", "reduced" (smallest basis meeting
            `tolerance`, error if none), or a fixed basis: an int m (m rest modes and their
            gyroscopic corrections) or a pair (m, q) (m rest modes, the corrections of the
            lowest q); no estimate under tracing. Under `jax.jit` of this function "auto"
            means "full".
        tolerance: relative accuracy of the reported frequencies against the full model.

    Returns:
        A `Campbell`.

    Example (the ACWW 1000 rotor from rest to 3000 rpm: the first pair splits into a falling
    backward and a rising forward branch)::

        >>> import numpy as np, rotorjax as rj
        >>> c = rj.campbell(rj.examples.acww1000(), np.linspace(0.0, 3000.0, 31), count=2)
        >>> np.round(np.asarray(c.frequency_hz)[[0, 18, 30]], 2).tolist()
        [[9.81, 9.81], [6.07, 13.91], [4.53, 15.82]]
        >>> c.whirl_labels()[18], c.method
        (['backward', 'forward'], 'reduced(m=3,q=1)')
    """
    rpm = jnp.asarray(rpm, dtype=float)
    if rpm.ndim != 1 or rpm.shape[0] < 1:
        raise AnalysisError(f"rpm: expected a 1-D array of speeds, got shape {tuple(rpm.shape)}")
    check_speeds("rpm", rpm)
    count = check_count(count, rotor.n_dof)
    solver = choose_solver(rotor, solver)
    warn_outside_tables(rotor, rpm)
    rungs, estimate = plan_rungs(rotor, solver, count, tolerance, rpm, reduction)
    err = np.inf
    for m in rungs:
        # each rung is one compiled program that reports its own error estimate; the first
        # rung of the ladder usually meets the tolerance, so a diagram costs one compilation
        result = _campbell(rotor, rpm, count, solver, m, estimate)
        if not estimate or m is None:
            return result
        err = float(result.error_estimate)
        if err <= SAFETY * tolerance or len(rungs) == 1:
            return result
    if reduction == "reduced":
        raise AnalysisError(
            f"reduction: no reduced basis reaches tolerance {tolerance:g} (best estimate {err:.2g}); use the full model"
        )
    return _campbell(rotor, rpm, count, solver, None, False)


__all__ = ["Campbell", "campbell", "track"]
