"""Forced responses for response measurements: D(w) Q = F at many frequencies, exactly and fast.

Every beam element couples two neighbouring nodes, and disks and bearings act at one node, so
with the degrees of freedom ordered node by node (ux, rot_a, uy, rot_b: the four DOFs of the
global ordering of `rotorjax.assembly` that belong to one node) the dynamic stiffness
D(w) = K - w^2 M + i w C + i Omega w G is block tridiagonal with 4 x 4 blocks. `solve` runs
the block Thomas algorithm over the nodes (a `lax.scan`, each step one small batched solve for
all frequencies at once): O(nodes) instead of the O(N^3) dense LU per frequency, and exact
(no modal truncation). A model whose matrices are not block tridiagonal in that ordering (a
support element with its own DOFs, a coupling between distant nodes) is solved densely;
`is_block_tridiagonal` decides, once, on the concrete starting model.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ...assembly import assemble


def node_order(n_nodes: int) -> np.ndarray:
    """Permutation of the global DOFs into node-by-node order (4 per node)."""
    n1 = 2 * n_nodes
    i = np.arange(n_nodes)
    return np.stack([2 * i, 2 * i + 1, n1 + 2 * i, n1 + 2 * i + 1], axis=1).reshape(-1)


def is_block_tridiagonal(rotor) -> bool:
    """True when K, M, C and G of the concrete `rotor` are block tridiagonal node by node
    (a structural check: entries outside the band are exactly zero)."""
    if rotor.n_dof != 4 * rotor.n_nodes:
        return False
    s = assemble(rotor)
    p = node_order(rotor.n_nodes)
    node = np.arange(rotor.n_dof) // 4
    outside = np.abs(node[:, None] - node[None, :]) > 1
    for A in (s.K, s.M, s.C, s.G):
        A = np.asarray(A)[np.ix_(p, p)]
        if np.any(A[outside] != 0):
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


def solve(rotor, omega, spin, F, *, banded: bool = True):
    """Q (S, N, R) with (K - w^2 M + i w C + i spin w G) Q = F at each (w, spin).

    Arguments:
        rotor: the model (traced values welcome).
        omega: excitation frequencies (rad/s), (S,).
        spin: rotor speeds (rad/s), (S,) (omega for a synchronous unbalance response).
        F: right-hand sides (S, N, R) complex, global DOF ordering.
        banded: use the block-tridiagonal solve (see `is_block_tridiagonal`).
    """
    s = assemble(rotor)
    if not banded:
        D = (
            s.K[None]
            - (omega**2)[:, None, None] * s.M[None]
            + 1j * omega[:, None, None] * s.C[None]
            + 1j * (spin * omega)[:, None, None] * s.G[None]
        )
        return jnp.linalg.solve(D, F)
    n = rotor.n_nodes
    p = node_order(n)
    mats = [_blocks(A[jnp.ix_(p, p)].astype(complex), n) for A in (s.K, s.M, s.C, s.G)]
    w2 = (omega**2)[None, :, None, None]
    w1 = omega[None, :, None, None]
    ws = (spin * omega)[None, :, None, None]

    def combine(k):  # k = 0 diagonal, 1 lower, 2 upper: (n or n-1, S, 4, 4)
        K, M, C, G = (m[k][:, None] for m in mats)
        return K - w2 * M + 1j * w1 * C + 1j * ws * G

    Fp = F[:, p, :].reshape(F.shape[0], n, 4, F.shape[-1]).transpose(1, 0, 2, 3)
    X = _thomas(combine(0), combine(1), combine(2), Fp)  # (n, S, 4, R)
    X = X.transpose(1, 0, 2, 3).reshape(F.shape[0], 4 * n, F.shape[-1])
    inv = np.argsort(p)
    return X[:, inv, :]


__all__ = ["is_block_tridiagonal", "node_order", "solve"]
