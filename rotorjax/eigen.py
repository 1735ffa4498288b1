"""Eigen-solvers of the gyroscopic system, fastest first (the formulations: docs/formulation.md).

* ``isotropic``: kxx = kyy, no cross-coupling, no damping. In complex coordinates
  r = (ux + i uy, ry - i rx) one plane suffices: (Kp - w^2 Mp + w Omega Gp) R = 0. With
  S = w R this is the real symmetric pencil

      [[0, Kp], [Kp, Omega Gp]] y = w diag(Kp, Mp) y,

  whose N eigenvalues w are signed whirl frequencies: w > 0 forward, w < 0 backward.
* ``hermitian``: no damping, symmetric K. With y = [q; q'], (-i A) y = w B y for
  A = [[0, K], [-K, -Omega G]] (skew) and B = diag(K, M): a Hermitian pencil, eigenvalues +-w.
* ``general``: damping or cross-coupling: the inverse state matrix [[0, I], [-K^-1 M, -K^-1 (C + Omega G)]]
  (eigenvalues mu = 1 / lambda: the lowest modes are the best-conditioned ones).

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

Over 600 lines because the solver paths are one unit: each path's factorisation, solve and
critical speeds, and the registry that picks one (`SolverPath`, `solver_path`), sit together
so that no other module tests a solver's name (`tests/test_eigen.py` checks that only this file
does); the derivative rules (about 100 lines) could move to a module of their own.
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np

from ._errors import AnalysisError
from ._pytree import pytree_dataclass, static
from .assembly import assemble, complex_stiffness, isotropic_plane_system
from .model import STRUCTURES, Rotor

SOLVERS = STRUCTURES
_ORDER = {s: i for i, s in enumerate(STRUCTURES)}


# ---------------------------------------------------------------------------------------
# eigendecompositions with safe derivatives
#: eigenvalues closer than this fraction of the largest |eigenvalue| form a degenerate cluster
#: (their eigenvectors are not differentiable one by one; the tangent couples no two of them)
DEGENERATE = 1e-10


def _coupling(w, cols=None):
    """F_ij = 1 / (c_j - w_i) for eigenvalues of different clusters, 0 within one (and i = j);
    c = `cols` (some of the w, e.g. the ones a pencil returns), or w itself."""
    gap = (w if cols is None else cols)[None, :] - w[:, None]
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


def _pencil(A, B):
    L = jnp.linalg.cholesky(B)
    X = jsl.solve_triangular(L.astype(A.dtype), A, lower=True)
    C = jsl.solve_triangular(L.astype(A.dtype), jnp.conj(X.T), lower=True)
    mu, W = jnp.linalg.eigh(0.5 * (C + jnp.conj(C.T)))
    Q = jsl.solve_triangular(jnp.conj(L.T).astype(W.dtype), W, lower=False)
    return mu, Q


@partial(jax.custom_jvp, nondiff_argnums=(2,))
def eigh_pencil(A, B, top=None):
    """Hermitian-definite pencil A q = mu B q (B positive definite): ascending mu and the
    B-orthonormal eigenvectors Q (columns, Q^H B Q = I), through the Cholesky factor of B;
    `top` (static): only the `top` largest eigenpairs (all of them when `top` >= N).

    Derivatives by perturbation theory on the pencil itself, with C = Q^H dA Q_k - Q^H dB Q_k
    diag(mu_k) over all eigenvectors Q and the returned ones Q_k: dmu_k = diag of its block, and
    dQ_k = Q Z, Z_ij = C_ij / (mu_j - mu_i) outside a degenerate cluster (`_coupling`), and
    -(Q_k^H dB Q_k)_jj / 2 on the eigenpair itself. The Cholesky factorisation and the triangular
    solves are not differentiated: a tangent costs the products dA Q_k and Q^H (dA Q_k), O(N^2 k),
    and the eigenvalues alone (all a fit of frequencies needs) one product and an O(N k) sum.
    """
    mu, Q = _pencil(A, B)
    if top is not None and top < mu.shape[0]:
        mu, Q = mu[-top:], Q[:, -top:]
    return mu, Q


@eigh_pencil.defjvp
def _eigh_pencil_jvp(top, primals, tangents):
    (A, B), (dA, dB) = primals, tangents
    mu_all, Q_all = _pencil(A, B)
    N = mu_all.shape[0]
    k = N if top is None else min(top, N)
    mu, Q = mu_all[N - k :], Q_all[:, N - k :]
    dAQ = dA.astype(Q.dtype) @ Q
    dBQ = dB.astype(Q.dtype) @ Q
    own_B = jnp.sum(jnp.conj(Q) * dBQ, axis=0)  # diag(Q_k^H dB Q_k)
    dmu = jnp.real(jnp.sum(jnp.conj(Q) * dAQ, axis=0) - mu * own_B)
    Qh = jnp.conj(Q_all.T)
    C = Qh @ dAQ - (Qh @ dBQ) * mu[None, :]  # (N, k)
    Z = _coupling(mu_all, mu).astype(C.dtype) * C
    Z = Z.at[jnp.arange(N - k, N), jnp.arange(k)].add(-0.5 * own_B)
    return (mu, Q), (dmu.astype(mu.dtype), Q_all @ Z)


# ---------------------------------------------------------------------------------------
@pytree_dataclass
class Factors:
    """Speed-independent data of one solver path (built once per model by `prepare`)."""

    F: jax.Array  # L_M^-1 L_K (isotropic, hermitian) or K^-1 M (general, inverse form)
    H: jax.Array  # L_M^-1 G L_M^-T (isotropic, hermitian) or K^-1 G (general)
    D: jax.Array  # unused (zeros) or K^-1 C (general)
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


def prepare(rotor: Rotor, solver: str | None = None, rpm=None):
    """Build the factors of the chosen solver path for `rotor`.

    A rotor whose bearings carry speed tables has no speed-independent factors: with `rpm`
    (rpm) given, the factors of its coefficients at that speed; without, a
    `SpeedDependentFactors` that `solve` evaluates at each speed it is asked for.
    """
    solver = choose_solver(rotor, solver)
    if rotor.speed_dependent:
        if rpm is None:
            return speed_dependent_factors(rotor, solver)
        rotor = rotor.at_speed(rpm)
    path = SOLVER_PATHS[solver]
    return path.prepare(path.matrices(rotor), rotor.n_nodes)


@pytree_dataclass
class SpeedDependentFactors:
    """Factors of a rotor with speed-dependent bearings, built at every speed `solve` asks for.

    The speed-independent part is assembled (and projected on the basis `V`, if any) once:
    `base` holds the matrices without the tabulated bearings; each tabulated bearing adds
    R^T S(rpm) R, with R = `rows[i]` the rows of the basis (or of the identity) at its DOFs
    and S its stiffness / damping block at the speed. Per speed that is a few small products
    and one factorisation of the (reduced) matrices: the per-speed factorisation the tables need.
    """

    base: object  # PlaneMatrices (isotropic) or System
    rows: tuple
    tables: tuple  # the speed-dependent bearings
    V: jax.Array | None
    solver: str = static()
    n_nodes: int = static()

    def matrices(self, rpm):
        """The (reduced) matrices at the speed `rpm` (rpm)."""
        K, C = self.base.K, getattr(self.base, "C", None)
        for b, R in zip(self.tables, self.rows):
            S = b.stiffness(rpm)
            if SOLVER_PATHS[self.solver].one_plane:
                p = R.shape[0]
                K = K + R.T @ (0.5 * (S[:p, :p] + S[p:, p:])) @ R
            else:
                K = K + R.T @ S @ R
                C = C + R.T @ b.damping(rpm) @ R
        return dataclasses.replace(self.base, K=K) if C is None else dataclasses.replace(self.base, K=K, C=C)

    def at(self, omega) -> Factors:
        """Factors at the spin speed `omega` (rad/s)."""
        mats = self.matrices(omega * (30.0 / jnp.pi))
        return SOLVER_PATHS[self.solver].prepare(mats, self.n_nodes, self.V)


def speed_dependent_factors(rotor: Rotor, solver: str, V=None) -> SpeedDependentFactors:
    """`SpeedDependentFactors` of `rotor` on the `solver` path, full (V None) or projected on the
    basis V (one-plane on the isotropic path)."""
    rest, tables = rotor.split_speed_dependent()
    path = SOLVER_PATHS[solver]
    iso = path.one_plane
    mats = path.matrices(rest)
    n = mats.M.shape[0]
    basis = jnp.eye(n) if V is None else V
    rows = []
    for b in tables:
        rows.append(basis[jnp.asarray(path.plane_dofs(b.dofs(rotor))), :])
    if V is not None:
        proj = lambda X: V.T @ X @ V
        mats = dataclasses.replace(
            mats, **{k: proj(getattr(mats, k)) for k in ("M", "K", "G", "C", "H") if getattr(mats, k, None) is not None}
        )
        if iso:
            mats = dataclasses.replace(mats, f=V.T @ mats.f)
    return SpeedDependentFactors(base=mats, rows=tuple(rows), tables=tables, V=V, solver=solver, n_nodes=rotor.n_nodes)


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
    return SOLVER_PATHS[solver].prepare(sysm, n_nodes, V)


def _prepare_hermitian(sysm, n_nodes: int, V=None) -> Factors:
    K = 0.5 * (sysm.K + sysm.K.T)
    LK = jnp.linalg.cholesky(K)
    LM = jnp.linalg.cholesky(sysm.M)
    F = jsl.solve_triangular(LM, LK, lower=True)
    H = _congruence(LM, sysm.G)
    return Factors(F=F, H=H, D=jnp.zeros(()), LK=LK, V=V, solver="hermitian", n_nodes=n_nodes)


def _prepare_general(sysm, n_nodes: int, V=None) -> Factors:
    # the inverse form (`_solve_general`): K^-1 M, K^-1 G, K^-1 C (K non-symmetric with
    # cross-coupling: LU; a model holds stiffness at two nodes in both planes, so K is regular).
    # A loss factor makes K complex, K + i H: the complex-stiffness eigenproblem, whose modes of
    # positive frequency (the N `_solve_general` keeps) carry H / w at their own frequency w
    lu = jsl.lu_factor(complex_stiffness(sysm))
    dt = lu[0].dtype
    return Factors(
        F=jsl.lu_solve(lu, sysm.M.astype(dt)),
        H=jsl.lu_solve(lu, sysm.G.astype(dt)),
        D=jsl.lu_solve(lu, sysm.C.astype(dt)),
        LK=jnp.zeros(()),
        V=V,
        solver="general",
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
    n, n1 = 2 * n_nodes, shapes.shape[-1] // 2  # shaft DOFs per plane; plane size (housings last)
    return _whirl_of_translations(shapes[..., :n:2], shapes[..., n1 : n1 + n : 2], omega)


def _translation_rows(n_nodes: int, n_dof: int):
    """The DOFs (static) of the nodes' ux, then their uy (`whirl_of_shapes`'s reading)."""
    n, n1 = 2 * n_nodes, n_dof // 2
    return np.concatenate([np.arange(0, n, 2), n1 + np.arange(0, n, 2)])


def _whirl_of_translations(ux, uy, omega):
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
    """All modes at spin speed `omega` (rad/s) from prepared factors (`Factors`, or
    `SpeedDependentFactors`, which are evaluated at that speed first), on the factors' path
    (`SOLVER_PATHS`)."""
    omega = jnp.asarray(omega, dtype=float)
    if isinstance(f, SpeedDependentFactors):
        f = f.at(omega)
    return SOLVER_PATHS[f.solver].solve(f, omega)


def frequencies(f: Factors, omega) -> jax.Array:
    """The damped natural frequencies (rad/s, ascending) of `solve(f, omega)` alone, where the
    path can skip the eigenvectors (`SolverPath.frequencies`): for estimates, not derivatives."""
    omega = jnp.asarray(omega, dtype=float)
    if isinstance(f, SpeedDependentFactors):
        f = f.at(omega)
    return SOLVER_PATHS[f.solver].frequencies(f, omega)


def _state_matrix_general(f: Factors, omega):
    N = f.F.shape[0]
    I, Z = jnp.eye(N), jnp.zeros((N, N))
    return jnp.block([[Z, I], [-f.F, -(f.D + omega * f.H)]])


def _solve_isotropic(f: Factors, omega) -> Eigensolution:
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


def _solve_hermitian(f: Factors, omega) -> Eigensolution:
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


def _solve_general(f: Factors, omega) -> Eigensolution:
    """Inverse state form: mu = 1 / lambda solves (mu^2 K + mu (C + Omega G) + M) x = 0, the
    state matrix [[0, I], [-K^-1 M, -K^-1 (C + Omega G)]] of [x, mu x]. The lowest modes are its
    largest eigenvalues, so they carry rounding relative to themselves: in the direct form (M^-1
    K, ...) their eigenvalues carry eps ||M^-1 K|| ~ eps w_max^2, which on the ACWW mesh made
    ~1e-10 relative noise on light damping ratios; the highest modes, which no analysis reports,
    take that loss instead (as in eq. (2.27) of the ACWW paper for the undamped case)."""
    N = f.F.shape[0]
    mu, V = eig_values_vectors(_state_matrix_general(f, omega))
    lam = 1.0 / mu
    order = jnp.argsort(-jnp.imag(lam))[:N]  # the N with largest imaginary part
    lam, V = lam[order], V[:, order]
    order = jnp.argsort(jnp.imag(lam))
    lam, V = lam[order], V[:, order]
    wd = jnp.maximum(jnp.imag(lam), 0.0)
    q = V[:N, :].T
    if f.V is not None:
        # the whirl reads the nodes' translations only: project those rows alone (a Campbell
        # sweep, which reports no shapes, then skips most of the full-size product)
        rows = _translation_rows(f.n_nodes, f.V.shape[0])
        t = q @ f.V[rows].T
        whirl = _whirl_of_translations(t[:, : f.n_nodes], t[:, f.n_nodes :], omega)
        q = q @ f.V.T
    else:
        whirl = whirl_of_shapes(q, f.n_nodes, omega)
    return Eigensolution(
        omega_d=wd,
        whirl=jnp.where(wd > 0, whirl, 0),
        damping_ratio=-jnp.real(lam) / jnp.abs(lam),
        eigenvalue=lam,
        shape=_normalise(q),
        state=_unit(V.T),
    )


def solve_at_rest(sysm, n_nodes: int, count: int | None = None) -> Eigensolution:
    """All modes of an undamped rotor at rest from its system matrices: the real symmetric
    pencil M q = mu K q, mu = 1 / w^2 (`eigh_pencil`; the inverse form keeps the lowest modes,
    the largest mu, accurate to rounding), half the size of the Hermitian path's state pencil
    and real. The same modes as `solve` on the Hermitian path at Omega = 0 (planar shapes,
    whirl 0); `state` holds the shapes. Symmetric stiffness (its symmetric part) only. `count`
    (static): only the lowest `count` modes (their derivatives then cost O(N^2 count))."""
    K = 0.5 * (sysm.K + sysm.K.T)
    mu, q = eigh_pencil(sysm.M, K, count)
    mu, q = mu[::-1], q[:, ::-1]  # ascending in frequency
    w = 1.0 / jnp.sqrt(mu)
    shape = q.T.astype(complex)
    return Eigensolution(
        omega_d=w,
        whirl=jnp.zeros(w.shape, jnp.int32),
        damping_ratio=jnp.zeros_like(w),
        eigenvalue=1j * w.astype(complex),
        shape=_normalise(shape),
        state=shape,
    )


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
    if rotor.speed_dependent:
        return critical_fixed_point(rotor, order, solver)
    path = SOLVER_PATHS[SOLVER_PATHS[solver].critical_path]
    return path.critical(path.matrices(rotor), order, rotor.n_nodes)


#: critical speeds a speed-dependent rotor's fixed point is iterated for (the lowest)
FIXED_POINT_CANDIDATES = 16
#: Newton steps of the fixed point (quadratic convergence from the start at mid-table)
FIXED_POINT_STEPS = 12
#: relative residual |c(Omega) - Omega| / Omega below which a fixed point counts as found
FIXED_POINT_TOLERANCE = 1e-10


def critical_fixed_point(rotor: Rotor, order, solver: str) -> CriticalSolution:
    """Critical speeds of a rotor with speed-dependent bearings: the fixed points Omega = c(Omega)
    where c(Omega) is a critical speed of the rotor with its coefficients frozen at Omega.

    Started from the lowest `FIXED_POINT_CANDIDATES` critical speeds with the coefficients at
    mid-table, each is followed by Newton's method on c(Omega) - Omega (c'(Omega) by forward
    differentiation through the interpolated tables), c being the frozen-coefficient critical
    speed nearest to the iterate. Derivatives with respect to model values are those of the
    fixed point (implicit function theorem): dOmega/dp = (dc/dp) / (1 - dc/dOmega). A candidate
    whose residual stays above `FIXED_POINT_TOLERANCE` is reported as `inf` (no critical speed).
    """
    lo, hi = _table_speeds(rotor)
    rad = jnp.pi / 30.0
    frozen = lambda r, om: critical(r.at_speed(om / rad), order, solver)

    def nearest(r, om):
        c = frozen(r, om)
        k = jnp.argmin(jnp.abs(jnp.where(jnp.isfinite(c.omega), c.omega, jnp.inf) - om))
        return c.omega[k], c.whirl[k]

    fixed = jax.lax.stop_gradient(rotor)
    start = frozen(fixed, 0.5 * (lo + hi) * rad)
    n = min(FIXED_POINT_CANDIDATES, start.omega.shape[0])
    om0 = start.omega[:n]

    def residual(om):  # c(om) - om and its derivative in om
        safe = jnp.where(jnp.isfinite(om), om, 1.0)
        (c, _), (dc, _) = jax.jvp(lambda w: nearest(fixed, w), (safe,), (jnp.ones_like(safe),))
        return c, dc

    def newton(om):
        def body(_, w):
            c, dc = residual(w)
            slope = 1.0 - dc
            step = jnp.where(slope > 0.05, (c - w) / jnp.where(slope > 0.05, slope, 1.0), c - w)
            return jnp.where(jnp.isfinite(w) & jnp.isfinite(c), w + step, jnp.inf)

        return jax.lax.fori_loop(0, FIXED_POINT_STEPS, body, om)

    om = jax.lax.stop_gradient(jax.vmap(newton)(om0))
    c, dc = jax.vmap(residual)(om)
    ok = jnp.isfinite(om) & jnp.isfinite(c) & (jnp.abs(c - om) <= FIXED_POINT_TOLERANCE * jnp.abs(om))
    safe = jnp.where(ok, om, 1.0)
    cp, wh = jax.vmap(lambda w: nearest(rotor, w))(safe)
    # implicit differentiation: value om (+ the residual's Newton correction), derivative dc/dp / (1 - dc/dOm)
    slope = jax.lax.stop_gradient(1.0 - dc)
    om_p = safe + (cp - jax.lax.stop_gradient(cp)) / jnp.where(ok, slope, 1.0)
    omega = jnp.where(ok, om_p, jnp.inf)
    order_ = jnp.argsort(omega)
    return CriticalSolution(omega=omega[order_], whirl=wh[order_])


def _table_speeds(rotor: Rotor):
    """(lowest, highest) table speed (rpm) over the rotor's speed-dependent bearings."""
    tables = [s.rpm for s in rotor.supports if s.is_speed_dependent]
    return min(t[0] for t in tables), max(t[-1] for t in tables)


