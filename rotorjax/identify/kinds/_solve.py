"""Forced responses for response measurements: D(w) Q = F at many frequencies, exactly and fast.

Every beam element couples two neighbouring nodes, and disks and bearings act at one node, so
with the degrees of freedom ordered node by node (ux, rot_a, uy, rot_b: the four DOFs of the
global ordering of `rotorjax.assembly` that belong to one node) the dynamic stiffness
D(w) = K - w^2 M + i w C + i Omega w G is block tridiagonal with 4 x 4 blocks. `solve` runs
the block Thomas algorithm over the nodes (a `lax.scan`, each step one small batched solve for
all frequencies at once): O(nodes) instead of the O(N^3) dense LU per frequency, and exact
(no modal truncation). Housing DOFs border that system: the shaft part is solved for the loads
and for the housing couplings at once, then a Schur complement of the housing DOFs' size
(`is_bordered`). A model with couplings between distant nodes is solved densely; `is_bordered`
decides, once, on the concrete starting model.

Bearings with coefficient tables over speed enter with their coefficients at the spin speed
of each solve (the rotor speed of a run-up point, the test speed of an FRF), as in
`rotorjax.unbalance_response` and `rotorjax.frf`: the rest of the model is assembled once,
each tabulated bearing adds its blocks per speed.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ...assembly import assemble, complex_stiffness


def node_order(n_nodes: int, plane_size: int | None = None) -> np.ndarray:
    """The global indices of the shaft DOFs in node-by-node order (4 per node); `plane_size`
    (default 2 n_nodes, a model without housings) is the rotor's DOFs per plane."""
    n1 = 2 * n_nodes if plane_size is None else plane_size
    i = np.arange(n_nodes)
    return np.stack([2 * i, 2 * i + 1, n1 + 2 * i, n1 + 2 * i + 1], axis=1).reshape(-1)


def housing_order(rotor) -> np.ndarray:
    """The global indices of the housing DOFs (x of every housing, then y)."""
    n1, shaft = rotor.plane_size, 2 * rotor.n_nodes
    return np.concatenate([np.arange(shaft, n1), n1 + np.arange(shaft, n1)])


