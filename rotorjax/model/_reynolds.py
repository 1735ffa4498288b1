"""The finite journal bearing: the isothermal Reynolds equation on a (theta, z) grid.

Dimensionless (h = c hb, z = (L/2) zeta, p = 6 mu Omega (R/c)^2 pb, tau = Omega t):

    d/dtheta (hb^3 dpb/dtheta) + (D/L)^2 d/dzeta (hb^3 dpb/dzeta) = dhb/dtheta + 2 dhb/dtau,
    hb = 1 - X cos(theta) - Y sin(theta),  X = x / c,  X' = x' / (c Omega),

with pb = 0 at the bearing's ends (zeta = +-1) and periodic in theta (no feed groove), or with
pb = 0 over two axial grooves (`groove_nodes`: centred on theta = 0 and 180 degrees, 90 degrees
from the load along theta = 270 degrees).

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
Elrod), as the short bearing's pi film. With grooves, `film = ("swift-stieber", arc)` is the
Reynolds condition instead (`swift_stieber_pressure`: the complementarity problem of the discrete
equation, an active-set iteration, the derivatives with the cavitated set fixed).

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

from ._short_bearing import short_attitude, short_eccentricity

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


def groove_nodes(N, groove_arc):
    """The theta nodes (bool (N,)) in or at the edge of the two axial grooves of `groove_arc`
    degrees centred on theta = 0 and 180 degrees (90 degrees from the load, which is along
    theta = 270 degrees): the pressure is zero there (ambient supply). None without grooves."""
    if not groove_arc:
        return None
    deg = 360.0 * np.arange(N) / N
    off = np.minimum(np.abs((deg + 90.0) % 180.0 - 90.0), 180.0)  # distance to 0 or 180 degrees
    return off <= 0.5 * groove_arc + 1e-9


def _film(state, N):
    X, Y, Xd, Yd = state
    th = 2 * jnp.pi * jnp.arange(N) / N
    dth = 2 * jnp.pi / N
    h = lambda t: 1 - X * jnp.cos(t) - Y * jnp.sin(t)
    h3p, h3m = h(th + 0.5 * dth) ** 3, h(th - 0.5 * dth) ** 3
    rhs = X * jnp.sin(th) - Y * jnp.cos(th) + 2 * (-Xd * jnp.cos(th) - Yd * jnp.sin(th))
    # periodic conservative second difference in theta
    eye = np.eye(N)
    up, down = np.roll(eye, 1, axis=1) - eye, np.roll(eye, -1, axis=1) - eye  # p_{i+-1} - p_i
    A = (h3p[:, None] * up + h3m[:, None] * down) / dth**2
    return th, dth, h(th) ** 3, A, rhs


def film_force(state, ld, grid, film=("gumbel", 0.0)):
    """Dimensionless film force f (2,) at state = (X, Y, X', Y'), L/D `ld`, grid (N, M),
    film = (cavitation "gumbel" or "swift-stieber", groove arc in degrees or 0)."""
    cavitation, groove_arc = film
    if cavitation == "swift-stieber":
        return _swift_stieber_force(state, ld, grid, groove_arc)
    N, M = grid
    th, dth, h3, A, rhs = _film(state, N)
    fixed = groove_nodes(N, groove_arc)
    if fixed is not None:  # p = 0 on the groove nodes, in every axial mode
        A = jnp.where(fixed[:, None], np.eye(N), A)
        rhs = jnp.where(fixed, 0.0, rhs)
        h3 = jnp.where(fixed, 0.0, h3)
    lam, V, c, w = _axial(M)
    ops = A[None] - (1 / ld) ** 2 * jnp.asarray(lam)[:, None, None] * jnp.diag(h3)[None]
    pk = jnp.linalg.solve(ops, (jnp.asarray(c)[:, None] * rhs[None, :])[..., None])[..., 0]  # (M, N)
    p = jnp.asarray(V) @ pk  # (M axial nodes, N)
    pz = 2 * jnp.asarray(w) @ positive_part_weights(p)  # over zeta in [-1, 1]
    return -3 * dth * jnp.stack([jnp.sum(pz * jnp.cos(th)), jnp.sum(pz * jnp.sin(th))])


#: active-set iterations of the Swift-Stieber film (from the Gumbel film's cavitated set)
ACTIVE_SET_STEPS = 16


def _axial_operator(M):
    """The second difference in zeta on nodes 0..M-1 (symmetry at 0, pb = 0 at node M)."""
    dz = 1.0 / M
    D = (np.diag(np.ones(M - 1), 1) + np.diag(np.ones(M - 1), -1) - 2 * np.eye(M)) / dz**2
    D[0, 1] = 2 / dz**2
    return D


def _pads(N, groove_arc):
    """The theta nodes of each pad between the grooves, (P, n) int (equal pads), or None."""
    fixed = groove_nodes(N, groove_arc)
    if fixed is None:
        return None
    start = int(np.flatnonzero(fixed)[0])
    order = (start + np.arange(N)) % N  # from a groove node
    runs, run = [], []
    for i in order:
        if fixed[i]:
            if run:
                runs.append(run)
            run = []
        else:
            run.append(i)
    if run:
        runs.append(run)
    return np.array(runs)


def _block_tridiagonal_solve(D, lo, up, r):
    """x with D_k x_k + diag(lo_k) x_{k-1} + diag(up_k) x_{k+1} = r_k, k = 0..n-1 (D (n, M, M),
    lo, up, r (n, M)): block Thomas elimination (the pad's rows are diagonally dominant)."""

    def fwd(carry, blk):
        Dinv_prev, y_prev, up_prev = carry
        Dk, lk, rk, uk = blk
        Dt = Dk - lk[:, None] * Dinv_prev * up_prev[None, :]
        yt = rk - lk * (Dinv_prev @ y_prev)
        Dinv = jnp.linalg.inv(Dt)
        return (Dinv, yt, uk), (Dinv, yt)

    M = r.shape[-1]
    init = (jnp.zeros((M, M)), jnp.zeros(M), jnp.zeros(M))
    _, (Dinv, y) = jax.lax.scan(fwd, init, (D, lo, r, up))

    def bwd(x_next, blk):
        Dinv_k, yk, uk = blk
        x = Dinv_k @ (yk - uk * x_next)
        return x, x

    _, x = jax.lax.scan(bwd, jnp.zeros(M), (Dinv, y, up), reverse=True)
    return x


def swift_stieber_pressure(state, ld, grid, groove_arc):
    """pb (N, M): the Swift-Stieber (Reynolds) film, the linear complementarity problem of the
    discrete Reynolds equation L p = G (Christopherson's): p >= 0, r = G - L p >= 0, p r = 0, and
    p = 0 on the groove nodes; each pad between the grooves solved on its own (block
    tridiagonal in theta). Solved by the primal-dual active set method (a node is cavitated
    where r > diag(-L) p), at most ACTIVE_SET_STEPS steps from the Gumbel film's cavitated
    nodes, on values that carry no derivative; then p is the solution of the linear system with
    that cavitated set fixed, differentiable in the state. In the limit the pressure is C^1
    across the free boundary (p = dp/dn = 0), so moving the boundary changes the force at second
    order only: the derivative with the set fixed is the film force's (implicit differentiation
    on the active set); on a grid it is that of the discrete solution wherever the set does not
    change, first order in the theta spacing (the boundary sits on nodes)."""
    N, M = grid
    th, dth, h3, _, rhs = _film(state, N)
    pads = _pads(N, groove_arc)
    if pads is None:
        raise ValueError("the Swift-Stieber film needs axial grooves (pads)")
    dz = _axial_operator(M)
    X, Y = state[0], state[1]
    h = lambda t: 1 - X * jnp.cos(t) - Y * jnp.sin(t)
    tp = th[pads]  # (P, n)
    hp, hm = h(tp + 0.5 * dth) ** 3 / dth**2, h(tp - 0.5 * dth) ** 3 / dth**2
    D = -(hp + hm)[..., None, None] * np.eye(M) + (1 / ld) ** 2 * h3[pads][..., None, None] * dz  # (P, n, M, M)
    lo = jnp.broadcast_to(hm[..., None], (*pads.shape, M)).at[:, 0].set(0.0)  # the groove's p = 0
    up = jnp.broadcast_to(hp[..., None], (*pads.shape, M)).at[:, -1].set(0.0)
    G = jnp.broadcast_to(rhs[pads][..., None], (*pads.shape, M))
    eye = np.eye(M)

    def solve(D, lo, up, G, cav):
        Dm = jnp.where(cav[..., None], eye, D)
        return jax.vmap(_block_tridiagonal_solve)(
            Dm, jnp.where(cav, 0.0, lo), jnp.where(cav, 0.0, up), jnp.where(cav, 0.0, G)
        )

    def apply(D, lo, up, p):  # L p on the pad
        prev = jnp.pad(p[:, :-1], ((0, 0), (1, 0), (0, 0)))
        nxt = jnp.pad(p[:, 1:], ((0, 0), (0, 1), (0, 0)))
        return (D @ p[..., None])[..., 0] + lo * prev + up * nxt

    Ds, ls, us, Gs = (jax.lax.stop_gradient(x) for x in (D, lo, up, G))
    dg = -jnp.diagonal(Ds, axis1=-2, axis2=-1)

    def body(c):
        k, cav, _ = c
        p = solve(Ds, ls, us, Gs, cav)
        new = (Gs - apply(Ds, ls, us, p)) > dg * p
        return k + 1, new, jnp.any(new != cav)

    # the first step from no cavitated node gives the Gumbel film's (p < 0)
    init = (0, jnp.zeros(G.shape, bool), True)
    _, cav, _ = jax.lax.while_loop(lambda c: (c[0] < ACTIVE_SET_STEPS) & c[2], body, init)
    p = solve(D, lo, up, G, cav)
    return jnp.zeros((N, M)).at[pads.ravel()].set(p.reshape(-1, M))


def _swift_stieber_force(state, ld, grid, groove_arc):
    N, M = grid
    p = swift_stieber_pressure(state, ld, grid, groove_arc)
    w = _axial(M)[3]
    th = 2 * jnp.pi * jnp.arange(N) / N
    pz = 2 * p @ jnp.asarray(w)
    return -3 * (2 * jnp.pi / N) * jnp.stack([jnp.sum(pz * jnp.cos(th)), jnp.sum(pz * jnp.sin(th))])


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


def _equilibrium_one(w, ld, grid, film):
    """(X, Y) of the journal centre at the dimensionless load w (scalar)."""
    eps0 = short_eccentricity(jnp.log(w) - 2 * jnp.log(ld))  # 1 / Ss = w / (L/D)^2
    phi0 = short_attitude(eps0)
    guess = jax.lax.stop_gradient(jnp.stack([eps0 * jnp.sin(phi0), -eps0 * jnp.cos(phi0)]))

    def g(q):
        return film_force(jnp.concatenate([q, jnp.zeros(2)]), ld, grid, film) - jnp.stack([0.0, w])

    def solve(fun, q0):
        def step(c):
            k, q, _ = c
            J, f = jax.jacfwd(lambda x: (fun(x), fun(x)), has_aux=True)(q)
            dq = jnp.linalg.solve(J, -f)
            new = q + dq
            r = jnp.linalg.norm(new)
            new = jnp.where(r < 0.995, new, q + dq * (0.5 * (0.995 - jnp.linalg.norm(q)) / jnp.linalg.norm(dq)))
            return k + 1, new, jnp.linalg.norm(dq) > 1e-13

        return jax.lax.while_loop(lambda c: (c[0] < NEWTON_STEPS) & c[2], step, (0, q0, True))[1]

    def tangent_solve(fun, y):
        return jnp.linalg.solve(jax.jacfwd(fun)(jnp.zeros_like(y)), y)

    return jax.lax.custom_root(g, guess, solve, tangent_solve)


def _one(w, ld, grid, film):
    q = _equilibrium_one(w, ld, grid, film)
    J = jax.jacfwd(lambda s: film_force(s, ld, grid, film))(jnp.concatenate([q, jnp.zeros(2)]))
    return q, -J[:, :2] / w, -J[:, 2:] / w


@functools.partial(jax.jit, static_argnums=(2, 3))
def _batched(w, ld, grid, film=("gumbel", 0.0)):
    w = jnp.asarray(w, dtype=float)
    ld = jnp.asarray(ld, dtype=float)
    q, a, b = jax.vmap(lambda x: _one(x, ld, grid, film))(w.reshape(-1))
    return q.reshape((*w.shape, 2)), a.reshape((*w.shape, 2, 2)), b.reshape((*w.shape, 2, 2))


def finite_equilibrium(w, ld, grid, film=("gumbel", 0.0)):
    """(eccentricity ratio, attitude angle from the load toward the spin, rad) at the
    dimensionless loads w (any shape)."""
    q, _, _ = _batched(w, ld, grid, film)
    eps = jnp.linalg.norm(q, axis=-1)
    return eps, jnp.arctan2(q[..., 0], -q[..., 1])


def finite_dimensionless(w, ld, grid, film=("gumbel", 0.0)):
    """The dimensionless (a, b) of the finite bearing, as `short_dimensionless` gives them:
    tuples (uu, uv, vu, vv) of arrays of w's shape."""
    _, a, b = _batched(w, ld, grid, film)
    return (a[..., 0, 0], a[..., 0, 1], a[..., 1, 0], a[..., 1, 1]), (
        b[..., 0, 0],
        b[..., 0, 1],
        b[..., 1, 0],
        b[..., 1, 1],
    )


__all__ = [
    "ACTIVE_SET_STEPS",
    "NEWTON_STEPS",
    "film_force",
    "finite_dimensionless",
    "finite_equilibrium",
    "groove_nodes",
    "swift_stieber_pressure",
]
