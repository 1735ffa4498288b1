"""The forced-response kernel: D(w, Omega) Q = F at many excitation frequencies w and spin
speeds Omega, exact (no modal truncation), O(nodes) per frequency where the structure allows,
with the dynamic stiffness (`dynamic_stiffness`, the one formula of every forced response)

    D(w, Omega) = K + i H - w^2 M + i w (C + Omega G)

in the global DOF ordering of `rotorjax.assembly` (K + i H: `complex_stiffness`, H the loss
stiffness of supports with a loss factor; K, C and H with the speed-tabulated supports'
coefficients at the spin speed Omega). Every forced response of the package is solved here:
`rotorjax.unbalance_response` (w = Omega), `rotorjax.frf` (w swept at a fixed Omega),
`rotorjax.separation_margins` (the run-up curve and its speed derivatives), and the
identification's run-up curves, transfer functions and run-up peaks.

Where it sits: beside `rotorjax.assembly` (which builds the matrices; this solves with them),
importing only `rotorjax.model` and `rotorjax.assembly`, so that `rotorjax.analyses` and
`rotorjax.identify` both use it without importing each other.

Use::

    fs = forced_system(rotor)          # assembled once, in the solve's layout
    op = fs.operator(omega, spin)      # D at each (omega[s], spin[s]): `Banded` or `Dense`
    Q = op.solve(F)                    # F, Q: (S, N, R)
    Q, Q1, Q2 = synchronous_derivatives(fs, omega, U)   # D(w, w) Q = w^2 U and d/dw, d2/dw2

`solve(rotor, omega, spin, F)` does the first three in one call.

Structure. Every beam element couples two neighbouring nodes and disks and bearings act at
one node, so with the shaft DOFs ordered node by node (ux, rot_a, uy, rot_b) the shaft part of
D is block tridiagonal with 4 x 4 blocks. `Banded.solve` runs the block Thomas algorithm over
the nodes (a `lax.scan`; each step one batched 4 x 4 solve for all frequencies at once),
O(nodes) instead of the O(N^3) dense LU per frequency. Housing DOFs border that system: the
shaft part is solved for the loads and for the housing couplings at once, then a Schur
complement of the housing DOFs' size. The path is picked from static facts alone (so it
holds for traced values): the model's structure and the number of points S solved at once
(`ForcedSystem.uses_banded`). The block path needs `is_bordered` (every support touches at
most one shaft node; speed tables only on grounded elements) and pays where there is work to
save: from `BANDED_MIN_NODES` shaft nodes at `BANDED_MIN_POINTS` or more points (a speed grid,
an FRF), from `BANDED_MIN_NODES_ONE` at fewer (a Newton step at one speed, where a dense LU of
a small model is faster and compiles to less). The block elimination pivots inside each 4 x 4
block only; the tests check its backward error against scipy's pivoted LU through the
resonances of the example machines.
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
from .assembly import System, assemble, complex_stiffness
from .model import Rotor

#: the default path (`ForcedSystem.uses_banded`): node by node from this many shaft nodes when
#: solving at `BANDED_MIN_POINTS` or more points at once, from `BANDED_MIN_NODES_ONE` below
#: that (a batched dense LU of a few points is faster up to there, and compiles to less);
#: measured: benchmarks/results/unbalance_response_speeds.json, "crossover"
BANDED_MIN_NODES = 8
BANDED_MIN_POINTS = 16
BANDED_MIN_NODES_ONE = 40


def dynamic_stiffness(K, M, C, G, omega, spin):
    """K - w^2 M + i w (C + Omega G): the one formula of every forced response (K complex,
    K + i H, where there is a loss factor); `omega` and `spin` broadcast against the matrices."""
    return K - omega**2 * M + 1j * omega * (C + spin * G)


# ---------------------------------------------------------------------------------------
# structure
def node_order(n_nodes: int, plane_size: int | None = None) -> np.ndarray:
    """The global indices of the shaft DOFs in node-by-node order (4 per node); `plane_size`
    (default 2 n_nodes, a model without housings) is the rotor's DOFs per plane."""
    n1 = 2 * n_nodes if plane_size is None else plane_size
    i = np.arange(n_nodes)
    return np.stack([2 * i, 2 * i + 1, n1 + 2 * i, n1 + 2 * i + 1], axis=1).reshape(-1)


def housing_order(rotor: Rotor) -> np.ndarray:
    """The global indices of the housing DOFs (x of every housing, then y)."""
    n1, shaft = rotor.plane_size, 2 * rotor.n_nodes
    return np.concatenate([np.arange(shaft, n1), n1 + np.arange(shaft, n1)])