def is_block_tridiagonal(rotor) -> bool:
    """True when K, M, C and G of `rotor` are block tridiagonal node by node: a structural
    fact (no assembly), since beam elements couple neighbouring nodes and disks act at one;
    it holds when the model has no DOFs besides the shaft nodes' (no housings) and every
    support element acts at a single node (a bearing to the ground: its x and y)."""
    n1 = rotor.plane_size
    if n1 != 2 * rotor.n_nodes:
        return False
    return all(len({(d % n1) // 2 for d in s.dofs(rotor)}) == 1 for s in rotor.supports)


def is_bordered(rotor) -> bool:
    """True when `solve` can take the node-by-node path with the housing DOFs as a border: the
    shaft part is block tridiagonal and every support element touches at most one shaft node
    (a bearing to the ground or to a housing; a housing to the ground), and the bearings with
    speed tables are grounded. A model without housings is bordered when it is block
    tridiagonal."""
    n1, shaft = rotor.plane_size, 2 * rotor.n_nodes
    for sup in rotor.supports:
        dofs = sup.dofs(rotor)
        if len({(d % n1) // 2 for d in dofs if d % n1 < shaft}) > 1:
            return False
        if sup.is_speed_dependent and any(d % n1 >= shaft for d in dofs):
            return False
    return True


def _blocks(A, n):
    """Diagonal (n, 4, 4), lower (n-1, 4, 4: block (i+1, i)) and upper (n-1, 4, 4: (i, i+1))."""
    B = A.reshape(n, 4, n, 4).transpose(0, 2, 1, 3)
    i = jnp.arange(n)
    return B[i, i], B[i[1:], i[:-1]], B[i[:-1], i[1:]]


def _thomas(Dd, Dl, Du, F):
    """Block Thomas solve; Dd (n, S, 4, 4), Dl/Du (n-1, S, 4, 4), F (n, S, 4, R) -> X like F."""
    S = Dd.shape[1]
    R = F.shape[-1]
    zero44 = jnp.zeros((S, 4, 4), Dd.dtype)
    lower = jnp.concatenate([zero44[None], Dl], axis=0)  # block (i, i-1), zero for i = 0
    upper = jnp.concatenate([Du, zero44[None]], axis=0)  # block (i, i+1), zero for the last

    def forward(carry, inp):
        c_prev, y_prev = carry
        d, l, u, f = inp
        dm = d - l @ c_prev
        sol = jnp.linalg.solve(dm, jnp.concatenate([u, f - l @ y_prev], axis=-1))
        c, y = sol[..., :4], sol[..., 4:]
        return (c, y), (c, y)

    init = (zero44, jnp.zeros((S, 4, R), Dd.dtype))
    _, (c, y) = jax.lax.scan(forward, init, (Dd, lower, upper, F))

    def backward(x_next, inp):
        ci, yi = inp
        x = yi - ci @ x_next
        return x, x

    _, x = jax.lax.scan(backward, jnp.zeros((S, 4, R), Dd.dtype), (c, y), reverse=True)
    return x


def _split_tables(rotor):
    """(the rotor without its tabulated bearings, the tabulated bearings)."""
    return rotor.split_speed_dependent()


def _dynamic_stiffness(matrices, omega, spin):
    """D = K - w^2 M + i w (C + Omega G) of `matrices` (K, M, C, G), the one formula of every
    solve here (dense, bordered, node blocks); `omega` (excitation, rad/s) and `spin` (rad/s)
    broadcast against the matrices."""
    K, M, C, G = matrices
    return K - omega**2 * M + 1j * omega * (C + spin * G)


def solve(rotor, omega, spin, F, *, banded: bool = True):
    """Q (S, N, R) with (K - w^2 M + i w C + i spin w G) Q = F at each (w, spin); K and C with
    the tabulated bearings' coefficients at the speed `spin`.

    Arguments:
        rotor: the model (traced values welcome).
        omega: excitation frequencies (rad/s), (S,).
        spin: rotor speeds (rad/s), (S,) (omega for a synchronous unbalance response).
        F: right-hand sides (S, N, R) complex, global DOF ordering.
        banded: use the node-by-node solve (see `is_bordered`).
    """
    rest, tables = _split_tables(rotor)
    s = assemble(rest)
    Kc = complex_stiffness(s)  # K + i H: a loss factor's hysteretic part
    rpm = spin * (30.0 / np.pi)
    # per tabulated bearing: its global DOFs and (S, d, d) stiffness and damping at the spin speeds
    extra = [(np.asarray(b.dofs(rotor)), b.stiffness(rpm), b.damping(rpm)) for b in tables]
    if not banded:
        D = _dynamic_stiffness((Kc[None], s.M[None], s.C[None], s.G[None]), omega[:, None, None], spin[:, None, None])
        for d, k, c in extra:
            D = D.at[:, d[:, None], d[None, :]].add(k + 1j * omega[:, None, None] * c)
        return jnp.linalg.solve(D, F)
    n = rotor.n_nodes
    p = node_order(n, rotor.plane_size)
    mats = [_blocks(A[jnp.ix_(p, p)].astype(complex), n) for A in (Kc, s.M, s.C, s.G)]
    h = housing_order(rotor)

    def dynamic(rows, cols):  # (S, len(rows), len(cols)) of D(w) from the assembled matrices
        parts = tuple(A[jnp.ix_(rows, cols)].astype(complex)[None] for A in (Kc, s.M, s.C, s.G))
        return _dynamic_stiffness(parts, omega[:, None, None], spin[:, None, None])

    def combine(k):  # k = 0 diagonal, 1 lower, 2 upper: (n or n-1, S, 4, 4)
        parts = tuple(m[k][:, None] for m in mats)
        return _dynamic_stiffness(parts, omega[None, :, None, None], spin[None, :, None, None])

    diag = combine(0)
    for b, (_, k, c) in zip(tables, extra):
        # a bearing to the ground acts on its node's ux and uy: entries (0, 2) of the node's block
        block = jnp.zeros((omega.shape[0], 4, 4), complex).at[:, 0::2, 0::2].set(k + 1j * omega[:, None, None] * c)
        diag = diag.at[b.node].add(block)
    S, R = F.shape[0], F.shape[-1]
    rhs = F[:, p, :]
    if len(h):
        # the housing DOFs border the block-tridiagonal shaft part T: [[T, B], [C, E]]; T is
        # solved for the loads and for B's columns at once, then the small Schur complement
        B, Cb, E = dynamic(p, h), dynamic(h, p), dynamic(h, h)
        rhs = jnp.concatenate([rhs, B], axis=-1)
    cols = rhs.shape[-1]
    X = _thomas(diag, combine(1), combine(2), rhs.reshape(S, n, 4, cols).transpose(1, 0, 2, 3))
    X = X.transpose(1, 0, 2, 3).reshape(S, 4 * n, cols)
    Q = jnp.zeros((S, rotor.n_dof, R), X.dtype)
    if len(h):
        XF, XB = X[..., :R], X[..., R:]
        y = jnp.linalg.solve(E - Cb @ XB, F[:, h, :] - Cb @ XF)
        return Q.at[:, p, :].set(XF - XB @ y).at[:, h, :].set(y)
    return Q.at[:, p, :].set(X)


__all__ = ["housing_order", "is_block_tridiagonal", "is_bordered", "node_order", "solve"]