def _speeds(mu):
    pos = mu > 0
    return jnp.where(pos, 1.0 / jnp.sqrt(jnp.where(pos, mu, 1.0)), jnp.inf)


def critical_plane(pm, order) -> CriticalSolution:
    """Isotropic critical speeds from (full or reduced) one-plane matrices."""
    n = jnp.asarray(order, dtype=float)
    mu_f, _ = eigh_pencil(n**2 * pm.M - n * pm.G, pm.K)
    mu_b, _ = eigh_pencil(n**2 * pm.M + n * pm.G, pm.K)
    om = jnp.concatenate([_speeds(mu_f), _speeds(mu_b)])
    wh = jnp.concatenate([jnp.ones(mu_f.shape, jnp.int32), -jnp.ones(mu_b.shape, jnp.int32)])
    order_ = jnp.argsort(om)
    return CriticalSolution(omega=om[order_], whirl=wh[order_])


def critical_system(sysm, order, n_nodes: int, V=None) -> CriticalSolution:
    """Undamped critical speeds from (full or reduced) system matrices; V expands shapes."""
    n = jnp.asarray(order, dtype=float)
    K = 0.5 * (sysm.K + sysm.K.T)
    P = (n**2 * sysm.M).astype(complex) - 1j * (n * sysm.G).astype(complex)
    mu, q = eigh_pencil(0.5 * (P + jnp.conj(P.T)), K)
    q = q.T
    if V is not None:
        q = q @ V.T
    om = _speeds(mu)
    wh = whirl_of_shapes(q, n_nodes, 1.0)
    order_ = jnp.argsort(om)
    return CriticalSolution(omega=om[order_], whirl=wh[order_])


