"""Stability: logarithmic decrements and the onset speed of instability.

The log decrement of a mode with eigenvalue lambda = -zeta w_n + i w_d is

    delta = 2 pi zeta / sqrt(1 - zeta^2) = -2 pi Re(lambda) / Im(lambda),

(ROSS's definition); a mode is unstable where delta < 0. Cross-coupled bearing stiffness
(kxy = -kyx) feeds energy into one whirl direction and can drive delta through zero as the
speed changes.

Onset (`stability_onset`): g(Omega), the smallest log decrement of the `count` lowest modes, on
the user's speed grid (one vmapped call); the first grid interval where g goes from > 0 to
<= 0 brackets the onset, bisection narrows it to rounding (model values' gradients stopped),
and one last Newton step Omega* = Omega0 - g_j(Omega0) / g_j'(Omega0) on the log decrement of
the crossing mode j, with the model values traced, gives the implicit-function derivative
dOmega*/dp = -(d g_j / dp) / g_j' (the term with g_j(Omega0) = 0 vanishes; g_j' comes from a
jvp in Omega with the gradient stopped).
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import AnalysisError
from .._pytree import pytree_dataclass
from ..eigen import prepare, solve
from ..model import Rotor
from ._common import ArrayLike, check_count, check_speeds, rad_s_to_rpm, rpm_to_rad_s

#: what a Campbell diagram's branches can be coloured by (`rotorjax.plots.plot_campbell`)
CAMPBELL_COLORS = ("whirl", "log_dec")
#: bisection steps in the bracketing grid interval (each halves it: 60 reach rounding)
BISECTION_STEPS = 60


def log_decrement(damping_ratio: ArrayLike) -> jax.Array:
    """Logarithmic decrement 2 pi zeta / sqrt(1 - zeta^2) of damping ratios zeta (ROSS's definition)."""
    z = jnp.asarray(damping_ratio)
    return 2 * jnp.pi * z / jnp.sqrt(1 - z**2)


def _eigen_log_dec(lam):
    """Log decrement -2 pi Re(lambda) / |Im(lambda)| (equal to `log_decrement` of the damping
    ratio); an overdamped (real) eigenvalue gives +inf when it decays, -inf when it grows,
    whatever the sign of its zero imaginary part."""
    return -2 * jnp.pi * jnp.real(lam) / jnp.abs(jnp.imag(lam))


@pytree_dataclass
class Onset:
    """The onset speed of instability and the log decrements it was found from.

    Fields:
        rpm: onset speed (rpm): the lowest speed of the grid's range where a log decrement of
            the `count` lowest modes crosses zero from above; NaN when none does.
        frequency_hz: damped natural frequency of the crossing mode at the onset (Hz).
        whirl: +1 forward, -1 backward, 0 planar (the crossing mode at the onset).
        mode: 0-based index of the crossing mode among the lowest modes at the onset (-1 when none).
        found: whether an onset was found.
        unstable_at_start: a log decrement is already <= 0 at the first grid speed.
        grid_rpm: the search grid (rpm), shape (S,).
        grid_log_dec: log decrements of the `count` lowest modes at each grid speed, ordered
            by damped natural frequency, shape (S, count).
        grid_frequency_hz: their damped natural frequencies (Hz), shape (S, count).
    """

    rpm: jax.Array
    frequency_hz: jax.Array
    whirl: jax.Array
    mode: jax.Array
    found: jax.Array
    unstable_at_start: jax.Array
    grid_rpm: jax.Array
    grid_log_dec: jax.Array
    grid_frequency_hz: jax.Array


def _lowest(f, omega, count):
    sol = solve(f, omega)
    lam = sol.eigenvalue[:count]
    return _eigen_log_dec(lam), sol


@partial(jax.jit, static_argnames=("count",))
def _onset(rotor, rpm, count):
    f = prepare(rotor, "general")
    fixed = jax.lax.stop_gradient(f)
    omegas = rpm_to_rad_s(rpm)
    ld, sols = jax.vmap(lambda w: _lowest(fixed, w, count))(omegas)
    g = jnp.min(ld, axis=1)
    cross = (g[:-1] > 0) & (g[1:] <= 0)
    found = jnp.any(cross)
    k = jnp.argmax(cross)
    a, b = omegas[k], omegas[jnp.minimum(k + 1, omegas.shape[0] - 1)]
    gmin = lambda w: jnp.min(_lowest(fixed, w, count)[0])

    def bisect(_, ab):
        lo, hi = ab
        mid = 0.5 * (lo + hi)
        pos = gmin(mid) > 0
        return jnp.where(pos, mid, lo), jnp.where(pos, hi, mid)

    lo, hi = jax.lax.fori_loop(0, BISECTION_STEPS, bisect, (a, b))
    w0 = jax.lax.stop_gradient(0.5 * (lo + hi))
    j = jnp.argmin(_lowest(fixed, w0, count)[0])
    gj = lambda fac, w: _lowest(fac, w, count)[0][j]
    _, slope = jax.jvp(lambda w: gj(fixed, w), (w0,), (jnp.ones_like(w0),))
    slope = jax.lax.stop_gradient(slope)
    ok = found & (slope < 0)
    w_star = w0 - gj(f, w0) / jnp.where(ok, slope, -1.0)
    _, sol = _lowest(fixed, w0, count)
    nan = jnp.asarray(jnp.nan)
    return Onset(
        rpm=jnp.where(ok, rad_s_to_rpm(w_star), nan),
        frequency_hz=jnp.where(ok, sol.omega_d[j] / (2 * jnp.pi), nan),
        whirl=jnp.where(ok, sol.whirl[j], 0).astype(jnp.int32),
        mode=jnp.where(ok, j, -1).astype(jnp.int32),
        found=ok,
        unstable_at_start=g[0] <= 0,
        grid_rpm=rpm,
        grid_log_dec=ld,
        grid_frequency_hz=sols.omega_d[:, :count] / (2 * jnp.pi),
    )


def stability_onset(rotor: Rotor, rpm: ArrayLike, *, count: int = 6) -> Onset:
    """The lowest speed in the range of the grid `rpm` where a log decrement crosses zero.

    Found directly (grid bracket, bisection, one traced Newton step; see the module
    docstring), so the onset speed is a smooth function of the model values: jit, vmap and
    jax.grad/jacfwd work (with respect to any numeric model value).

    Arguments:
        rotor: the model; it needs damping or cross-coupled supports (structure "general"),
            otherwise every log decrement is zero.
        rpm: increasing speed grid (rpm), at least 2 speeds; the onset is searched between
            its first and last speed, and must be bracketed by one grid interval.
        count: number of lowest modes watched (static).

    Returns:
        An `Onset` (rpm NaN when no log decrement crosses zero in the range).
    """
    rpm = jnp.asarray(rpm, dtype=float)
    if rpm.ndim != 1 or rpm.shape[0] < 2:
        raise AnalysisError(f"rpm: expected a 1-D speed grid of at least 2 speeds, got shape {tuple(rpm.shape)}")
    check_speeds("rpm", rpm)
    if not isinstance(rpm, jax.core.Tracer) and not np.all(np.diff(np.asarray(rpm)) > 0):
        raise AnalysisError("rpm: the speed grid must be strictly increasing")
    if rotor.structure != "general":
        raise AnalysisError(
            f"model: its supports are {rotor.structure!r} (no damping, no cross-coupling): every log decrement "
            "is 0, so there is no onset of instability to find"
        )
    count = check_count(count, rotor.n_dof)
    return _onset(rotor, rpm, count)


@partial(jax.jit, static_argnames=("count",))
def _refine(rotor, rpm0, mode, count):
    f = prepare(rotor, "general")
    fixed = jax.lax.stop_gradient(f)
    w0 = jax.lax.stop_gradient(rpm_to_rad_s(rpm0))
    gj = lambda fac, w: _lowest(fac, w, count)[0][mode]
    _, slope = jax.jvp(lambda w: gj(fixed, w), (w0,), (jnp.ones_like(w0),))
    return rad_s_to_rpm(w0 - gj(f, w0) / jax.lax.stop_gradient(slope))


def refine_onset(rotor: Rotor, onset: Onset, *, count: int = 6) -> Onset:
    """The onset speed (rpm) as a differentiable function of `rotor`, from a found `onset`.

    One Newton step on the crossing mode's log decrement from `onset.rpm` (value equal to it
    to rounding; derivative the implicit-function one, as `stability_onset`'s), at the cost of
    one eigensolution: the cheap way to the onset's gradient with respect to many model values
    (`count` must be the one the onset was found with; the rotor a variant of its model).
    """
    if not bool(onset.found):
        raise AnalysisError("onset: no onset of instability was found, so there is none to refine")
    return _refine(rotor, onset.rpm, onset.mode, check_count(count, rotor.n_dof))


__all__ = ["BISECTION_STEPS", "CAMPBELL_COLORS", "Onset", "log_decrement", "refine_onset", "stability_onset"]
