"""The finite journal bearing: the isothermal Reynolds equation on a (theta, z) grid.

Dimensionless (h = c hb, z = (L/2) zeta, p = 6 mu Omega (R/c)^2 pb, tau = Omega t):

    d/dtheta (hb^3 dpb/dtheta) + (D/L)^2 d/dzeta (hb^3 dpb/dzeta) = dhb/dtheta + 2 dhb/dtau,
    hb = 1 - X cos(theta) - Y sin(theta),  X = x / c,  X' = x' / (c Omega),

with pb = 0 at the bearing's ends (zeta = +-1) and periodic in theta (no feed groove).

Discretisation: second-order conservative differences on N equally spaced theta points (hb^3 at
the half points) and M + 1 axial nodes over the half length zeta in [0, 1] (symmetry at zeta = 0,
pb = 0 at zeta = 1). The film is axially uniform (aligned journal), so the axial difference
operator's exact eigenvectors cos((k + 1/2) pi j / M) split the problem into M periodic systems in
theta, solved densely (batched): the exact solution of the discrete problem.

Cavitation: Gumbel / half-Sommerfeld. The full-Sommerfeld pressure is solved and only its
positive part integrated (Simpson's rule in zeta; in theta the exact integral of the positive
part of the pressure's linear interpolant, the zero crossing located within its cell:
`positive_part_weights`), so the force is continuously differentiable in the state and it and
its derivatives converge at second order in the theta spacing. Not mass-conserving (no JFO /
Elrod), as the short bearing's pi film.

The film force F = (mu Omega R^3 L / c^2) f(X, Y, X', Y'), f = -3 int int pb (cos, sin)
dtheta dzeta. The equilibrium solves f(X, Y, 0, 0) = (0, w) (load along -v, the textbook's
frame of `_journal`; w = W c^2 / (mu Omega R^3 L)) by Newton's method from the short bearing's
equilibrium inside `jax.lax.custom_root` (derivatives by the implicit function theorem), and
K = -(W / c) J_q / w, C = -(W / (c Omega)) J_v / w with J = jax.jacfwd(f) at the equilibrium.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

#: Newton steps of the finite bearing's equilibrium (from the short bearing's, damped)
NEWTON_STEPS = 30


def _axial(M):
    """(eigenvalues lambda_k of -d^2/dzeta^2, the nodal values V (M, M) of the eigenvectors, the
    expansion c of the constant 1, the Simpson weights over zeta in [0, 1] at nodes 0..M-1)."""
    dz = 1.0 / M
    k = np.arange(M) + 0.5
    lam = (2 - 2 * np.cos(k * np.pi / M)) / dz**2
    j = np.arange(M)
    V = np.cos(np.pi * np.outer(j, k) / M)  # V[j, k]
    c = np.linalg.solve(V, np.ones(M))
    if M % 2 == 0:
        w = np.ones(M + 1)
        w[1:-1:2], w[2:-1:2] = 4.0, 2.0
        w *= dz / 3
    else:  # the trapezoid rule
        w = np.full(M + 1, dz)
        w[0] = w[-1] = dz / 2
    return lam, V, c, w[:M]


def film_force(state, ld, grid):
    """Dimensionless film force f (2,) at state = (X, Y, X', Y'), L/D `ld`, grid (N, M)."""
    N, M = grid
    X, Y, Xd, Yd = state
    th = 2 * jnp.pi * jnp.arange(N) / N
    dth = 2 * jnp.pi / N
    h = lambda t: 1 - X * jnp.cos(t) - Y * jnp.sin(t)
    h3p, h3m = h(th + 0.5 * dth) ** 3, h(th - 0.5 * dth) ** 3
    h3 = h(th) ** 3
    rhs = X * jnp.sin(th) - Y * jnp.cos(th) + 2 * (-Xd * jnp.cos(th) - Yd * jnp.sin(th))
    # periodic conservative second difference in theta
    eye = np.eye(N)
    up, down = np.roll(eye, 1, axis=1) - eye, np.roll(eye, -1, axis=1) - eye  # p_{i+-1} - p_i
    A = (h3p[:, None] * up + h3m[:, None] * down) / dth**2
    lam, V, c, w = _axial(M)
    ops = A[None] - (1 / ld) ** 2 * jnp.asarray(lam)[:, None, None] * jnp.diag(h3)[None]
    pk = jnp.linalg.solve(ops, (jnp.asarray(c)[:, None] * rhs[None, :])[..., None])[..., 0]  # (M, N)
    p = jnp.asarray(V) @ pk  # (M axial nodes, N)
    pz = 2 * jnp.asarray(w) @ positive_part_weights(p)  # over zeta in [-1, 1]
    return -3 * dth * jnp.stack([jnp.sum(pz * jnp.cos(th)), jnp.sum(pz * jnp.sin(th))])


def _safe_ratio(num, den):
    ok = den > 0
    return jnp.where(ok, num / jnp.where(ok, den, 1.0), 0.0)


def positive_part_weights(p):
    """Nodal values q (..., N) with sum(q w) dtheta the integral over theta of the positive part
    of the periodic p (..., N) times a weight w, the cavitation boundary located within its cell.

    Each cell (p0, p1) gives the exact integral of the positive part of the linear interpolant of
    p times the linear interpolant of w: with s0 = p0+ / (p0+ + p1-) and s1 = p1+ / (p1+ + p0-)
    (x+ = max(x, 0), x- = max(-x, 0); 1 where p > 0 at both ends, the positive fraction of the
    cell at a crossing), w0 gets p0+ (s0/2 - s0^2/6) + p1+ s1^2/6 and w1 the mirror image. The
    integral is a continuously differentiable function of p (its derivative is the integral of
    the derivative over the positive part) and second order in dtheta with the force's
    derivatives; clipping the nodal values, jnp.maximum(p, 0), makes the derivatives first
    order (the boundary jumps from node to node)."""
    q, n = jnp.maximum(p, 0.0), jnp.maximum(-p, 0.0)
    q1, n1 = jnp.roll(q, -1, axis=-1), jnp.roll(n, -1, axis=-1)  # at node i + 1
    s0, s1 = _safe_ratio(q, q + n1), _safe_ratio(q1, q1 + n)  # cell (i, i + 1)
    left = q * (s0 / 2 - s0 * s0 / 6) + q1 * s1 * s1 / 6  # the cell's weight on w_i
    right = q * s0 * s0 / 6 + q1 * (s1 / 2 - s1 * s1 / 6)  # on w_{i + 1}
    return left + jnp.roll(right, 1, axis=-1)


def _equilibrium_one(w, ld, grid):
    """(X, Y) of the journal centre at the dimensionless load w (scalar)."""
    from ._journal import short_attitude, short_eccentricity

    eps0 = short_eccentricity(jnp.log(w) - 2 * jnp.log(ld))  # 1 / Ss = w / (L/D)^2
    phi0 = short_attitude(eps0)
    guess = jax.lax.stop_gradient(jnp.stack([eps0 * jnp.sin(phi0), -eps0 * jnp.cos(phi0)]))

    def g(q):
        return film_force(jnp.concatenate([q, jnp.zeros(2)]), ld, grid) - jnp.stack([0.0, w])

    def solve(fun, q0):
        def step(_, q):
            J = jax.jacfwd(fun)(q)
            dq = jnp.linalg.solve(J, -fun(q))
            new = q + dq
            r = jnp.linalg.norm(new)
            return jnp.where(r < 0.995, new, q + dq * (0.5 * (0.995 - jnp.linalg.norm(q)) / jnp.linalg.norm(dq)))

        return jax.lax.fori_loop(0, NEWTON_STEPS, step, q0)

    def tangent_solve(fun, y):
        return jnp.linalg.solve(jax.jacfwd(fun)(jnp.zeros_like(y)), y)

    return jax.lax.custom_root(g, guess, solve, tangent_solve)


def _one(w, ld, grid):
    q = _equilibrium_one(w, ld, grid)
    J = jax.jacfwd(lambda s: film_force(s, ld, grid))(jnp.concatenate([q, jnp.zeros(2)]))
    return q, -J[:, :2] / w, -J[:, 2:] / w


@functools.partial(jax.jit, static_argnums=2)
def _batched(w, ld, grid):
    w = jnp.asarray(w, dtype=float)
    ld = jnp.asarray(ld, dtype=float)
    q, a, b = jax.vmap(lambda x: _one(x, ld, grid))(w.reshape(-1))
    return q.reshape((*w.shape, 2)), a.reshape((*w.shape, 2, 2)), b.reshape((*w.shape, 2, 2))


def finite_equilibrium(w, ld, grid):
    """(eccentricity ratio, attitude angle from the load toward the spin, rad) at the
    dimensionless loads w (any shape)."""
    q, _, _ = _batched(w, ld, grid)
    eps = jnp.linalg.norm(q, axis=-1)
    return eps, jnp.arctan2(q[..., 0], -q[..., 1])


def finite_dimensionless(w, ld, grid):
    """The dimensionless (a, b) of the finite bearing, as `short_dimensionless` gives them:
    tuples (uu, uv, vu, vv) of arrays of w's shape."""
    _, a, b = _batched(w, ld, grid)
    return (a[..., 0, 0], a[..., 0, 1], a[..., 1, 0], a[..., 1, 1]), (
        b[..., 0, 0],
        b[..., 0, 1],
        b[..., 1, 0],
        b[..., 1, 1],
    )


__all__ = ["NEWTON_STEPS", "film_force", "finite_dimensionless", "finite_equilibrium"]
