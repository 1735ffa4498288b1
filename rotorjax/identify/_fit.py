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
import math
import sys
import time
from collections.abc import Callable
from functools import partial
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax.typing import ArrayLike

from .._compile import compile_bound_jit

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
    7: "abandoned: another start converged to an acceptable loss while this one was 10 x above it",
    8: "abandoned: above the best loss of the search and, at its pace, far from reaching it",
}
CONVERGED_REASONS = (1, 2, 3, 4)
#: the starts a global search gave up beside a better one
ABANDONED_REASONS = (7, 8)
#: in a global search (finite `FitOptions.acceptable_loss`), a start still running after this
#: many iterations...
ABANDON_AFTER = 15
#: ...above the best loss of the search (this batch's or `fit`'s `reference_loss`) and above
#: the acceptable loss is abandoned (reason 8) when, at its mean pace over the last
#: `ABANDON_WINDOW` iterations, it would need more than `ABANDON_PACE` iterations to reach the
#: best: creeping starts (slow valleys, parameters drifting to a bound) cost every start's
#: time in the vmapped loop and end where the best already is, or above it
ABANDON_WINDOW = 5
ABANDON_PACE = 100.0


# ---------------------------------------------------------------------------------------
class LevenbergMarquardtState(NamedTuple):
    """State of `levenberg_marquardt`: damping, the linearisation at the current parameters, and
    what the last step found."""

    damping: jax.Array
    residuals: jax.Array  # at the current parameters (after the update)
    jacobian: jax.Array  # d residuals / d params there
    loss: jax.Array
    evaluated: jax.Array  # residuals / jacobian hold the current parameters' (False after init)
    accepted: jax.Array
    gradient_norm: jax.Array  # |J^T r|_inf at the parameters before the update
    proposed: jax.Array  # |proposed step|_inf (accepted or not)
    predicted: jax.Array  # loss reduction the linearisation predicted for it, relative


