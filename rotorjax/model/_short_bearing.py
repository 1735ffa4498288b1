"""The short (Ocvirk) journal bearing in closed form: Friswell, Penny, Garvey & Lees, *Dynamics
of Rotating Machines* (2010), section 5.5.2 (eqs. 5.77-5.81), Gumbel / half-Sommerfeld film.

Shared by the journal bearing element (`rotorjax.model._journal`, its `model = "short"`) and the
finite Reynolds-equation model (`rotorjax.model._reynolds`, whose Newton iteration starts from the
short bearing's equilibrium), so neither imports the other for it.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

_BISECTION_STEPS = 64


def _log_load(eps):
    """log of the dimensionless load 1 / Ss = eps sqrt(pi^2 (1 - eps^2) + 16 eps^2) / (1 - eps^2)^2
    (Friswell eq. 5.77-5.78 before squaring), increasing in eps on (0, 1)."""
    e2 = eps * eps
    return jnp.log(eps) + 0.5 * jnp.log(jnp.pi**2 * (1 - e2) + 16 * e2) - 2 * jnp.log1p(-e2)


def _dlog_load(eps):
    e2 = eps * eps
    return 1 / eps + (16 - jnp.pi**2) * eps / (jnp.pi**2 * (1 - e2) + 16 * e2) + 4 * eps / (1 - e2)


@jax.custom_jvp
def short_eccentricity(log_q):
    """Eccentricity ratio of the short bearing at the log dimensionless load log(1 / Ss), any
    shape: bisection on (0, 1) to the last bit, one Newton polish; derivative by the implicit
    function theorem (d eps / d log q = 1 / (d log q / d eps))."""
    log_q = jax.lax.stop_gradient(log_q)

    def step(_, ab):
        lo, hi = ab
        mid = 0.5 * (lo + hi)
        up = _log_load(mid) < log_q
        return jnp.where(up, mid, lo), jnp.where(up, hi, mid)

    lo, hi = jax.lax.fori_loop(0, _BISECTION_STEPS, step, (jnp.zeros_like(log_q), jnp.ones_like(log_q)))
    eps = 0.5 * (lo + hi)
    newton = eps - (_log_load(eps) - log_q) / _dlog_load(eps)
    return jnp.where((newton > lo) & (newton < hi), newton, eps)


@short_eccentricity.defjvp
def _short_eccentricity_jvp(primals, tangents):
    (log_q,), (dq,) = primals, tangents
    eps = short_eccentricity(log_q)
    return eps, dq / _dlog_load(eps)


def short_attitude(eps):
    """Attitude angle (rad) of the short bearing, tan phi = pi sqrt(1 - eps^2) / (4 eps)
    (Friswell eq. 5.79)."""
    return jnp.arctan2(jnp.pi * jnp.sqrt(1 - eps * eps), 4 * eps)


def short_dimensionless(eps):
    """Dimensionless short-bearing coefficients in the textbook frame (load along -v, spin from
    u toward v), Friswell eq. 5.80-5.81: (a_uu, a_uv, a_vu, a_vv), (b_uu, b_uv, b_vu, b_vv),
    with K = (W / c) a and C = (W / (c Omega)) b."""
    pi2, e2 = jnp.pi**2, eps * eps
    s = jnp.sqrt(1 - e2)
    h0 = 1 / (pi2 * (1 - e2) + 16 * e2) ** 1.5
    auu = h0 * 4 * (pi2 * (2 - e2) + 16 * e2)
    auv = h0 * jnp.pi * (pi2 * (1 - e2) ** 2 - 16 * e2 * e2) / (eps * s)
    avu = -h0 * jnp.pi * (pi2 * (1 - e2) * (1 + 2 * e2) + 32 * e2 * (1 + e2)) / (eps * s)
    avv = h0 * 4 * (pi2 * (1 + 2 * e2) + 32 * e2 * (1 + e2) / (1 - e2))
    buu = h0 * 2 * jnp.pi * s * (pi2 * (1 + 2 * e2) - 16 * e2) / eps
    buv = -h0 * 8 * (pi2 * (1 + 2 * e2) - 16 * e2)
    bvv = h0 * 2 * jnp.pi * (pi2 * (1 - e2) ** 2 + 48 * e2) / (eps * s)
    return (auu, auv, avu, avv), (buu, buv, buv, bvv)


def modified_sommerfeld(diameter, length, clearance, viscosity, load, omega):
    """Ss = D Omega mu L^3 / (8 W c^2) (Friswell eq. 5.77), omega in rad/s."""
    return diameter * omega * viscosity * length**3 / (8 * load * clearance**2)


__all__ = ["modified_sommerfeld", "short_attitude", "short_dimensionless", "short_eccentricity"]