# ---------------------------------------------------------------------------------------
# solver paths as strategy objects
class SolverPath:
    """One eigen-solver path (a strategy object): the matrices it reads of a model, how it
    prepares its `Factors`, solves a speed and finds critical speeds, and the facts about it
    that the layers above ask (`SOLVER_PATHS` holds one per name; a new path is one more
    entry, not one more branch in every module).

    Class attributes:
        name: the path's name (`Rotor.structure`, the `solver` option).
        one_plane: solved in complex one-plane coordinates (`PlaneMatrices`, n_dof / 2 DOFs).
        critical_path: the path its undamped critical speeds are solved on.
        critical_ignores_damping: its models' damping (and stiffness asymmetry) is dropped for
            critical speeds (the `undamped` flag of `CriticalSpeeds`).
        real_at_rest: at rest it solves a real symmetric problem of the model's size (cheap
            enough that fits at rest use the full model, `rotorjax.identify.fit_basis`).
        rest_pencil: `modes` at a speed known to be 0 (full model) solves `solve_at_rest`,
            the real pencil K q = w^2 M q, instead of the path's own problem.
        modes_per_dof: modes per (reduced) DOF of its matrices (2 on the one-plane path: a
            forward and a backward mode each).
        attaches_supports: its reduced bases carry a static attachment mode at every support DOF
            (damped or cross-coupled supports exert local forces the modes do not span).
        k_orthonormal_basis: its reduced bases are K-orthonormal (else Euclidean-orthonormal,
            so that reduced state vectors keep the full model's MACs for Campbell tracking).
    """

    name: str = ""
    one_plane: bool = False
    critical_path: str = "hermitian"
    critical_ignores_damping: bool = False
    real_at_rest: bool = False
    rest_pencil: bool = False
    modes_per_dof: int = 1
    attaches_supports: bool = False
    k_orthonormal_basis: bool = True

    def matrices(self, rotor: Rotor):
        """The matrices of `rotor` this path works on (bearings at their constant values)."""
        return assemble(rotor)

    def plane_dofs(self, dofs):
        """Global DOF indices -> indices into `matrices` (the x half on the one-plane path)."""
        return list(dofs)

    def prepare(self, mats, n_nodes: int, V=None) -> Factors:
        raise NotImplementedError

    def solve(self, f: Factors, omega) -> Eigensolution:
        raise NotImplementedError

    def frequencies(self, f: Factors, omega) -> jax.Array:
        """`solve(f, omega).omega_d` (ascending), without the eigenvectors where the path can."""
        return self.solve(f, omega).omega_d

    def critical(self, mats, order, n_nodes: int, V=None) -> CriticalSolution:
        """Undamped critical speeds of order `order` from (full or reduced) `matrices`."""
        return critical_system(mats, order, n_nodes, V)

    def __repr__(self) -> str:
        return f"SolverPath({self.name!r})"


