"""The fitting loop: jit-compiled end to end, several starts in one vmapped step, stopping on
tolerances (the iteration limit is only a safeguard and counts as not converged).

Optimiser. The objective is a small nonlinear weighted least-squares problem (a handful of
parameters, a handful to a few dozen residuals). The default is Levenberg-Marquardt, written
as an optax `GradientTransformationExtraArgs` (`levenberg_marquardt`): the residual
Jacobian costs one forward-mode pass per parameter (`jax.jacfwd`, vmapped), Gauss-Newton
steps converge quadratically on zero-residual problems (noiseless recovery to 1e-6 relative
in a few iterations, where a gradient-only method needs many line searches and stops at
sqrt(tolerance) accuracy), the Marquardt damping keeps steps safe far from the optimum, and
the same Jacobian gives the Laplace covariance afterwards. `optax.lbfgs` with its zoom line
search is available as `optimizer="lbfgs"` (same loop, same stopping rules) for problems with
many parameters, where a Jacobian per step would be too dear.

Loss = sum of squared weighted residuals ((predicted - measured) / sigma, and prior rows):
a chi-square, comparable with the number of measurements.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable
from functools import partial
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

OPTIMIZERS = ("levenberg-marquardt", "lbfgs")


#: reason codes of `FitResult.reason`
REASONS = {
    0: "running",
    1: "step below tolerance",
    2: "relative loss change below tolerance",
    3: "gradient below tolerance",
    4: "no step reduces the loss further (a minimum to machine precision)",
    5: "iteration limit reached before the tolerances were met",
    6: "the loss became non-finite",
}
CONVERGED_REASONS = (1, 2, 3, 4)


# ---------------------------------------------------------------------------------------
class LevenbergMarquardtState(NamedTuple):
    """State of `levenberg_marquardt`: damping, and what the last step found."""

    damping: jax.Array
    residuals: jax.Array  # at the current parameters (after the update)
    loss: jax.Array
    accepted: jax.Array
    gradient_norm: jax.Array  # |J^T r|_inf at the parameters before the update
    proposed: jax.Array  # |proposed step|_inf (accepted or not)
    predicted: jax.Array  # loss reduction the linearisation predicted for it, relative


def levenberg_marquardt(
    initial_damping: float = 1e-3, max_damping: float = 1e16
) -> optax.GradientTransformationExtraArgs:
    """Levenberg-Marquardt steps as an optax transformation.

    `update(grads, state, params, *, residual_fn)` ignores `grads`: it linearises
    `residual_fn` at `params` (`jax.jacfwd`), solves (J^T J + lambda diag(J^T J)) d = -J^T r
    (Marquardt's scaling), and returns `d` if the loss sum(r^2) decreases, else zeros; lambda
    follows Nielsen's rule (shrinks with a good gain ratio, grows fourfold on a rejected step).
    `params` is a 1-D array.
    """

    def init_fn(params):
        n = jnp.zeros(())
        return LevenbergMarquardtState(
            damping=jnp.asarray(initial_damping, dtype=float),
            residuals=jnp.zeros((0,)),
            loss=jnp.inf + n,
            accepted=jnp.asarray(False),
            gradient_norm=jnp.inf + n,
            proposed=jnp.inf + n,
            predicted=jnp.inf + n,
        )

    def update_fn(updates, state, params=None, *, residual_fn, **extra):
        del updates, extra
        r, J = _value_and_jacobian(residual_fn, params)
        loss = r @ r
        g = J.T @ r
        A = J.T @ J
        d = jnp.diagonal(A)
        d = jnp.maximum(d, 1e-12 * jnp.maximum(jnp.max(d), 1e-300))
        lam = state.damping
        step = -jnp.linalg.solve(A + lam * jnp.diag(d), g)
        r_new = residual_fn(params + step)
        loss_new = r_new @ r_new
        predicted = -(2.0 * g @ step + step @ (A @ step))
        gain = (loss - loss_new) / jnp.where(predicted > 0, predicted, jnp.inf)
        ok = jnp.isfinite(loss_new) & (loss_new < loss) & (gain > 1e-4) & jnp.all(jnp.isfinite(step))
        lam_new = jnp.where(ok, lam * jnp.maximum(1.0 / 3.0, 1.0 - (2.0 * gain - 1.0) ** 3), lam * 4.0)
        lam_new = jnp.clip(lam_new, 1e-12, 2 * max_damping)
        new_state = LevenbergMarquardtState(
            damping=lam_new,
            residuals=jnp.where(ok, r_new, r),
            loss=jnp.where(ok, loss_new, loss),
            accepted=ok,
            gradient_norm=jnp.max(jnp.abs(2.0 * g)),
            proposed=jnp.max(jnp.abs(step)),
            predicted=predicted / jnp.maximum(loss, 1e-300),
        )
        return jnp.where(ok, step, jnp.zeros_like(step)), new_state

    return optax.GradientTransformationExtraArgs(init_fn, update_fn)


def _value_and_jacobian(fn, x):
    def both(x):
        r = fn(x)
        return r, r

    J, r = jax.jacfwd(both, has_aux=True)(x)
    return r, J


# ---------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class FitOptions:
    """Options of the loop (static).

    Arguments:
        optimizer: "levenberg-marquardt" (default) or "lbfgs".
        tolerance: stop when an accepted step moves u by less than tolerance * (1 + |u|),
            when the loss changes by less than tolerance relative, or when |grad loss| <
            tolerance.
        max_iterations: safeguard; reaching it means not converged.
        quiet: no progress line.
    """

    optimizer: str = "levenberg-marquardt"
    tolerance: float = 1e-10
    max_iterations: int = 200
    quiet: bool = False


class FitResult(NamedTuple):
    """Per start (leading axis B): final u, loss, residuals, iterations, stop reason,
    and the loss history (max_iterations + 1, B; NaN after the stop)."""

    u: jax.Array
    loss: jax.Array
    residuals: jax.Array
    iterations: jax.Array
    reason: jax.Array
    history: jax.Array

    @property
    def converged(self):
        return jnp.isin(self.reason, jnp.asarray(CONVERGED_REASONS))


def _progress(it, loss, worst, running, total):
    msg = (
        f"identify: iteration {int(it):4d}  loss {float(loss):.6e}  "
        f"worst |residual| {float(worst):.4g} sigma  ({int(running)}/{int(total)} starts running)"
    )
    if sys.stderr.isatty():
        sys.stderr.write("\r" + msg)
    else:
        sys.stderr.write(msg + "\n")
    sys.stderr.flush()


def _loss_fn(residual_fn):
    def loss(u):
        r = residual_fn(u)
        return r @ r

    return loss


@partial(jax.jit, static_argnames=("residual_fn", "n_data", "options"))
def fit(
    residual_fn: Callable, u0: jax.Array, data: Any, n_data: int, *, options: FitOptions = FitOptions()
) -> FitResult:
    """Minimise sum(residual_fn(u, data)^2) from every start in one compiled loop.

    Arguments:
        residual_fn: (u (P,), data) -> weighted residuals (R,), the first `n_data`
            of which are the measurements (the rest priors). Static: pass the same function
            object to reuse the compiled loop.
        u0: starting points, shape (B, P) (unconstrained coordinates).
        data: a pytree of arrays with leading axis B (measured values, pairing, ...): what
            `residual_fn` takes besides u, one per start (or one per data set).
        n_data: number of measurement residuals (for the progress line's worst residual).
        options: a `FitOptions`.

    Returns:
        A `FitResult` with a leading axis B.
    """
    B, _P = u0.shape
    tol = options.tolerance
    lm = options.optimizer == "levenberg-marquardt"
    opt = levenberg_marquardt() if lm else optax.lbfgs()

    def one_init(u, dat):
        r = residual_fn(u, dat)
        state = opt.init(u)
        if lm:
            state = state._replace(residuals=r, loss=r @ r)
        return state, r

    def one_step(u, state, dat):
        fn = partial(lambda uu, dd: residual_fn(uu, dd), dd=dat)
        if lm:
            upd, state = opt.update(jnp.zeros_like(u), state, u, residual_fn=fn)
            u_new = optax.apply_updates(u, upd)
            return u_new, state, state.residuals, state.accepted, state.gradient_norm
        loss_fn = _loss_fn(fn)
        value, grad = optax.value_and_grad_from_state(loss_fn)(u, state=state)
        upd, state = opt.update(grad, state, u, value=value, grad=grad, value_fn=loss_fn)
        u_new = optax.apply_updates(u, upd)
        r = fn(u_new)
        return u_new, state, r, r @ r < value, jnp.max(jnp.abs(grad))

    states, r0 = jax.vmap(one_init)(u0, data)
    loss0 = jnp.sum(r0**2, axis=1)
    history = jnp.full((options.max_iterations + 1, B), jnp.nan).at[0].set(loss0)
    carry0 = (
        0,
        u0,
        states,
        r0,
        loss0,
        jnp.zeros(B, jnp.int32),  # reason
        jnp.zeros(B, jnp.int32),  # iterations
        history,
    )

    def cond(c):
        it, *_, reason, _, _ = c
        return (it < options.max_iterations) & jnp.any(reason == 0)

    def body(c):
        it, u, st, r, loss, reason, iters, hist = c
        u_new, st_new, r_new, accepted, gnorm = jax.vmap(one_step)(u, st, data)
        loss_new = jnp.sum(r_new**2, axis=1)
        running = reason == 0
        du = jnp.max(jnp.abs(u_new - u), axis=1)
        small_step = accepted & (du <= tol * (1.0 + jnp.max(jnp.abs(u), axis=1)))
        small_change = accepted & (jnp.abs(loss - loss_new) <= tol * jnp.maximum(loss, 1e-300))
        if lm:
            # MINPACK-style: the proposed Gauss-Newton step itself (accepted or not) is below
            # the step tolerance, or the linearisation promises no relative gain
            small_step = small_step | (st_new.proposed <= tol * (1.0 + jnp.max(jnp.abs(u), axis=1)))
            small_change = small_change | (accepted & (st_new.predicted <= tol))
            stuck = st_new.damping >= 1e16
        else:
            stuck = ~accepted & (jnp.abs(loss - loss_new) <= tol * jnp.maximum(loss, 1e-300))
        new_reason = jnp.where(
            ~jnp.isfinite(loss_new),
            6,
            jnp.where(
                small_step,
                1,
                jnp.where(
                    small_change,
                    2,
                    jnp.where(
                        gnorm <= tol,
                        3,
                        jnp.where(stuck | (loss_new <= 0.0), 4, 0),
                    ),
                ),
            ),
        )
        keep = lambda new, old: jnp.where(running.reshape(running.shape + (1,) * (new.ndim - 1)), new, old)
        u = keep(u_new, u)
        r = keep(r_new, r)
        st = jax.tree_util.tree_map(keep, st_new, st)
        loss = jnp.where(running, loss_new, loss)
        reason = jnp.where(running, new_reason, reason)
        iters = iters + running.astype(jnp.int32)
        hist = hist.at[it + 1].set(jnp.where(running, loss, jnp.nan))
        if not options.quiet:
            best = jnp.argmin(loss)
            worst = jnp.max(jnp.abs(r[best, :n_data]))
            jax.debug.callback(_progress, it + 1, loss[best], worst, jnp.sum(reason == 0), B, ordered=True)
        return (it + 1, u, st, r, loss, reason, iters, hist)

    _, u, _, r, loss, reason, iters, hist = jax.lax.while_loop(cond, body, carry0)
    reason = jnp.where(reason == 0, 5, reason)
    return FitResult(u=u, loss=loss, residuals=r, iterations=iters, reason=reason, history=hist)


def starting_points(parameterisation: Any, starts: int, *, seed: int = 0) -> np.ndarray:
    """Start 0 at the initial values; the others spread uniformly (in natural coordinates)
    over the middle 90 % of the bounds, from a fixed seed. Shape (starts, P)."""
    u0 = np.asarray(parameterisation.init())[None, :]
    if starts <= 1:
        return u0
    rng = np.random.default_rng(seed)
    q = rng.uniform(0.05, 0.95, size=(starts - 1, parameterisation.size))
    u = np.log(q) - np.log1p(-q)
    return np.concatenate([u0, u], axis=0)


__all__ = [
    "CONVERGED_REASONS",
    "OPTIMIZERS",
    "REASONS",
    "FitOptions",
    "FitResult",
    "LevenbergMarquardtState",
    "fit",
    "levenberg_marquardt",
    "starting_points",
]
