"""Reduced-order models for sweeps: a pseudo-modal basis with gyroscopic correction.

The basis is built once per model (and per parameter value: it is differentiable, so fits and
Monte Carlo batches rebuild it inside the traced function):

    V = orth_M [ Phi_m,  K^-1 G Phi_m  (, K^-1 e_j at the bearing DOFs on the general path) ]

with Phi_m the m lowest undamped, non-spinning modes. The gyroscopic correction K^-1 G Phi is
the first-order change of the modes with speed, so a handful of vectors reproduces the lowest
whirl frequencies over the whole speed range (ACWW, 24 elements: 6 + 6 vectors per plane give
about 1e-11 relative error up to 10000 rpm). After projection every speed costs a small dense
eigenproblem whose size does not depend on the number of elements.

Error control: `estimate_error` compares the reported frequencies of basis size m with those of
the enriched basis 2m at a few check speeds (an a-posteriori estimate of the m-basis error; the
2m-basis error is typically many orders smaller). `choose_size` grows m until the estimate is
below the requested tolerance. A Campbell diagram estimates inside its own compiled program, on
its tracked branches (`rotorjax.analyses._campbell._branch_error`).

Derivatives: the basis itself is differentiated. `rotorjax.eigen.eigh_values_vectors` gives the
rest modes their eigenvector tangents (first-order perturbation theory; a degenerate cluster
keeps its basis, which differentiates its span correctly, and a Ritz value depends on the span
only), and JAX differentiates the rest (the corrections, the M- and K-orthonormalisation, the
projection). A reduced result's derivative is then the exact derivative of the reduced value:
it agrees with a finite difference of the same call (tests/test_gradients.py) and differs from
the full model's derivative about as much as the values differ. The alternatives were worse: a
frozen basis is wrong to first order in the basis error (ACWW, (5, 3) at 7000 rpm: 1e-4
relative), a refined-Ritz-vector derivative needs one full-size complex solve per mode and
speed (every point of a differentiated Campbell diagram), and differentiating the full model
gives up what the reduction saves. The price is paid only under differentiation (the values
run the same code): one full-size eigenvector tangent per differentiated value, of the order of
the cost of the full model's own eigenvalue derivative.

Fits are the exception (`rotorjax.identify`): they rebuild the basis at every iterate from the
iterate's values but differentiate it as frozen (`FrozenBasis`, `frozen_basis`), because a
Gauss-Newton step needs only an approximate Jacobian while the residuals, and so the optimum,
stay the rebuilt basis's. The Jacobian of a fit iteration then costs a projection instead of a
full-size eigenvector tangent, and its compiled program is about half the size. The covariance
at the optimum is computed on the full model.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np

from ._errors import AnalysisError
from ._pytree import pytree_dataclass, static
from .assembly import PlaneMatrices, System, assemble, isotropic_plane_system
from .eigen import (
    critical_plane,
    critical_system,
    eigh_pencil,
    eigh_values_vectors,
    solve,
    solver_path,
    speed_dependent_factors,
)
from .model import Rotor, table_range

#: default relative accuracy of reported frequencies against the full model
DEFAULT_TOLERANCE = 1e-6


def _rest_modes(K, M, count=None):
    """The undamped modes of (K, M), M-normalised, lowest first: Phi (n, n), or (n, count) for
    only the lowest `count` (static; their derivatives then cost O(n^2 count), not O(n^3)).

    Solved in the inverse form (L_K^-1 M L_K^-T, eigenvalues 1 / w^2) as in eq. (2.27) of
    Zachwieja, "Numerical analysis of vertical rotor dynamics of ACWW 1000 centrifuge": the lowest modes are then the
    best-conditioned ones even on fine meshes, where cond(K) makes the direct form lose the low end.
    """
    Ks = 0.5 * (K + K.T)
    _, Y = eigh_pencil(M, Ks, count)
    Phi = Y[:, ::-1]
    return Phi / jnp.sqrt(jnp.einsum("ij,ik,kj->j", Phi, M, Phi))


def _columns(m, attach) -> int:
    """Rest modes a basis of size m with attachment DOFs `attach` reads (`plane_basis`,
    `system_basis`: m modes, then one spare per correction and attachment mode)."""
    return sum(basis_spec(m)) + len(attach if attach is not None else ())


def _m_orthonormal(B, M):
    """An M-orthonormal basis of span(B) (same number of columns; B must have full rank)."""
    S = B.T @ M @ B
    S = 0.5 * (S + S.T)
    s, U = eigh_values_vectors(S)
    s = jnp.maximum(s, 1e-13 * jnp.max(s))
    return B @ (U / jnp.sqrt(s))


def _enrich(P, X, spare, M, tol=1e-8):
    """[P, corrections]: X orthogonalised against P (M-orthonormal) and itself; directions of X
    that are (numerically) inside span(P) are replaced by the spare vectors, lowest first, so
    the basis keeps a fixed size and full rank."""
    X = X - P @ (P.T @ M @ X)
    norms = jnp.sqrt(jnp.maximum(jnp.einsum("ij,ik,kj->j", X, M, X), 0.0))
    X = X / jnp.maximum(norms, 1e-300)
    S = X.T @ M @ X
    s, U = eigh_values_vectors(0.5 * (S + S.T))
    Y = X @ (U / jnp.sqrt(jnp.maximum(s, tol)))
    k = X.shape[1]
    Y = jnp.where((s > tol * jnp.maximum(jnp.max(s), 1.0))[None, :], Y, spare[:, :k])
    return _m_orthonormal(jnp.concatenate([P, Y], axis=1), M)


def basis_spec(m):
    """(modes, corrections) of a basis size: an int m means m rest modes and the gyroscopic
    corrections of all m; a pair (m, q) means m rest modes and the corrections of the lowest q."""
    if isinstance(m, tuple):
        return int(m[0]), int(m[1])
    return int(m), int(m)


def basis_name(m) -> str:
    """The `method` string of a reduced analysis: "reduced(m=6)" or "reduced(m=5,q=3)"."""
    p, q = basis_spec(m)
    return f"reduced(m={p})" if p == q else f"reduced(m={p},q={q})"


def basis_of_method(method: str):
    """The basis size of a `method` string (`basis_name`'s inverse): None for "full"."""
    if method == "full":
        return None
    fields = dict(kv.split("=") for kv in method[len("reduced(") : -1].split(","))
    p = int(fields["m"])
    q = int(fields.get("q", p))
    return p if p == q else (p, q)


def plane_basis(pm: PlaneMatrices, m, Phi=None, attach=None):
    """One-plane basis (n1, m + q [+ len(attach)]): m rest modes, the gyroscopic correction
    Kp^-1 Gp Phi_q of the lowest q of them (`basis_spec`) and static attachment modes
    Kp^-1 e_j at the DOFs `attach` (those of speed-dependent bearings)."""
    Phi = _rest_modes(pm.K, pm.M, _columns(m, attach)) if Phi is None else Phi
    m, q = basis_spec(m)
    P = Phi[:, :m]
    X = jnp.linalg.solve(pm.K, pm.G @ Phi[:, :q])
    if attach is not None and len(attach):
        E = jnp.zeros((pm.K.shape[0], len(attach))).at[jnp.asarray(attach), jnp.arange(len(attach))].set(1.0)
        X = jnp.concatenate([X, jnp.linalg.solve(pm.K, E)], axis=1)
    return _enrich(P, X, Phi[:, m : m + X.shape[1]], pm.M)


def system_basis(sysm: System, m, attach=None, Phi=None):
    """Full-system basis (N, m + q [+ len(attach)]) for the Hermitian and general paths.

    Arguments:
        sysm: full system matrices.
        m: basis size (`basis_spec`): rest modes of (K_sym, M) and how many get a correction.
        attach: DOF indices that get a static attachment mode K^-1 e_j (the bearing DOFs of
            damped or cross-coupled bearings, whose local forces the modes do not span).
    """
    Phi = _rest_modes(sysm.K, sysm.M, _columns(m, attach)) if Phi is None else Phi
    m, q = basis_spec(m)
    P = Phi[:, :m]
    Ks = 0.5 * (sysm.K + sysm.K.T)
    blocks = [jnp.linalg.solve(Ks, sysm.G @ Phi[:, :q])]
    if attach is not None and len(attach):
        E = jnp.zeros((Ks.shape[0], len(attach))).at[jnp.asarray(attach), jnp.arange(len(attach))].set(1.0)
        blocks.append(jnp.linalg.solve(Ks, E))
    X = jnp.concatenate(blocks, axis=1)
    return _enrich(P, X, Phi[:, m : m + X.shape[1]], sysm.M)


def bearing_dofs(rotor: Rotor):
    """Global DOF indices every support element touches (bearing nodes, housings), sorted (static)."""
    return sorted({d for s in rotor.supports for d in s.dofs(rotor)})


def attachment_dofs(rotor: Rotor, solver: str):
    """DOFs that get a static attachment mode in a reduced basis (static): every support DOF on
    the general path (damped or cross-coupled supports exert local forces the modes do not
    span); on the other paths the DOFs of speed-dependent bearings (plane a only on the
    isotropic path), whose stiffness changes with speed: with these the basis spans the exact
    static response to the change, which the error estimate then checks at the sweep's speeds."""
    path = solver_path(solver)
    if path.attaches_supports:
        return bearing_dofs(rotor)
    out = set()
    for b in rotor.supports:
        if b.is_speed_dependent:
            out.update(path.plane_dofs(b.dofs(rotor)))
    return sorted(out)


def reference_rpm(rotor: Rotor) -> float:
    """The speed (rpm) whose coefficients a speed-dependent rotor's basis is built at: the middle
    of its tables (0 for a rotor without tables)."""
    r = table_range(rotor)
    return 0.0 if r is None else 0.5 * (r[0] + r[1])


def project_plane(pm: PlaneMatrices, V) -> PlaneMatrices:
    return PlaneMatrices(M=V.T @ pm.M @ V, K=V.T @ pm.K @ V, G=V.T @ pm.G @ V, f=V.T @ pm.f)


@jax.custom_jvp
def k_orthonormal(K, V):
    """A basis W of span(V) with W^T K W = I by construction: W = L_K^-T Q from the QR
    factorisation L_K^T V = Q R (K = L_K L_K^T, its symmetric part).

    Projecting on W and setting the reduced stiffness to the exact identity keeps the
    lowest frequencies as accurate as the full model's. Forming V^T K V and factoring it
    instead squares the condition number of the reduced stiffness: on the ACWW model the
    lowest frequency then drifts by 2e-9 (m = 12) to 1e-8 (m = 25) from the full model,
    where the basis W gives ~1e-11 at every m.

    Derivative (`_k_orthonormal_jvp`): W = V T with T = R^-1 upper triangular, so with
    U = dV T and P = U^T K W + W^T dK W + W^T K U (r x r), dW = U + W Y where Y is upper
    triangular with Y + Y^T = -P: O(N^2 r) per tangent, where differentiating the Cholesky
    factor of the full K would cost O(N^3).
    """
    LK = jnp.linalg.cholesky(0.5 * (K + K.T))
    Q, _ = jnp.linalg.qr(LK.T @ V)
    return jsl.solve_triangular(LK.T, Q, lower=False)


@k_orthonormal.defjvp
def _k_orthonormal_jvp(primals, tangents):
    (K, V), (dK, dV) = primals, tangents
    W = k_orthonormal(K, V)
    Ks, dKs = 0.5 * (K + K.T), 0.5 * (dK + dK.T)
    KW = Ks @ W
    R = jnp.triu(KW.T @ V)  # = T^-1 (W^T K V; upper triangular up to rounding)
    U = jsl.solve_triangular(R.T, dV.T, lower=True).T  # dV R^-1
    P = U.T @ KW + W.T @ (dKs @ W) + KW.T @ U
    Y = -(jnp.triu(P, 1) + 0.5 * jnp.diag(jnp.diagonal(P)))
    return W, U + W @ Y


def _project_plane_k(pm: PlaneMatrices, W) -> PlaneMatrices:
    I = jnp.eye(W.shape[1])
    return PlaneMatrices(M=W.T @ pm.M @ W, K=I, G=W.T @ pm.G @ W, f=W.T @ pm.f)


def _project_system_k(sysm: System, W) -> System:
    I = jnp.eye(W.shape[1])
    H = None if sysm.H is None else W.T @ sysm.H @ W
    return System(M=W.T @ sysm.M @ W, C=W.T @ sysm.C @ W, G=W.T @ sysm.G @ W, K=I, H=H)


def project_system(sysm: System, V) -> System:
    H = None if sysm.H is None else V.T @ sysm.H @ V
    return System(M=V.T @ sysm.M @ V, C=V.T @ sysm.C @ V, G=V.T @ sysm.G @ V, K=V.T @ sysm.K @ V, H=H)


def basis_dim(rotor: Rotor, solver: str) -> int:
    """Number of vectors a basis can have: one-plane DOFs (isotropic), else all DOFs less the
    attachment modes of the general path."""
    full = rotor.n_dof // 2 if solver_path(solver).one_plane else rotor.n_dof
    return full - len(attachment_dofs(rotor, solver))


def capacity(rotor: Rotor, solver: str, m: int) -> int:
    """Number of modes the reduced model of basis size m has (m + q reduced DOFs per plane on
    the isotropic path, each giving a forward and a backward mode; m + q [+ attachments]
    otherwise; `basis_spec`)."""
    size = sum(basis_spec(m)) + len(attachment_dofs(rotor, solver))
    return solver_path(solver).modes_per_dof * size


def max_size(rotor: Rotor, solver: str) -> int:
    """Largest usable int basis size m (m modes + m corrections) for this model and path."""
    return basis_dim(rotor, solver) // 2


def _doubled(rotor: Rotor, solver: str, m):
    """The richer basis an estimate compares with: (2m, 2q), capped at the model's size."""
    p, q = basis_spec(m)
    dim = basis_dim(rotor, solver)
    q2 = min(2 * q, dim // 2)
    p2 = min(max(2 * p, q2), dim - q2)
    if p2 < p:
        p2, q2 = p, min(q2, dim - p)
    return p2, q2


@partial(jax.jit, static_argnames=("solver",))
def rest_modes(rotor: Rotor, solver: str):
    """All rest modes Phi the bases of `rotor` are built from (one-plane for "isotropic"; with
    speed-dependent bearings, at `reference_rpm`).

    Computing them once and passing them to `reduced_factors` / `reduced_critical` avoids
    repeating the one full-size eigendecomposition a reduced analysis needs.
    """
    mats = model_matrices(rotor, solver)
    return _rest_modes(mats.K, mats.M)


def model_matrices(rotor: Rotor, solver: str):
    """The matrices the bases of `solver` are built from: one-plane `PlaneMatrices`
    (isotropic) or the full `System`; a speed-dependent rotor's at `reference_rpm`."""
    return solver_path(solver).matrices(rotor.at_speed(reference_rpm(rotor)))


def _basis_from_matrices(mats, solver: str, m, Phi, attach=None):
    """The basis the reduced model of size m projects on (`factors_from_matrices`): K-orthonormal
    on the isotropic and Hermitian paths, Euclidean-orthonormal on the general path."""
    path = solver_path(solver)
    if path.one_plane:
        return k_orthonormal(mats.K, plane_basis(mats, m, Phi, attach))
    if path.k_orthonormal_basis:
        return k_orthonormal(mats.K, system_basis(mats, m, attach, Phi))
    # Euclidean-orthonormal basis: reduced state vectors then have the full model's norms and
    # MACs, so Campbell tracking makes the same choices (an M-orthonormal basis changes the
    # metric and, near a veering of damped cross-coupled branches, the branch assignment)
    W, _ = jnp.linalg.qr(system_basis(mats, m, attach, Phi))
    return W


def factors_from_matrices(mats, solver: str, m, Phi, n_nodes: int, attach=None, rotor=None):
    """Eigen-solver factors of the reduced model of basis size m (`basis_spec`) from the model's
    matrices (`model_matrices`) and rest modes Phi; `attach`: DOFs that get attachment modes
    (`attachment_dofs`). With a speed-dependent `rotor`, `SpeedDependentFactors` on the basis
    (the tabulated bearings projected at every speed)."""
    path = solver_path(solver)
    W = _basis_from_matrices(mats, solver, m, Phi, attach)
    if rotor is not None and rotor.speed_dependent:
        return speed_dependent_factors(rotor, solver, W)
    if path.one_plane:
        return path.prepare(_project_plane_k(mats, W), n_nodes, W)
    if path.k_orthonormal_basis:
        return path.prepare(_project_system_k(mats, W), n_nodes, W)
    return path.prepare(project_system(mats, W), n_nodes, W)


@pytree_dataclass
class FrozenBasis:
    """A reduction basis held fixed while the model changes (`frozen_basis`): the `reduction` of
    `rotorjax.modes` that projects the model at hand on `vectors` (one-plane on the isotropic
    path, full-system otherwise) instead of rebuilding a basis from it.

    Projecting costs O(N^2 r) per model instead of a full-size rest-mode solve and its
    derivative. Its values and derivatives are the frozen basis's, so away from the model it was
    built from they are off to first order in the basis error: `rotorjax.identify` rebuilds the
    basis from every iterate's values (`jax.lax.stop_gradient`) and so uses the frozen basis only
    for its derivative, then checks the optimum against the full model.

    Fields: `vectors` (n, r), the basis; `size`, the basis size m it was built with
    (`basis_spec`; static), which analyses without a frozen-basis path (critical speeds)
    rebuild; `solver`, the solver path it was built for (static).
    """

    vectors: jax.Array
    size: object = static(default=None)
    solver: str = static(default=None)


def frozen_basis(rotor: Rotor, solver: str, m) -> FrozenBasis:
    """The basis of size m (`basis_spec`) of `rotor` (`reduced_factors` projects on the same), to
    hold fixed (`FrozenBasis`); jit-compatible."""
    mats = model_matrices(rotor, solver)
    return FrozenBasis(_basis_from_matrices(mats, solver, m, None, attachment_dofs(rotor, solver)), m, solver)


def check_frozen_basis(basis: FrozenBasis, rotor: Rotor, solver: str, count: int) -> None:
    """Raise `AnalysisError` unless `basis` fits `rotor` on `solver`'s path and gives `count` modes."""
    path = solver_path(solver)
    if basis.solver is not None and basis.solver != solver:
        raise AnalysisError(
            f"reduction: the frozen basis was built for the {basis.solver} path; this model takes the {solver} path"
        )
    rows = rotor.n_dof // 2 if path.one_plane else rotor.n_dof
    shape = tuple(jnp.shape(basis.vectors))
    if len(shape) != 2 or shape[0] != rows:
        raise AnalysisError(
            f"reduction: a frozen basis of shape {shape} does not fit this model ({rows} rows on the {solver} path)"
        )
    if path.modes_per_dof * shape[1] < count:
        raise AnalysisError(
            f"reduction: the frozen basis gives {path.modes_per_dof * shape[1]} modes on the {solver} path, "
            f"fewer than count={count}"
        )


def frozen_basis_factors(rotor: Rotor, solver: str, basis: FrozenBasis):
    """Eigen-solver factors of `rotor` (coefficients at the speed at hand) projected on a
    `FrozenBasis` (`check_frozen_basis`; the projected stiffness is the model's, not the identity)."""
    path = solver_path(solver)
    mats = path.matrices(rotor)
    V = basis.vectors
    reduced = project_plane(mats, V) if path.one_plane else project_system(mats, V)
    return path.prepare(reduced, rotor.n_nodes, V)


def reduced_factors(rotor: Rotor, solver: str, m, Phi=None):
    """Eigen-solver factors of the reduced model of basis size m (jit-compatible,
    differentiable)."""
    mats = model_matrices(rotor, solver)
    # Phi None: the basis solves for the rest modes it reads (`_columns`)
    return factors_from_matrices(mats, solver, m, Phi, rotor.n_nodes, attachment_dofs(rotor, solver), rotor)


def reduced_pair(rotor: Rotor, solver: str, m, Phi=None):
    """Factors of basis m and of the doubled basis its error is estimated against (`_doubled`),
    from one assembly and one set of rest modes (for analyses that estimate inside their
    compiled program)."""
    mats = model_matrices(rotor, solver)
    attach = attachment_dofs(rotor, solver)
    m2 = _doubled(rotor, solver, m)
    Phi = _rest_modes(mats.K, mats.M, max(_columns(m, attach), _columns(m2, attach))) if Phi is None else Phi
    f = factors_from_matrices(mats, solver, m, Phi, rotor.n_nodes, attach, rotor)
    f2 = None if m2 == basis_spec(m) else factors_from_matrices(mats, solver, m2, Phi, rotor.n_nodes, attach, rotor)
    return f, f2


def reduced_critical(rotor: Rotor, order, solver: str, m: int, Phi=None):
    """Critical speeds of the m-mode reduced model (undamped, like the full path)."""
    if solver_path(solver).one_plane:
        pm = isotropic_plane_system(rotor)
        return critical_plane(_project_plane_k(pm, k_orthonormal(pm.K, plane_basis(pm, m, Phi))), order)
    sysm = assemble(rotor)
    sysm = System(M=sysm.M, C=jnp.zeros_like(sysm.C), G=sysm.G, K=0.5 * (sysm.K + sysm.K.T))
    W = k_orthonormal(sysm.K, system_basis(sysm, m, None, Phi))
    return critical_system(_project_system_k(sysm, W), order, rotor.n_nodes, W)


@partial(jax.jit, static_argnames=("solver", "m", "count"))
def _check_frequencies(rotor, omegas, solver, m, count, Phi):
    f = reduced_factors(rotor, solver, m, Phi)
    return jax.vmap(lambda w: solve(f, w).omega_d[:count])(omegas)


@partial(jax.jit, static_argnames=("solver", "m", "count"))
def _check_critical(rotor, order, solver, m, count, Phi):
    return reduced_critical(rotor, order, solver, m, Phi).omega[:count]


def _relative_error(a, b):
    a, b = np.asarray(a), np.asarray(b)
    ok = np.isfinite(a) & np.isfinite(b) & (np.abs(b) > 0)
    both_inf = ~np.isfinite(a) & ~np.isfinite(b)
    if not np.all(ok | both_inf):
        return np.inf
    return float(np.max(np.abs(a[ok] - b[ok]) / np.abs(b[ok]), initial=0.0))


def estimate_error(rotor: Rotor, solver: str, m: int, count: int, check_rpm, *, order=None, Phi=None) -> float:
    """Estimated max relative error of the first `count` reduced frequencies (or critical
    speeds, when `order` is given) of basis size m (an int or an (m, q) pair), by comparison
    with the doubled basis (2m, 2q); 0 when the basis already spans the whole model."""
    m2 = _doubled(rotor, solver, m)
    if m2 == basis_spec(m):
        return 0.0
    Phi = rest_modes(rotor, solver) if Phi is None else Phi
    if order is not None:
        a = _check_critical(rotor, order, solver, m, count, Phi)
        b = _check_critical(rotor, order, solver, m2, count, Phi)
    else:
        om = jnp.asarray(check_rpm, dtype=float) * (np.pi / 30.0)
        a = _check_frequencies(rotor, om, solver, m, count, Phi)
        b = _check_frequencies(rotor, om, solver, m2, count, Phi)
    return _relative_error(a, b)


def size_ladder(rotor: Rotor, solver: str, count: int):
    """Basis sizes `choose_size` tries, smallest first.

    `count` reported modes need the gyroscopic corrections of the q0 rest modes they come from
    (isotropic: each plane mode gives a forward and a backward mode, q0 = ceil(count / 2);
    otherwise q0 = count, rounded up to whole x/y pairs) and a few more rest modes than that:
    on the ACWW model (m = 5, q = 3) is 2.7e-8 from the full model with a 16 x 16 pencil where
    (m = 3, q = 3) is 5e-6 and (m = 6, q = 6), 24 x 24, is 1e-11. Larger rungs correct every
    rest mode in the basis (m = q), for tolerances near the full model's own accuracy.
    """
    one_plane = solver_path(solver).one_plane
    if one_plane:
        q0, extra = -(-count // 2), 2
    else:
        q0, extra = 2 * (-(-count // 2)), 4
    dim = basis_dim(rotor, solver)
    c = count if one_plane else 2 * count
    rungs = [(q0 + extra, q0), (c, c), (2 * c, 2 * c), (4 * c, 4 * c)]
    # a rung is worth trying when its doubled comparison basis still fits in the model
    return [r if r[0] != r[1] else r[0] for r in rungs if 2 * (r[0] + r[1]) <= dim]


def choose_size(rotor: Rotor, solver: str, count: int, tol: float, check_rpm, *, order=None, Phi=None):
    """Smallest basis size (from `size_ladder`) whose estimated error is below `tol`.

    Returns:
        (m, estimated_error) with m an int or an (m, q) pair (`basis_spec`), or (None, error)
        when no reduced basis smaller than the full model reaches `tol` (the caller then uses
        the full model).
    """
    Phi = rest_modes(rotor, solver) if Phi is None else Phi
    if not tol > 0:
        raise AnalysisError(f"tolerance: must be > 0, got {tol!r}")
    err = np.inf
    for m in size_ladder(rotor, solver, count):
        err = estimate_error(rotor, solver, m, count, check_rpm, order=order, Phi=Phi)
        if err <= tol:
            return m, err
    return None, err


def check_speeds_for(rpm) -> np.ndarray:
    """Check speeds for the error estimate: both ends and three interior points of the grid."""
    rpm = np.asarray(rpm, dtype=float)
    lo, hi = float(np.min(rpm)), float(np.max(rpm))
    return np.unique(np.linspace(lo, hi, 5))