class IsotropicPath(SolverPath):
    """kxx = kyy, no cross-coupling, no damping: the real symmetric signed-whirl pencil of one
    plane in complex coordinates (`_solve_isotropic`)."""

    name = "isotropic"
    one_plane = True
    critical_path = "isotropic"
    real_at_rest = True
    modes_per_dof = 2

    def matrices(self, rotor: Rotor):
        return isotropic_plane_system(rotor)

    def plane_dofs(self, dofs):
        dofs = list(dofs)
        return dofs[: len(dofs) // 2]

    def prepare(self, mats, n_nodes: int, V=None) -> Factors:
        return prepare_plane(mats, n_nodes, V)

    def solve(self, f: Factors, omega) -> Eigensolution:
        return _solve_isotropic(f, omega)

    def critical(self, mats, order, n_nodes: int, V=None) -> CriticalSolution:
        return critical_plane(mats, order)


class HermitianPath(SolverPath):
    """No damping, symmetric stiffness: the Hermitian state pencil (`_solve_hermitian`), the
    real pencil K q = w^2 M q at rest (`solve_at_rest`)."""

    name = "hermitian"
    real_at_rest = True
    rest_pencil = True

    def prepare(self, mats, n_nodes: int, V=None) -> Factors:
        return _prepare_hermitian(mats, n_nodes, V)

    def solve(self, f: Factors, omega) -> Eigensolution:
        return _solve_hermitian(f, omega)


class GeneralPath(SolverPath):
    """Damping or cross-coupling: the non-symmetric state matrix (`_solve_general`); its
    critical speeds drop both (the Hermitian pencil of the undamped, symmetric model)."""

    name = "general"
    critical_ignores_damping = True
    attaches_supports = True
    k_orthonormal_basis = False

    def prepare(self, mats, n_nodes: int, V=None) -> Factors:
        return _prepare_general(mats, n_nodes, V)

    def solve(self, f: Factors, omega) -> Eigensolution:
        return _solve_general(f, omega)

    def frequencies(self, f: Factors, omega) -> jax.Array:
        # the eigenvalues of `_solve_general`'s state matrix without its eigenvectors (~70 % of
        # the cost of both on a 40 x 40 state matrix)
        N = f.F.shape[0]
        lam = 1.0 / jnp.linalg.eigvals(jax.lax.stop_gradient(_state_matrix_general(f, omega)))
        return jnp.maximum(jnp.sort(-jnp.sort(-jnp.imag(lam))[:N]), 0.0)


#: the solver paths by name, fastest first (`SOLVERS` order)
SOLVER_PATHS: dict[str, SolverPath] = {p.name: p for p in (IsotropicPath(), HermitianPath(), GeneralPath())}
assert tuple(SOLVER_PATHS) == tuple(SOLVERS)


def solver_path(solver: str) -> SolverPath:
    """The `SolverPath` named `solver` (one of `SOLVERS`)."""
    try:
        return SOLVER_PATHS[solver]
    except KeyError:
        raise AnalysisError(f"solver: must be one of {', '.join(SOLVERS)}, got {solver!r}") from None