def levenberg_marquardt(
    initial_damping: float = 1e-3, max_damping: float = 1e16
) -> optax.GradientTransformationExtraArgs:
    """Levenberg-Marquardt steps as an optax transformation.

    `update(grads, state, params, *, residual_fn)` ignores `grads`: from the residuals r and
    Jacobian J at `params` (carried in the state), it solves (J^T J + lambda diag(J^T J)) d =
    -J^T r (Marquardt's scaling), evaluates r and J at params + d in one forward-mode pass
    (`jax.jacfwd`), and returns `d` if the loss sum(r^2) decreases (the state then carries the
    new point's r and J), else zeros; lambda follows Nielsen's rule (shrinks with a good gain
    ratio, grows fourfold on a rejected step). The first update after `init` only evaluates r
    and J at `params` (returns zeros, `state.evaluated` becomes True). So each update
    evaluates the residual function once, as value and Jacobian together: in a compiled loop
    it is traced and compiled once (not three times: at the start, for the Jacobian and at
    the trial point), and a rejected step costs no second Jacobian at the same point.
    `params` is a 1-D array.
    """

    def init_fn(params):
        n = jnp.zeros(())
        return LevenbergMarquardtState(
            damping=jnp.asarray(initial_damping, dtype=float),
            residuals=jnp.zeros((0,)),
            jacobian=jnp.zeros((0, jnp.shape(params)[0])),
            loss=jnp.inf + n,
            evaluated=jnp.asarray(False),
            accepted=jnp.asarray(False),
            gradient_norm=jnp.inf + n,
            proposed=jnp.inf + n,
            predicted=jnp.inf + n,
        )

    def update_fn(updates, state, params=None, *, residual_fn, **extra):
        del updates, extra
        r, J, loss, ready = state.residuals, state.jacobian, state.loss, state.evaluated
        g = J.T @ r
        A = J.T @ J
        d = jnp.diagonal(A)
        d = jnp.maximum(d, 1e-12 * jnp.maximum(jnp.max(d, initial=0.0), 1e-300))
        lam = state.damping
        step = -jnp.linalg.solve(A + lam * jnp.diag(d), g)
        step = jnp.where(ready, step, 0.0)
        r_new, J_new = _value_and_jacobian(residual_fn, params + step)
        loss_new = r_new @ r_new
        predicted = -(2.0 * g @ step + step @ (A @ step))
        gain = (loss - loss_new) / jnp.where(predicted > 0, predicted, jnp.inf)
        ok = jnp.isfinite(loss_new) & (loss_new < loss) & (gain > 1e-4) & jnp.all(jnp.isfinite(step))
        lam_new = jnp.where(ok, lam * jnp.maximum(1.0 / 3.0, 1.0 - (2.0 * gain - 1.0) ** 3), lam * 4.0)
        lam_new = jnp.where(ready, jnp.clip(lam_new, 1e-12, 2 * max_damping), lam)
        take = ok | ~ready  # the first update takes the evaluation at params itself
        inf = jnp.inf + jnp.zeros(())
        new_state = LevenbergMarquardtState(
            damping=lam_new,
            residuals=jnp.where(take, r_new, r) if r.shape == r_new.shape else r_new,
            jacobian=jnp.where(take, J_new, J) if J.shape == J_new.shape else J_new,
            loss=jnp.where(take, loss_new, loss),
            evaluated=jnp.asarray(True),
            accepted=ok & ready,
            gradient_norm=jnp.where(ready, jnp.max(jnp.abs(2.0 * g), initial=0.0), inf),
            proposed=jnp.where(ready, jnp.max(jnp.abs(step), initial=0.0), inf),
            predicted=jnp.where(ready, predicted / jnp.maximum(loss, 1e-300), inf),
        )
        return jnp.where(ok & ready, step, jnp.zeros_like(step)), new_state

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
        acceptable_loss: once a start has converged at or below this loss, the starts still
            running above 10 x this loss are abandoned (reason 7; the global search's
            acceptance threshold; inf: never); finite, creeping starts above the best loss are
            abandoned too (reason 8, `ABANDON_PACE`).
    """

    optimizer: str = "levenberg-marquardt"
    tolerance: float = 1e-10
    max_iterations: int = 200
    quiet: bool = False
    acceptable_loss: float = math.inf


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


class Progress:
    """The fit's progress on stderr: one updating line (a tqdm bar) when stderr is a
    terminal, otherwise a plain line at most every `interval_s` seconds (logs, CI).

    `identify` opens a stage with `start` and closes it with `close`; the compiled loop
    reports every iteration through `update` (a `jax.debug.callback`)."""

    interval_s = 5.0

    def __init__(self):
        self.bar = None
        self.last = -math.inf
        self.stage = "fit"

    def start(self, stage: str, total: int):
        self.close()
        self.stage = stage
        self.last = -math.inf
        if sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(
                total=total,
                desc=f"identify: {stage}",
                file=sys.stderr,
                leave=False,
                dynamic_ncols=True,
                bar_format="{desc} {n_fmt} it [{elapsed}] {postfix}",
            )

    def note(self, message: str):
        """A stage's one-off line (screening, refits)."""
        if self.bar is not None:
            self.bar.set_description_str(f"identify: {message}")
        else:
            sys.stderr.write(f"identify: {message}\n")
            sys.stderr.flush()

    def update(self, it, loss, worst, running, total):
        msg = (
            f"loss {float(loss):.6e}  worst |residual| {float(worst):.4g} sigma  "
            f"({int(running)}/{int(total)} starts running)"
        )
        if self.bar is not None:
            self.bar.n = int(it)
            self.bar.set_postfix_str(msg, refresh=False)
            self.bar.refresh()
            return
        now = time.monotonic()
        if now - self.last >= self.interval_s or int(running) == 0:
            self.last = now
            sys.stderr.write(f"identify: {self.stage} iteration {int(it):4d}  {msg}\n")
            sys.stderr.flush()

    def close(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None


#: the progress reporter of the fit loop
PROGRESS = Progress()


def _progress(it, loss, worst, running, total):
    PROGRESS.update(it, loss, worst, running, total)


def _loss_fn(residual_fn):
    def loss(u):
        r = residual_fn(u)
        return r @ r

    return loss


@compile_bound_jit(static_argnames=("residual_fn", "n_data", "options"))
def fit(
    residual_fn: Callable,
    u0: jax.Array,
    data: Any,
    n_data: int,
    *,
    options: FitOptions = FitOptions(),
    reference_loss: ArrayLike = math.inf,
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
        reference_loss: the best loss found before (earlier rounds of a global search; traced,
            no recompilation): starts far above it that creep are abandoned (reason 8,
            `ABANDON_PACE`), as are those far above the best start of this batch.

    Returns:
        A `FitResult` with a leading axis B.
    """
    B, _P = u0.shape
    tol = options.tolerance
    lm = options.optimizer == "levenberg-marquardt"
    opt = levenberg_marquardt() if lm else optax.lbfgs()

    def one_init(u, dat):
        state = opt.init(u)
        if lm:
            # the residuals' size without compiling them: the first loop iteration evaluates
            # them with their Jacobian (`levenberg_marquardt`), the only place they are traced
            R = jax.eval_shape(residual_fn, u, dat).shape[0]
            state = state._replace(residuals=jnp.zeros(R), jacobian=jnp.zeros((R, u.shape[0])))
            return state, state.residuals
        r = residual_fn(u, dat)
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
    # Levenberg-Marquardt: iteration -1 evaluates the starts (loss inf until then)
    loss0 = jnp.full(B, jnp.inf) if lm else jnp.sum(r0**2, axis=1)
    history = jnp.full((options.max_iterations + 1, B), jnp.nan).at[0].set(loss0)
    carry0 = (
        -1 if lm else 0,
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
        first = it < 0  # Levenberg-Marquardt's evaluation of the starts: no step, no stop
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
        if math.isfinite(options.acceptable_loss):
            # a global search: creeping starts above the best loss found (and above the
            # acceptable loss) give up
            current = jnp.where(running, loss_new, loss)
            best_loss = jnp.minimum(reference_loss, jnp.min(jnp.where(jnp.isfinite(current), current, jnp.inf)))
            pace = (hist[jnp.maximum(it + 1 - ABANDON_WINDOW, 0)] - loss_new) / ABANDON_WINDOW
            creeping = (
                (it + 1 >= ABANDON_AFTER)
                & (new_reason == 0)
                & (loss_new > best_loss * (1.0 + 1e-9))
                & (loss_new > options.acceptable_loss)
                & (loss_new - best_loss > ABANDON_PACE * pace)
            )
            new_reason = jnp.where(creeping, 8, new_reason)
        if math.isfinite(options.acceptable_loss):
            ok_before = (reason > 0) & (reason < 5) & (loss <= options.acceptable_loss)
            ok_now = running & (new_reason > 0) & (new_reason < 5) & (loss_new <= options.acceptable_loss)
            good = jnp.any(ok_before | ok_now)
            new_reason = jnp.where(
                good & (new_reason == 0) & (loss_new > 10.0 * options.acceptable_loss), 7, new_reason
            )
        if lm:
            new_reason = jnp.where(first & jnp.isfinite(loss_new), 0, new_reason)
        keep = lambda new, old: jnp.where(running.reshape(running.shape + (1,) * (new.ndim - 1)), new, old)
        u = keep(u_new, u)
        r = keep(r_new, r)
        st = jax.tree_util.tree_map(keep, st_new, st)
        loss = jnp.where(running, loss_new, loss)
        reason = jnp.where(running, new_reason, reason)
        iters = iters + (running & ~first).astype(jnp.int32)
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
    "ABANDONED_REASONS",
    "ABANDON_AFTER",
    "ABANDON_PACE",
    "ABANDON_WINDOW",
    "CONVERGED_REASONS",
    "OPTIMIZERS",
    "PROGRESS",
    "REASONS",
    "FitOptions",
    "FitResult",
    "LevenbergMarquardtState",
    "Progress",
    "fit",
    "levenberg_marquardt",
    "starting_points",
]