def is_block_tridiagonal(rotor: Rotor) -> bool:
    """True when K, M, C and G of `rotor` are block tridiagonal node by node: no DOFs besides
    the shaft nodes' (no housings) and every support element acts at a single node."""
    n1 = rotor.plane_size
    if n1 != 2 * rotor.n_nodes:
        return False
    return all(len({(d % n1) // 2 for d in s.dofs(rotor)}) == 1 for s in rotor.supports)


def is_bordered(rotor: Rotor) -> bool:
    """True when the node-by-node solve applies with the housing DOFs as a border: every
    support element touches at most one shaft node (a bearing to the ground or to a housing; a
    housing to the ground) and the speed-dependent ones are grounded."""
    n1, shaft = rotor.plane_size, 2 * rotor.n_nodes
    for sup in rotor.supports:
        dofs = sup.dofs(rotor)
        if len({(d % n1) // 2 for d in dofs if d % n1 < shaft}) > 1:
            return False
        if sup.is_speed_dependent and any(d % n1 >= shaft for d in dofs):
            return False
    return True


def _take(X, axis: int, n_nodes: int, plane_size: int) -> tuple:
    """X's entries along `axis` (global ordering) split into the shaft DOFs node by node (4 n)
    and the housing DOFs, as `node_order` and `housing_order` index them, by slices and
    reshapes (no gather)."""
    X = jnp.moveaxis(X, axis, -1)
    n2, lead = 2 * n_nodes, X.shape[:-1]
    a = X[..., :n2].reshape(*lead, n_nodes, 1, 2)
    b = X[..., plane_size : plane_size + n2].reshape(*lead, n_nodes, 1, 2)
    shaft = jnp.concatenate([a, b], axis=-2).reshape(*lead, 2 * n2)
    house = jnp.concatenate([X[..., n2:plane_size], X[..., plane_size + n2 :]], axis=-1)
    return jnp.moveaxis(shaft, -1, axis), jnp.moveaxis(house, -1, axis)


def _put(shaft, house, axis: int, plane_size: int):
    """The inverse of `_take`: the global ordering along `axis` from its two parts."""
    shaft, house = jnp.moveaxis(shaft, axis, -1), jnp.moveaxis(house, axis, -1)
    lead, n_nodes, H = shaft.shape[:-1], shaft.shape[-1] // 4, house.shape[-1] // 2
    planes = shaft.reshape(*lead, n_nodes, 2, 2)
    a, b = (planes[..., k, :].reshape(*lead, 2 * n_nodes) for k in (0, 1))
    return jnp.moveaxis(jnp.concatenate([a, house[..., :H], b, house[..., H:]], axis=-1), -1, axis)


# ---------------------------------------------------------------------------------------
# the block-tridiagonal elimination, node by node (the leading axis of every array: nodes)
def _forward(d, l, u, f):
    """Forward elimination: d (n, S, 4, 4) diagonal blocks, l (n, S, 4, 4) block (i, i-1)
    (zero for i = 0), u (n, S, 4, 4) block (i, i+1) (zero for the last), f (n, S, 4, R).
    Returns the pivot blocks' LU factors, C_i = P_i^-1 u_i and y_i = P_i^-1 (f_i - l_i y_i-1),
    P_i = d_i - l_i C_i-1 the pivot block (partial pivoting inside each block)."""
    S, R = d.shape[1], f.shape[-1]

    def step(carry, inp):
        c_prev, y_prev = carry
        di, li, ui, fi = inp
        lu = jsl.lu_factor(di - li @ c_prev)
        sol = jsl.lu_solve(lu, jnp.concatenate([ui, fi - li @ y_prev], axis=-1))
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
    (H housing DOFs, `housing_order`; the shaft DOFs node by node, `node_order`)."""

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
        n = n_nodes
        rows_s, rows_h = _take(jnp.asarray(A), 0, n, plane_size)
        (ss, sh), (hs, hh) = (_take(r, 1, n, plane_size) for r in (rows_s, rows_h))
        T = ss.reshape(n, 4, n, 4).transpose(0, 2, 1, 3).reshape(n * n, 4, 4)  # block (i, j) at i n + j
        parts = (T[0 :: n + 1], T[n :: n + 1], T[1 :: n + 1], sh, hs, hh)  # (i, i), (i+1, i), (i, i+1)
        return cls(*(x[None] for x in parts), plane_size=plane_size)

    @property
    def n_nodes(self) -> int:
        return self.diag.shape[1]

    def add_block(self, dofs, block) -> Banded:
        """D plus `block` (S, d, d) on the global DOFs `dofs` of one shaft node."""
        at = np.argsort(np.concatenate([node_order(self.n_nodes, self.plane_size), _housing(self)]))[np.asarray(dofs)]
        node, local = int(at[0]) // 4, at % 4
        return dataclasses.replace(self, diag=self.diag.at[:, node, local[:, None], local[None, :]].add(block))

    def _split(self, F):
        """F (S, N, R) global -> (shaft rows node by node (n, S, 4, R), housing rows (S, H, R))."""
        F = jnp.broadcast_to(F, (self.diag.shape[0], *F.shape[1:]))
        fs, fh = _take(F, 1, self.n_nodes, self.plane_size)
        return _to_nodes(fs), fh

    def _join(self, xs, xh):
        return _put(_from_nodes(xs), xh, 1, self.plane_size)

    def _bands(self):
        """(d, l, u) with the nodes leading, l and u padded to n blocks (zero at the ends)."""
        d, l, u = (jnp.moveaxis(x, 1, 0) for x in (self.diag, self.lower, self.upper))
        z = jnp.zeros_like(d[:1])
        return d, jnp.concatenate([z, l]), jnp.concatenate([u, z])

    def _unborder(self, X, fh, solve_schur):
        """From X = T^-1 [F_shaft, right] (S, 4n, R + H) and the housing rows fh (S, H, R) of F
        to Q (S, N, R); `solve_schur(XB, b)` solves with corner - below XB."""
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
        if fh.shape[1]:
            right = jnp.broadcast_to(self.right, (fs.shape[1], *self.right.shape[1:]))
            fs = jnp.concatenate([fs, _to_nodes(right)], axis=-1)
        _, c, y = _forward(d, l, u, fs)
        X = _from_nodes(_backward(c, y))
        return self._unborder(X, fh, lambda XB, b: jnp.linalg.solve(self.corner - self.below @ XB, b))

    def factor(self) -> BandedLU:
        """The factors of D, for several right-hand sides in turn (`BandedLU.solve`)."""
        d, l, u = self._bands()
        lu, c, y = _forward(d, l, u, _to_nodes(self.right))
        XB = _from_nodes(_backward(c, y))
        schur = jsl.lu_factor(self.corner - self.below @ XB) if self.corner.shape[-1] else None
        return BandedLU(op=self, lu=lu, l=l, c=c, XB=XB, schur=schur)

    def matvec(self, Q: ArrayLike) -> jax.Array:
        """D Q, Q (S, N, R) global -> (S, N, R)."""
        qs, qh = self._split(jnp.asarray(Q))
        q = jnp.moveaxis(qs, 0, 1)  # (S, n, 4, R)
        t = self.diag @ q
        t = t.at[:, 1:].add(self.lower @ q[:, :-1]).at[:, :-1].add(self.upper @ q[:, 1:])
        ts = _from_nodes(jnp.moveaxis(t, 1, 0)) + self.right @ qh
        return self._join(_to_nodes(ts), self.below @ _from_nodes(qs) + self.corner @ qh)


def _housing(op: Banded) -> np.ndarray:
    n1, shaft = op.plane_size, 2 * op.n_nodes
    return np.concatenate([np.arange(shaft, n1), n1 + np.arange(shaft, n1)])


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

    def add_block(self, dofs, block) -> Dense:
        d = np.asarray(dofs)
        return Dense(self.D.at[:, d[:, None], d[None, :]].add(block))

    def solve(self, F: ArrayLike) -> jax.Array:
        """Q (S, N, R) with D Q = F (batched pivoted LU)."""
        F = jnp.asarray(F, dtype=complex)
        return jnp.linalg.solve(self.D, jnp.broadcast_to(F, (self.D.shape[0], *F.shape[1:])))

    def factor(self) -> DenseLU:
        return DenseLU(jsl.lu_factor(self.D))

    def matvec(self, Q: ArrayLike) -> jax.Array:
        return self.D @ Q


@pytree_dataclass
class DenseLU:
    """The factors of a `Dense` D."""

    lu: Any

    def solve(self, F: ArrayLike) -> jax.Array:
        F = jnp.asarray(F, dtype=complex)
        return jsl.lu_solve(self.lu, jnp.broadcast_to(F, (self.lu[0].shape[0], *F.shape[1:])))


# ---------------------------------------------------------------------------------------
@pytree_dataclass
class ForcedSystem:
    """A rotor's K + i H, M, C, G without its speed-dependent supports (`parts`, each (N, N)
    complex), and those supports (`tables`), whose blocks are added at each spin speed; the
    static facts that pick the solve's path. Built by `forced_system`."""

    parts: tuple
    tables: tuple
    table_dofs: tuple = static()
    n_nodes: int = static()
    plane_size: int = static()
    bordered: bool = static()
    banded: bool | None = static(default=None)

    def uses_banded(self, points: int) -> bool:
        """The path of a solve at `points` speeds (static): `banded` when given, else node by
        node where `is_bordered` and the shaft has at least `BANDED_MIN_NODES` nodes and
        there are at least `BANDED_MIN_POINTS` points, or `BANDED_MIN_NODES_ONE` nodes."""
        if self.banded is not None:
            return self.banded
        if not self.bordered:
            return False
        return self.n_nodes >= (BANDED_MIN_NODES if points >= BANDED_MIN_POINTS else BANDED_MIN_NODES_ONE)

    def _layout(self, points: int) -> tuple:
        """The four parts in the layout of a solve at `points` speeds (S = 1)."""
        form = Banded if self.uses_banded(points) else Dense
        return tuple(form.of(A, self.n_nodes, self.plane_size) for A in self.parts)

    def combine(self, a, b, c, d) -> Banded | Dense:
        """a (K + i H) + b M + c C + d G with coefficients (S,) each, None for a term that is
        not there (without the tables)."""
        terms = [
            (jnp.atleast_1d(jnp.asarray(k, dtype=complex)), i) for i, k in enumerate((a, b, c, d)) if k is not None
        ]
        S = max(k.shape[0] for k, _ in terms)
        one = lambda *mats: sum(_lead(k, mats[i]) * mats[i] for k, i in terms)
        return jax.tree.map(one, *self._layout(S))

    def table_blocks(self, omega, spin) -> list:
        """The speed-dependent supports' blocks of D at (omega, spin) (S,), each (S, d, d)."""
        rpm = spin * (30.0 / np.pi)
        w = omega[:, None, None]
        out = []
        for t in self.tables:
            block = t.stiffness(rpm) + 1j * w * t.damping(rpm)
            out.append(block + 1j * t.loss_stiffness(rpm) if t.is_hysteretic else block)
        return out

    def with_blocks(self, D, blocks):
        """The operator D with the tables' `blocks` added at their DOFs."""
        for dofs, block in zip(self.table_dofs, blocks):
            D = D.add_block(dofs, block)
        return D

    def operator(self, omega: ArrayLike, spin: ArrayLike) -> Banded | Dense:
        """D(omega[s], spin[s]) for every s: excitation frequencies and spin speeds (rad/s),
        broadcast against each other to (S,)."""
        omega, spin = jnp.broadcast_arrays(jnp.atleast_1d(omega), jnp.atleast_1d(spin))
        parts = self._layout(omega.shape[0])
        D = jax.tree.map(lambda *m: dynamic_stiffness(*m, _lead(omega, m[0]), _lead(spin, m[0])), *parts)
        return self.with_blocks(D, self.table_blocks(omega, spin)) if self.tables else D


def _lead(x, like):
    """x (S,) shaped to broadcast along the leading axis of `like`."""
    return jnp.reshape(x, (-1,) + (1,) * (like.ndim - 1))


def forced_system(rotor: Rotor, *, banded: bool | None = None, system: System | None = None) -> ForcedSystem:
    """The `ForcedSystem` of `rotor` (traced values welcome).

    Arguments:
        rotor: the model.
        banded: always the node-by-node solve (True), always the dense one (False), or by
            the model's structure and the number of points solved for (None, the default;
            `ForcedSystem.uses_banded`).
        system: `assemble(rotor)` when the caller has it (used for a rotor without
            speed-dependent supports only).
    """
    rest, tables = rotor.split_speed_dependent()
    if tables or system is None:
        system = assemble(rest)
    bordered = is_bordered(rotor)
    if banded and not bordered:
        raise ValueError("banded: this model's supports do not allow the node-by-node solve (is_bordered)")
    mats = (complex_stiffness(system), system.M, system.C, system.G)
    return ForcedSystem(
        parts=tuple(jnp.asarray(A, dtype=complex) for A in mats),
        tables=tables,
        table_dofs=tuple(tuple(t.dofs(rotor)) for t in tables),
        n_nodes=rotor.n_nodes,
        plane_size=rotor.plane_size,
        bordered=bordered,
        banded=banded,
    )


def solve(rotor: Rotor, omega: ArrayLike, spin: ArrayLike, F: ArrayLike, *, banded: bool | None = None) -> jax.Array:
    """Q (S, N, R) with D(omega[s], spin[s]) Q[s] = F[s] (`dynamic_stiffness`; the
    speed-dependent supports at the speed `spin`).

    Arguments:
        rotor: the model (traced values welcome).
        omega: excitation frequencies (rad/s), (S,).
        spin: rotor speeds (rad/s), (S,) (omega for a synchronous unbalance response).
        F: right-hand sides (S, N, R) complex, global DOF ordering (broadcast over S).
        banded: as for `forced_system`.
    """
    return forced_system(rotor, banded=banded).operator(omega, spin).solve(F)


def synchronous_derivatives(fs: ForcedSystem, omega: ArrayLike, U: ArrayLike) -> tuple:
    """Q, dQ/dOmega and d^2Q/dOmega^2 of the synchronous response D(Omega, Omega) Q = Omega^2 U
    (an unbalance run-up) at the speeds `omega` (rad/s, (S,)), U (N,) complex: each (S, N).

    One factorisation of D per speed and the derivatives of D Q = Omega^2 U: Q' = D^-1 (2 Omega
    U - D' Q), Q'' = D^-1 (2 U - 2 D' Q' - D'' Q), with D' = -2 w M + i C + 2 i w G and
    D'' = -2 M + 2 i G in closed form (the speed-dependent supports' blocks by forward mode).
    """
    w = jnp.atleast_1d(jnp.asarray(omega, dtype=float))
    if not fs.tables and not fs.uses_banded(w.shape[0]):
        # dense without tables: per point, unbatched (at one point, the run-up peaks' Newton
        # steps, the very operations and rounding the solve had before this kernel)
        one = lambda x: _dense_derivatives(*fs.parts, x, jnp.asarray(U, dtype=complex))
        return tuple(q[None] for q in one(w[0])) if w.shape[0] == 1 else jax.vmap(one)(w)
    one = jnp.ones_like(w)
    D = fs.combine(one, -(w**2), 1j * w, 1j * w**2)
    D1 = fs.combine(None, -2.0 * w, 1j * one, 2j * w)
    D2 = fs.combine(None, -2.0 * one, None, 2j * one)
    if fs.tables:
        blocks = lambda x: fs.table_blocks(x, x)
        d1 = lambda x: jax.jvp(blocks, (x,), (one,))[1]
        B0, B1 = jax.jvp(blocks, (w,), (one,))
        B2 = jax.jvp(d1, (w,), (one,))[1]
        D, D1, D2 = (fs.with_blocks(X, B) for X, B in ((D, B0), (D1, B1), (D2, B2)))
    lu = D.factor()
    ws, U = w[:, None, None], jnp.asarray(U, dtype=complex)[None, :, None]
    Q = lu.solve(ws**2 * U)
    Q1 = lu.solve(2.0 * ws * U - D1.matvec(Q))
    Q2 = lu.solve(2.0 * U - 2.0 * D1.matvec(Q1) - D2.matvec(Q))
    return Q[..., 0], Q1[..., 0], Q2[..., 0]


def _dense_derivatives(K, M, C, G, w, U):
    """`synchronous_derivatives` at one speed w of dense matrices (N, N): (Q, Q', Q''), each (N,)."""
    D = dynamic_stiffness(K, M, C, G, w, w)
    D1 = -2.0 * w * M + 1j * C + 2j * w * G
    D2 = -2.0 * M + 2j * G
    lu = jsl.lu_factor(D)
    Q = jsl.lu_solve(lu, w**2 * U)
    Q1 = jsl.lu_solve(lu, 2.0 * w * U - D1 @ Q)
    Q2 = jsl.lu_solve(lu, 2.0 * U - 2.0 * (D1 @ Q1) - D2 @ Q)
    return Q, Q1, Q2


__all__ = [
    "BANDED_MIN_NODES",
    "BANDED_MIN_NODES_ONE",
    "BANDED_MIN_POINTS",
    "Banded",
    "BandedLU",
    "Dense",
    "DenseLU",
    "ForcedSystem",
    "dynamic_stiffness",
    "forced_system",
    "housing_order",
    "is_block_tridiagonal",
    "is_bordered",
    "node_order",
    "solve",
    "synchronous_derivatives",
]
