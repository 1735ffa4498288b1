"""The forced-response kernel: D(w, Omega) Q = F at many excitation frequencies w and spin
speeds Omega, exact (no modal truncation) and O(nodes) per frequency where the structure
allows it, with

    D(w, Omega) = K(Omega) - w^2 M + i w (C(Omega) + Omega G)

in the global DOF ordering of `rotorjax.assembly` (K and C with the speed-tabulated bearings'
coefficients at the spin speed Omega). Every forced response of the package is solved here:
`rotorjax.unbalance_response` (w = Omega), `rotorjax.frf` (w swept at a fixed Omega),
`rotorjax.separation_margins` (the run-up curve and its derivatives in Omega) and the
identification kinds that predict forced responses (run-up curves, transfer functions and
run-up peaks), so that a fix or a faster solve here reaches all of them.

Where it sits: a module of its own at the assembly layer, beside `rotorjax.assembly` (which
builds the matrices; this solves with them) and below `rotorjax.eigen`. It imports only
`rotorjax.model` and `rotorjax.assembly`, so that `rotorjax.analyses` and `rotorjax.identify`
both use it without importing each other, and it stays out of `assembly` because a solver
with its own layouts and factorisations is not assembly.

Use::

    fs = forced_system(rotor)          # assembled once, in the solve's layout
    op = fs.operator(omega, spin)      # D at each (omega[s], spin[s]): `Banded` or `Dense`
    Q = op.solve(F)                    # F, Q: (S, N, R)
    lu = op.factor()                   # several right-hand sides in turn: lu.solve(F1), ...
    op.matvec(Q)                       # D Q
    jax.jacfwd(lambda w: fs.operator(w, w))(w)   # dD/dw, as an operator of the same form

(an operator is linear in the matrices, so its derivatives in w and Omega are operators of the
same form, and `matvec` applies them); `solve(rotor, omega, spin, F)` does it in one call, and
`synchronous_derivatives` gives an unbalance response with its first two speed derivatives
(one factorisation; the run-up peaks' Newton steps).

Structure. Every beam element couples two neighbouring nodes and disks and bearings act at
one node, so with the shaft DOFs ordered node by node (ux, rot_a, uy, rot_b: the four DOFs of
one node in the global ordering) the shaft part of D is block tridiagonal with 4 x 4 blocks.
`Banded.solve` runs the block Thomas algorithm over the nodes (a `lax.scan`; each step one
batched 4 x 4 LU for all frequencies at once), O(nodes) instead of the O(N^3) dense LU per
frequency. Housing DOFs border that system: the shaft part is solved for the loads and for
the housing couplings at once, then a Schur complement of the housing DOFs' size. A model
whose supports couple distant shaft nodes, or with a speed table on a bearing into a housing,
is solved densely (`Dense`, batched LU); `is_bordered` decides from the model's structure
alone (static, so it holds for traced values too). The block elimination pivots inside each
4 x 4 block only: the pivot block of node i is singular where the structure of nodes 0..i,
the others held fixed, resonates exactly at w (never, with damping there), so near such a
frequency it could lose accuracy that a dense pivoted LU keeps; the tests check its backward
error against the dense solve through the resonances of the example machines (a few unit
roundoffs, as scipy's own LU).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np
from jax.typing import ArrayLike

from ._pytree import pytree_dataclass, static
from .assembly import System, assemble
from .model import Rotor


# ---------------------------------------------------------------------------------------
# structure
def node_order(n_nodes: int, plane_size: int | None = None) -> np.ndarray:
    """The global indices of the shaft DOFs in node-by-node order (4 per node); `plane_size`
    (default 2 n_nodes, a model without housings) is the rotor's DOFs per plane."""
    n1 = 2 * n_nodes if plane_size is None else plane_size
    i = np.arange(n_nodes)
    return np.stack([2 * i, 2 * i + 1, n1 + 2 * i, n1 + 2 * i + 1], axis=1).reshape(-1)


def _border_order(n_nodes: int, plane_size: int) -> np.ndarray:
    shaft = 2 * n_nodes
    return np.concatenate([np.arange(shaft, plane_size), plane_size + np.arange(shaft, plane_size)])


def housing_order(rotor: Rotor) -> np.ndarray:
    """The global indices of the housing DOFs (x of every housing, then y)."""
    return _border_order(rotor.n_nodes, rotor.plane_size)


