"""Eigen-solvers of the gyroscopic system, fastest first (the formulations: docs/formulation.md).

* ``isotropic``: kxx = kyy, no cross-coupling, no damping. In complex coordinates
  r = (ux + i uy, ry - i rx) one plane suffices: (Kp - w^2 Mp + w Omega Gp) R = 0. With
  S = w R this is the real symmetric pencil

      [[0, Kp], [Kp, Omega Gp]] y = w diag(Kp, Mp) y,

  whose N eigenvalues w are signed whirl frequencies: w > 0 forward, w < 0 backward.
* ``hermitian``: no damping, symmetric K. With y = [q; q'], (-i A) y = w B y for
  A = [[0, K], [-K, -Omega G]] (skew) and B = diag(K, M): a Hermitian pencil, eigenvalues +-w.
* ``general``: damping or cross-coupling: the state matrix [[0, I], [-M^-1 K, -M^-1 (C + Omega G)]].

Pencils are reduced to standard form with Cholesky factors L_K, L_M of K and M, once per model
(`prepare`); every speed then costs one dense eigendecomposition.

Derivatives (`eigh_values_vectors`, `eig_values_vectors`): eigenvalues by first-order
perturbation theory (dw = v^H dA v), which stays finite for the degenerate pairs of an isotropic
rotor at rest; eigenvectors by the same theory, dv_j = sum_i v_i (v_i^H dA v_j) / (w_j - w_i)
over the eigenvalues w_i outside v_j's degenerate cluster (|w_j - w_i| <= `DEGENERATE` x max |w|;
inside a cluster only its subspace is defined, and the tangent keeps the basis of the cluster
fixed). Eigenvectors feed values through the reduced bases of `rotorjax.reduction` (rest modes,
their M- and K-orthonormalisation): with these tangents a reduced result's derivative is the
exact derivative of the reduced value, so it agrees with a finite difference of the same call.
Mode shapes are differentiable the same way; whirl labels and tracking are discrete.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl

from ._errors import AnalysisError
from ._pytree import pytree_dataclass, static
from .assembly import assemble, isotropic_plane_system
from .model import STRUCTURES, Rotor

SOLVERS = STRUCTURES
_ORDER = {s: i for i, s in enumerate(STRUCTURES)}


# ---------------------------------------------------------------------------------------
# eigendecompositions with safe derivatives
#: eigenvalues closer than this fraction of the largest |eigenvalue| form a degenerate cluster
#: (their eigenvectors are not differentiable one by one; the tangent couples no two of them)
DEGENERATE = 1e-10


def _coupling(w):
    """F_ij = 1 / (w_j - w_i) for eigenvalues of different clusters, 0 within one (and i = j)."""
    gap = w[None, :] - w[:, None]
    scale = jnp.max(jnp.abs(w))
    apart = jnp.abs(gap) > DEGENERATE * jnp.where(scale > 0, scale, 1.0)
    return jnp.where(apart, 1.0 / jnp.where(apart, gap, 1.0), 0.0)


@jax.custom_jvp
def eigh_values_vectors(A):
    """`jnp.linalg.eigh` with first-order perturbation derivatives: dw = diag(V^H dA V),
    dV = V (F o V^H dA V) with F from `_coupling` (degenerate clusters keep their basis)."""
    w, V = jnp.linalg.eigh(A)
    return w, V


@eigh_values_vectors.defjvp
def _eigh_jvp(primals, tangents):
    (A,), (dA,) = primals, tangents
    w, V = eigh_values_vectors(A)
    X = jnp.conj(V.T) @ (dA.astype(V.dtype) @ V)
    dw = jnp.real(jnp.diagonal(X))
    dV = V @ (_coupling(w).astype(V.dtype) * X)
    return (w, V), (dw, dV)


@jax.custom_jvp
def eig_values_vectors(S):
    """`jnp.linalg.eig` (CPU) with first-order perturbation derivatives: dlam = diag(X) and
    dV = V (F o X) for X = V^-1 dS V (F from `_coupling`; the vectors' scale is left to the
    caller's normalisation)."""
    lam, V = jnp.linalg.eig(S)
    return lam, V


@eig_values_vectors.defjvp
def _eig_jvp(primals, tangents):
    (S,), (dS,) = primals, tangents
    lam, V = eig_values_vectors(S)
    X = jnp.linalg.solve(V, dS.astype(V.dtype) @ V)
    dV = V @ (_coupling(lam) * X)
    return (lam, V), (jnp.diagonal(X), dV)


# ---------------------------------------------------------------------------------------
@pytree_dataclass
class Factors:
    """Speed-independent data of one solver path (built once per model by `prepare`)."""

    F: jax.Array  # L_M^-1 L_K (isotropic, hermitian) or M^-1 K (general)
    H: jax.Array  # L_M^-1 G L_M^-T (isotropic, hermitian) or M^-1 G (general)
    D: jax.Array  # unused (zeros) or M^-1 C (general)
    LK: jax.Array  # Cholesky factor of K (isotropic: of Kp); general: unused
    V: jax.Array | None  # reduction basis (full DOFs x reduced DOFs) or None for the full model
    solver: str = static()
    n_nodes: int = static()


def choose_solver(rotor: Rotor, solver: str | None) -> str:
    """The solver path: the model's `structure`, or a more general one if asked for."""
    if solver is None:
        return rotor.structure
    if solver not in SOLVERS:
        raise AnalysisError(f"solver: must be one of {', '.join(SOLVERS)}, got {solver!r}")
    if _ORDER[solver] < _ORDER[rotor.structure]:
        raise AnalysisError(
            f"solver: {solver!r} cannot solve this model: its supports need {rotor.structure!r} "
            "(anisotropy, cross-coupling or damping)"
        )
    return solver


def prepare(rotor: Rotor, solver: str | None = None) -> Factors:
    """Build the speed-independent factors of the chosen solver path for `rotor`."""
    solver = choose_solver(rotor, solver)
    if solver == "isotropic":
        return prepare_plane(isotropic_plane_system(rotor), rotor.n_nodes)
    return prepare_system(assemble(rotor), solver, rotor.n_nodes)


def prepare_plane(pm, n_nodes: int, V=None) -> Factors:
    """Isotropic-path factors from one-plane matrices (Kp with bearings), optionally reduced.

    Arguments:
        pm: `PlaneMatrices` (M, K, G) of the full or reduced one-plane model.
        n_nodes: nodes of the full model.
        V: the one-plane reduction basis that produced `pm`, or None.
    """
    LK = jnp.linalg.cholesky(pm.K)
    LM = jnp.linalg.cholesky(pm.M)
    F = jsl.solve_triangular(LM, LK, lower=True)
    H = _congruence(LM, pm.G)
    return Factors(F=F, H=H, D=jnp.zeros(()), LK=LK, V=V, solver="isotropic", n_nodes=n_nodes)


def prepare_system(sysm, solver: str, n_nodes: int, V=None) -> Factors:
    """Hermitian- or general-path factors from full (or reduced) system matrices."""
    if solver == "hermitian":
        K = 0.5 * (sysm.K + sysm.K.T)
        LK = jnp.linalg.cholesky(K)
        LM = jnp.linalg.cholesky(sysm.M)
        F = jsl.solve_triangular(LM, LK, lower=True)
        H = _congruence(LM, sysm.G)
        return Factors(F=F, H=H, D=jnp.zeros(()), LK=LK, V=V, solver=solver, n_nodes=n_nodes)
    cM = jsl.cho_factor(sysm.M, lower=True)
    return Factors(
        F=jsl.cho_solve(cM, sysm.K),
        H=jsl.cho_solve(cM, sysm.G),
        D=jsl.cho_solve(cM, sysm.C),
        LK=jnp.zeros(()),
        V=V,
        solver=solver,
        n_nodes=n_nodes,
    )


def _congruence(L, A):
    """L^-1 A L^-T for lower-triangular L."""
    X = jsl.solve_triangular(L, A, lower=True)
    return jsl.solve_triangular(L, X.T, lower=True).T


# ---------------------------------------------------------------------------------------
@pytree_dataclass
class Eigensolution:
    """All N modes of the full model at one speed, ascending in damped frequency.

    Fields: `omega_d` damped natural frequency (rad/s), `whirl` (+1 forward, -1 backward,
    0 none: at rest or planar), `damping_ratio`, `eigenvalue` (complex, rad/s), `shape`
    (modes x N complex displacement vectors, largest component 1) and `state` (modes x 2N,
    unit-norm vectors used to track modes across speeds; real on the isotropic path).
    """

    omega_d: jax.Array
    whirl: jax.Array
    damping_ratio: jax.Array
    eigenvalue: jax.Array
    shape: jax.Array
    state: jax.Array


def whirl_of_shapes(shapes, n_nodes: int, omega):
    """+1 forward / -1 backward / 0 none for displacement shapes (modes x N), time e^{+i w t}.

    The orbit at the node of largest amplitude turns counter-clockwise about +z when
    Im(conj(ux) uy) < 0; forward means turning with the spin (sign of omega).
    """
    n1 = 2 * n_nodes
    ux = shapes[..., :n1:2]
    uy = shapes[..., n1::2]
    size = jnp.abs(ux) ** 2 + jnp.abs(uy) ** 2
    k = jnp.argmax(size, axis=-1)
    pick = lambda a: jnp.take_along_axis(a, k[..., None], axis=-1)[..., 0]
    h = -jnp.imag(jnp.conj(pick(ux)) * pick(uy))  # > 0: counter-clockwise
    planar = jnp.abs(h) <= 1e-9 * pick(size)
    direction = jnp.where(planar, 0, jnp.sign(h)).astype(jnp.int32)
    return (direction * jnp.sign(omega).astype(jnp.int32)).astype(jnp.int32)


def _normalise(shapes):
    k = jnp.argmax(jnp.abs(shapes), axis=-1)
    ref = jnp.take_along_axis(shapes, k[..., None], axis=-1)
    return shapes / ref


def _unit(v):
    return v / jnp.linalg.norm(v, axis=-1, keepdims=True).astype(v.dtype)


def solve(f: Factors, omega) -> Eigensolution:
    """All modes at spin speed `omega` (rad/s) from prepared factors."""
    omega = jnp.asarray(omega, dtype=float)
    if f.solver == "isotropic":
        n1 = f.F.shape[0]
        Z = jnp.zeros_like(f.F)
        A = jnp.block([[Z, f.F.T], [f.F, omega * f.H]])
        w, V = eigh_values_vectors(A)
        order = jnp.argsort(jnp.abs(w))
        w, V = w[order], V[:, order]
        R = jsl.solve_triangular(f.LK.T, V[:n1, :], lower=False).T  # modes x n1
        if f.V is not None:
            R = R @ f.V.T
        s = jnp.sign(w)
        R = R.astype(complex)
        shape = jnp.concatenate([R, -1j * s[:, None].astype(complex) * R], axis=1)
        whirl = (s * jnp.sign(omega)).astype(jnp.int32)
        return Eigensolution(
            omega_d=jnp.abs(w),
            whirl=whirl,
            damping_ratio=jnp.zeros_like(w),
            eigenvalue=1j * jnp.abs(w).astype(complex),
            shape=_normalise(shape.astype(complex)),
            state=V.T,  # real: the MACs of tracking then cost a real product, not a complex one
        )
    if f.solver == "hermitian":
        N = f.F.shape[0]
        Z = jnp.zeros_like(f.F)
        S = jnp.block([[Z, f.F.T], [-f.F, -omega * f.H]])
        w, V = eigh_values_vectors(-1j * S.astype(complex))
        w, V = w[N:], V[:, N:]  # the positive half, ascending
        q = jsl.solve_triangular(f.LK.T.astype(complex), V[:N, :], lower=False).T
        if f.V is not None:
            q = q @ f.V.T
        return Eigensolution(
            omega_d=w,
            whirl=whirl_of_shapes(q, f.n_nodes, omega),
            damping_ratio=jnp.zeros_like(w),
            eigenvalue=1j * w.astype(complex),
            shape=_normalise(q),
            state=V.T,
        )
    N = f.F.shape[0]
    I, Z = jnp.eye(N), jnp.zeros((N, N))
    S = jnp.block([[Z, I], [-f.F, -(f.D + omega * f.H)]])
    lam, V = eig_values_vectors(S)
    order = jnp.argsort(-jnp.imag(lam))[:N]  # the N with largest imaginary part
    lam, V = lam[order], V[:, order]
    order = jnp.argsort(jnp.imag(lam))
    lam, V = lam[order], V[:, order]
    wd = jnp.maximum(jnp.imag(lam), 0.0)
    q = V[:N, :].T
    if f.V is not None:
        q = q @ f.V.T
    return Eigensolution(
        omega_d=wd,
        whirl=jnp.where(wd > 0, whirl_of_shapes(q, f.n_nodes, omega), 0),
        damping_ratio=-jnp.real(lam) / jnp.abs(lam),
        eigenvalue=lam,
        shape=_normalise(q),
        state=_unit(V.T),
    )


# ---------------------------------------------------------------------------------------
@pytree_dataclass
class CriticalSolution:
    """Candidate synchronous critical speeds (rad/s), `inf` where a mode never becomes
    critical; `whirl` +1 forward / -1 backward."""

    omega: jax.Array
    whirl: jax.Array


def critical(rotor: Rotor, order, solver: str | None = None) -> CriticalSolution:
    """Critical speeds for whirl frequency w = order * Omega, without sweep or iteration.

    Isotropic: Kp R = Omega^2 (n^2 Mp - s n Gp) R for whirl sign s = +-1. Otherwise the
    Hermitian pencil K q = Omega^2 (n^2 M - i n G) q, classified by eigenvector. Damping is
    ignored and cross-coupled stiffness replaced by its symmetric part (undamped critical
    speeds); the reported solver says so.
    """
    # the undamped, symmetric-stiffness Hermitian pencil applies to every model
    solver = solver if solver == "hermitian" else choose_solver(rotor, solver)
    if solver == "isotropic":
        return critical_plane(isotropic_plane_system(rotor), order)
    return critical_system(assemble(rotor), order, rotor.n_nodes)


def _speeds(mu):
    pos = mu > 0
    return jnp.where(pos, 1.0 / jnp.sqrt(jnp.where(pos, mu, 1.0)), jnp.inf)


def critical_plane(pm, order) -> CriticalSolution:
    """Isotropic critical speeds from (full or reduced) one-plane matrices."""
    n = jnp.asarray(order, dtype=float)
    LK = jnp.linalg.cholesky(pm.K)
    mu_f, _ = eigh_values_vectors(_congruence(LK, n**2 * pm.M - n * pm.G))
    mu_b, _ = eigh_values_vectors(_congruence(LK, n**2 * pm.M + n * pm.G))
    om = jnp.concatenate([_speeds(mu_f), _speeds(mu_b)])
    wh = jnp.concatenate([jnp.ones(mu_f.shape, jnp.int32), -jnp.ones(mu_b.shape, jnp.int32)])
    order_ = jnp.argsort(om)
    return CriticalSolution(omega=om[order_], whirl=wh[order_])


def critical_system(sysm, order, n_nodes: int, V=None) -> CriticalSolution:
    """Undamped critical speeds from (full or reduced) system matrices; V expands shapes."""
    n = jnp.asarray(order, dtype=float)
    K = 0.5 * (sysm.K + sysm.K.T)
    LK = jnp.linalg.cholesky(K)
    P = (n**2 * sysm.M).astype(complex) - 1j * (n * sysm.G).astype(complex)
    X = jsl.solve_triangular(LK.astype(complex), P, lower=True)
    Q = jsl.solve_triangular(LK.astype(complex), jnp.conj(X.T), lower=True)
    Q = 0.5 * (Q + jnp.conj(Q.T))
    mu, W = eigh_values_vectors(Q)
    q = jsl.solve_triangular(LK.T.astype(complex), W, lower=False).T
    if V is not None:
        q = q @ V.T
    om = _speeds(mu)
    wh = whirl_of_shapes(q, n_nodes, 1.0)
    order_ = jnp.argsort(om)
    return CriticalSolution(omega=om[order_], whirl=wh[order_])