def _layout(n_nodes: int, plane_size: int) -> tuple:
    """(shaft DOFs node by node, housing DOFs, the inverse of their concatenation)."""
    p, h = node_order(n_nodes, plane_size), _border_order(n_nodes, plane_size)
    return p, h, np.argsort(np.concatenate([p, h]))


def is_block_tridiagonal(rotor: Rotor) -> bool:
    """True when K, M, C and G of `rotor` are block tridiagonal node by node: a structural
    fact (no assembly), since beam elements couple neighbouring nodes and disks act at one;
    it holds when the model has no DOFs besides the shaft nodes' (no housings) and every
    support element acts at a single node (a bearing to the ground: its x and y)."""
    n1 = rotor.plane_size
    if n1 != 2 * rotor.n_nodes:
        return False
    return all(len({(d % n1) // 2 for d in s.dofs(rotor)}) == 1 for s in rotor.supports)


def is_bordered(rotor: Rotor) -> bool:
    """True when the node-by-node solve applies with the housing DOFs as a border: every
    support element touches at most one shaft node (a bearing to the ground or to a housing;
    a housing to the ground) and the bearings with speed tables are grounded. A model without
    housings is bordered when it is block tridiagonal."""
    n1, shaft = rotor.plane_size, 2 * rotor.n_nodes
    for sup in rotor.supports:
        dofs = sup.dofs(rotor)
        if len({(d % n1) // 2 for d in dofs if d % n1 < shaft}) > 1:
            return False
        if sup.is_speed_dependent and any(d % n1 >= shaft for d in dofs):
            return False
    return True


# ---------------------------------------------------------------------------------------
# the block-tridiagonal elimination, node by node (the leading axis of every array: nodes)
def _forward(d, l, u, f, keep: bool = False):
    """Forward elimination: d (n, S, 4, 4) diagonal blocks, l (n, S, 4, 4) block (i, i-1)
    (zero for i = 0), u (n, S, 4, 4) block (i, i+1) (zero for the last), f (n, S, 4, R).
    Returns the pivot blocks' LU factors (with `keep`, else None), C_i = P_i^-1 u_i and
    y_i = P_i^-1 (f_i - l_i y_i-1), P_i = d_i - l_i C_i-1 the pivot block."""
    S, R = d.shape[1], f.shape[-1]

    def step(carry, inp):
        c_prev, y_prev = carry
        di, li, ui, fi = inp
        pivot, rhs = di - li @ c_prev, jnp.concatenate([ui, fi - li @ y_prev], axis=-1)
        # one-shot: jnp.linalg.solve (less to compile, and its derivative reuses the factors)
        lu = jsl.lu_factor(pivot) if keep else None
        sol = jsl.lu_solve(lu, rhs) if keep else jnp.linalg.solve(pivot, rhs)
        c, y = sol[..., :4], sol[..., 4:]
        return (c, y), (lu, c, y)

    init = (jnp.zeros((S, 4, 4), d.dtype), jnp.zeros((S, 4, R), d.dtype))
    _, (lu, c, y) = jax.lax.scan(step, init, (d, l, u, f))
    return lu, c, y


def _substitute(lu, l, f):
    """Forward substitution with the pivot blocks' factors of `_forward`: y (n, S, 4, R)."""

    def step(y_prev, inp):
        lui, li, fi = inp
        y = jsl.lu_solve(lui, fi - li @ y_prev)
        return y, y

    S, R = f.shape[1], f.shape[-1]
    _, y = jax.lax.scan(step, jnp.zeros((S, 4, R), f.dtype), (lu, l, f))
    return y


def _backward(c, y):
    """Back substitution x_i = y_i - C_i x_i+1: x (n, S, 4, R)."""

    def step(x_next, inp):
        ci, yi = inp
        x = yi - ci @ x_next
        return x, x

    _, x = jax.lax.scan(step, jnp.zeros_like(y[0]), (c, y), reverse=True)
    return x


def _to_nodes(X):
    """(S, 4n, R) in node order -> (n, S, 4, R)."""
    S, R = X.shape[0], X.shape[-1]
    return jnp.moveaxis(X.reshape(S, X.shape[1] // 4, 4, R), 1, 0)


def _from_nodes(x):
    """(n, S, 4, R) -> (S, 4n, R)."""
    n, S, _, R = x.shape
    return jnp.moveaxis(x, 0, 1).reshape(S, 4 * n, R)


# ---------------------------------------------------------------------------------------
# operators: D at S points (a leading axis S on every array; 1 for a matrix of the model)
@pytree_dataclass
class Banded:
    """D in node blocks, the housing DOFs as a border [[T, right], [below, corner]], T block
    tridiagonal: `diag` (S, n, 4, 4), `lower` (S, n-1, 4, 4) block (i+1, i), `upper`
    (S, n-1, 4, 4) block (i, i+1), `right` (S, 4n, H), `below` (S, H, 4n), `corner` (S, H, H)
    (H housing DOFs, `housing_order`; node-by-node order of the shaft DOFs, `node_order`)."""

    diag: jax.Array
    lower: jax.Array
    upper: jax.Array
    right: jax.Array
    below: jax.Array
    corner: jax.Array
    plane_size: int = static()

    @classmethod
    def of(cls, A: ArrayLike, n_nodes: int, plane_size: int) -> Banded:
        """The (N, N) matrix A (global ordering) in this form (S = 1)."""
        p, h, _ = _layout(n_nodes, plane_size)
        A = jnp.asarray(A)
        T = A[np.ix_(p, p)].reshape(n_nodes, 4, n_nodes, 4).transpose(0, 2, 1, 3)
        i = np.arange(n_nodes)
        parts = (T[i, i], T[i[1:], i[:-1]], T[i[:-1], i[1:]], A[np.ix_(p, h)], A[np.ix_(h, p)], A[np.ix_(h, h)])
        return cls(*(x[None] for x in parts), plane_size=plane_size)

    @property
    def n_nodes(self) -> int:
        return self.diag.shape[1]

    def _split(self, F):
        """F (S, N, R) global -> (shaft rows node by node (n, S, 4, R), housing rows (S, H, R))."""
        p, h, _ = _layout(self.n_nodes, self.plane_size)
        F = jnp.broadcast_to(F, (self.diag.shape[0], *F.shape[1:]))
        return _to_nodes(F[:, p, :]), F[:, h, :]

    def _join(self, xs, xh):
        _, _, inverse = _layout(self.n_nodes, self.plane_size)
        return jnp.concatenate([_from_nodes(xs), xh], axis=1)[:, inverse, :]

    def _bands(self):
        """(d, l, u) with the nodes leading, l and u padded to n blocks (zero at the ends)."""
        d, l, u = (jnp.moveaxis(x, 1, 0) for x in (self.diag, self.lower, self.upper))
        z = jnp.zeros_like(d[:1])
        return d, jnp.concatenate([z, l]), jnp.concatenate([u, z])

    def _unborder(self, X, fh, solve_schur):
        """The border step: from X = T^-1 [F_shaft, right] (S, 4n, R + H) and the housing rows
        fh (S, H, R) of F to Q (S, N, R); `solve_schur(XB, b)` solves with the Schur complement
        corner - below XB."""
        H = fh.shape[1]
        if not H:
            return self._join(_to_nodes(X), fh)
        R = X.shape[-1] - H
        XF, XB = X[..., :R], X[..., R:]
        y = solve_schur(XB, fh - self.below @ XF)
        return self._join(_to_nodes(XF - XB @ y), y)

    def solve(self, F: ArrayLike) -> jax.Array:
        """Q (S, N, R) with D Q = F, F (S, N, R) (broadcast over S): one elimination pass."""
        fs, fh = self._split(jnp.asarray(F, dtype=complex))
        d, l, u = self._bands()
        rhs = jnp.concatenate([fs, _to_nodes(self.right)], axis=-1) if fh.shape[1] else fs
        _, c, y = _forward(d, l, u, rhs)
        X = _from_nodes(_backward(c, y))
        return self._unborder(X, fh, lambda XB, b: jnp.linalg.solve(self.corner - self.below @ XB, b))

    def factor(self) -> BandedLU:
        """The factors of D, for several right-hand sides in turn (`BandedLU.solve`)."""
        d, l, u = self._bands()
        lu, c, y = _forward(d, l, u, _to_nodes(self.right), keep=True)
        XB = _from_nodes(_backward(c, y))
        schur = jsl.lu_factor(self.corner - self.below @ XB) if self.corner.shape[-1] else None
        return BandedLU(op=self, lu=lu, l=l, c=c, XB=XB, schur=schur)

    def matvec(self, Q: ArrayLike) -> jax.Array:
        """D Q, Q (S, N, R) global -> (S, N, R)."""
        qs, qh = self._split(jnp.asarray(Q))
        q = jnp.moveaxis(qs, 0, 1)  # (S, n, 4, R)
        t = self.diag @ q
        t = t.at[:, 1:].add(self.lower @ q[:, :-1]).at[:, :-1].add(self.upper @ q[:, 1:])
        shaft = _from_nodes(qs)
        ts = _from_nodes(jnp.moveaxis(t, 1, 0)) + self.right @ qh
        return self._join(_to_nodes(ts), self.below @ shaft + self.corner @ qh)


@pytree_dataclass
class BandedLU:
    """The factors of a `Banded` D (`Banded.factor`)."""

    op: Banded
    lu: Any
    l: jax.Array
    c: jax.Array
    XB: jax.Array
    schur: Any

    def solve(self, F: ArrayLike) -> jax.Array:
        """Q (S, N, R) with D Q = F."""
        fs, fh = self.op._split(jnp.asarray(F, dtype=complex))
        X = _from_nodes(_backward(self.c, _substitute(self.lu, self.l, fs)))
        if fh.shape[1]:
            X = jnp.concatenate([X, self.XB], axis=-1)
        return self.op._unborder(X, fh, lambda _, b: jsl.lu_solve(self.schur, b))


@pytree_dataclass
class Dense:
    """D as dense matrices, `D` (S, N, N)."""

    D: jax.Array

    @classmethod
    def of(cls, A: ArrayLike, n_nodes: int, plane_size: int) -> Dense:
        return cls(jnp.asarray(A)[None])

    def solve(self, F: ArrayLike) -> jax.Array:
        """Q (S, N, R) with D Q = F (batched pivoted LU)."""
        return jnp.linalg.solve(self.D, jnp.broadcast_to(F, (self.D.shape[0], *jnp.shape(F)[1:])))

    def factor(self) -> DenseLU:
        return DenseLU(jsl.lu_factor(self.D))

    def matvec(self, Q: ArrayLike) -> jax.Array:
        return self.D @ Q


@pytree_dataclass
class DenseLU:
    """The factors of a `Dense` D."""

    lu: Any

    def solve(self, F: ArrayLike) -> jax.Array:
        return jsl.lu_solve(self.lu, jnp.broadcast_to(F, (self.lu[0].shape[0], *jnp.shape(F)[1:])))


# ---------------------------------------------------------------------------------------
def _dynamic_stiffness(K, M, C, G, omega, spin):
    """K - w^2 M + i w (C + Omega G): the one formula of every forced response; `omega` and
    `spin` (S,) against arrays with a leading axis S (or 1)."""
    shape = (-1,) + (1,) * (K.ndim - 1)
    w, s = jnp.reshape(omega, shape), jnp.reshape(spin, shape)
    return K - w**2 * M + 1j * w * (C + s * G)


@pytree_dataclass
class ForcedSystem:
    """A rotor's K, M, C, G (without its speed-tabulated bearings) in the solve's layout
    (`parts`: four `Banded` or four `Dense` with S = 1) and those bearings (`tables`), whose
    blocks are added at each spin speed; built by `forced_system`."""

    parts: tuple
    tables: tuple
    table_dofs: tuple = static()
    n_nodes: int = static()
    plane_size: int = static()

    @property
    def banded(self) -> bool:
        return isinstance(self.parts[0], Banded)

    def operator(self, omega: ArrayLike, spin: ArrayLike) -> Banded | Dense:
        """D(omega[s], spin[s]) for every s: excitation frequencies and spin speeds (rad/s),
        broadcast against each other to (S,)."""
        omega, spin = jnp.broadcast_arrays(jnp.atleast_1d(omega), jnp.atleast_1d(spin))
        D = jax.tree.map(lambda *m: _dynamic_stiffness(*m, omega, spin), *self.parts)
        if not self.tables:
            return D
        rpm = spin * (30.0 / np.pi)
        _, _, inverse = _layout(self.n_nodes, self.plane_size)
        for b, dofs in zip(self.tables, self.table_dofs):
            block = b.stiffness(rpm) + 1j * omega[:, None, None] * b.damping(rpm)  # (S, d, d)
            if self.banded:  # a grounded bearing: its node's ux and uy
                at = inverse[np.asarray(dofs)]
                node, local = int(at[0]) // 4, at % 4
                D = dataclasses.replace(D, diag=D.diag.at[:, node, local[:, None], local[None, :]].add(block))
            else:
                d = np.asarray(dofs)
                D = dataclasses.replace(D, D=D.D.at[:, d[:, None], d[None, :]].add(block))
        return D


def forced_system(rotor: Rotor, *, banded: bool | None = None, system: System | None = None) -> ForcedSystem:
    """The `ForcedSystem` of `rotor` (traced values welcome).

    Arguments:
        rotor: the model.
        banded: the node-by-node solve (default: where `is_bordered`), or the dense one.
        system: `assemble(rotor)` when the caller has it (used for a rotor without speed
            tables only).
    """
    tables = tuple(b for b in rotor.bearings if b.is_speed_dependent)
    if tables or system is None:
        rest = rotor.replace(bearings=tuple(b for b in rotor.bearings if not b.is_speed_dependent))
        system = assemble(rest)
    if banded is None:
        banded = is_bordered(rotor)
    elif banded and not is_bordered(rotor):
        raise ValueError("banded: this model's supports do not allow the node-by-node solve (is_bordered)")
    form = Banded if banded else Dense
    parts = tuple(form.of(A, rotor.n_nodes, rotor.plane_size) for A in (system.K, system.M, system.C, system.G))
    return ForcedSystem(
        parts=parts,
        tables=tables,
        table_dofs=tuple(tuple(b.dofs(rotor)) for b in tables),
        n_nodes=rotor.n_nodes,
        plane_size=rotor.plane_size,
    )


def synchronous_derivatives(fs: ForcedSystem, omega: ArrayLike, U: ArrayLike) -> tuple:
    """Q, dQ/dOmega and d^2Q/dOmega^2 of the synchronous response D(Omega, Omega) Q = Omega^2 U
    (an unbalance run-up) at the speeds `omega` (rad/s, (S,)), U (N,) complex: each (S, N).

    One factorisation of D per speed and the derivatives of D Q = Omega^2 U, Q' = D^-1 (2
    Omega U - D' Q), Q'' = D^-1 (2 U - 2 D' Q' - D'' Q), with D' and D'' (speed tables
    included) by forward mode of `ForcedSystem.operator`.
    """
    omega = jnp.atleast_1d(jnp.asarray(omega, dtype=float))
    ones = jnp.ones_like(omega)
    op = lambda w: fs.operator(w, w)
    D, D1 = jax.jvp(op, (omega,), (ones,))
    D2 = jax.jvp(lambda w: jax.jvp(op, (w,), (ones,))[1], (omega,), (ones,))[1]
    lu = D.factor()
    w, U = omega[:, None, None], jnp.asarray(U, dtype=complex)[None, :, None]
    Q = lu.solve(w**2 * U)
    Q1 = lu.solve(2.0 * w * U - D1.matvec(Q))
    Q2 = lu.solve(2.0 * U - 2.0 * D1.matvec(Q1) - D2.matvec(Q))
    return Q[..., 0], Q1[..., 0], Q2[..., 0]


def solve(rotor: Rotor, omega: ArrayLike, spin: ArrayLike, F: ArrayLike, *, banded: bool | None = None) -> jax.Array:
    """Q (S, N, R) with (K - w^2 M + i w C + i spin w G) Q = F at each (w, spin); K and C with
    the tabulated bearings' coefficients at the speed `spin`.

    Arguments:
        rotor: the model (traced values welcome).
        omega: excitation frequencies (rad/s), (S,).
        spin: rotor speeds (rad/s), (S,) (omega for a synchronous unbalance response).
        F: right-hand sides (S, N, R) complex, global DOF ordering.
        banded: as for `forced_system`.
    """
    return forced_system(rotor, banded=banded).operator(omega, spin).solve(F)


__all__ = [
    "Banded",
    "BandedLU",
    "Dense",
    "DenseLU",
    "ForcedSystem",
    "forced_system",
    "housing_order",
    "is_block_tridiagonal",
    "is_bordered",
    "node_order",
    "solve",
    "synchronous_derivatives",
]
