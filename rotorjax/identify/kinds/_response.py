"""The response family: measurements predicted from forced responses (run-up curves; one
solve for all of them over the union of their speeds).

Every `[[unbalance]]` of the study acts in every run-up curve. The response is linear in the
complex unbalances c_u = kg_m e^{i phase}: at each speed the probe's complex amplitude is
P = sum_u H_u(Omega) c_u, with H_u the response to a unit unbalance at u's node. `bases`
returns the H_u of every curve; `rows` turns P into the residual rows of a curve (see
`rotorjax.identify.kinds.response_curve`); `linear_unbalance` solves for the c_u that best
explain the phased curves given the model (variable projection: the linearised residuals
(P - Y) / Y are linear in c).

A curve measured in a run with a trial weight (`Curve.trial`) sees the study's unbalances plus
that known one: P = sum_u H_u c_u + H_t c_t. When any curve has one, every curve's bases get a
last column, H_t c_t (zero for a curve without), and the unbalance vector a last entry 1.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from ...analyses import complex_magnitude as _abs
from ...analyses import complex_phase as _angle
from ...forced import is_bordered, solve


@dataclasses.dataclass(frozen=True, eq=False)
class ResponsePlan:
    """Static structure of the response measurements of a problem.

    Fields:
        curves: the run-up curves (in problem order); frfs: the transfer functions (their
            own solves: a unit force at the input, the rotor at its test speed).
        omega: the distinct speeds of all curves (rad/s), (S,).
        index: per curve, its points' positions in `omega`.
        probe_node: per curve, the probed node.
        unbalance_node: per study unbalance, its node, (U,).
        banded: the node-by-node solve applies (`rotorjax.forced.is_bordered`; the kernel
            takes it where it pays, `ForcedSystem.uses_banded`).
    """

    curves: tuple
    frfs: tuple
    omega: np.ndarray
    index: tuple
    probe_node: tuple
    unbalance_node: np.ndarray
    banded: bool
    plane_size: int  # DOFs per bending plane (`rotor.plane_size`: shaft nodes and housings)
    frf_dofs: tuple = ()  # per transfer function: (input DOF, output DOF)
    trial_node: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, dtype=int))  # distinct nodes
    trial: tuple = ()  # per curve: (index into trial_node, complex c_t) or None

    @property
    def has_trial(self) -> bool:
        return any(t is not None for t in self.trial)

    @property
    def phased(self) -> tuple:
        """Positions (in `curves`) of the curves with a phase."""
        return tuple(k for k, c in enumerate(self.curves) if c.phase_deg is not None)


def plan(measurements, rotor, unbalances) -> ResponsePlan:
    pos = np.asarray(rotor.node_positions())
    curves = [m for m in measurements if m.excitation == "unbalance"]
    frfs = [m for m in measurements if m.excitation == "force"]
    speeds = [c.omega for c in curves] or [np.zeros(0)]
    omega, inverse = np.unique(np.concatenate(speeds), return_inverse=True)
    index, start = [], 0
    for c in curves:
        index.append(inverse[start : start + c.points])
        start += c.points
    nodes, trial = [], []
    for c in curves:
        t = getattr(c, "trial", None)
        if t is None:
            trial.append(None)
            continue
        node = int(np.argmin(np.abs(pos - t[0])))
        if node not in nodes:
            nodes.append(node)
        trial.append((nodes.index(node), complex(t[1] * np.exp(1j * np.radians(t[2])))))
    return ResponsePlan(
        curves=tuple(curves),
        frfs=tuple(frfs),
        omega=omega,
        index=tuple(index),
        probe_node=tuple(int(np.argmin(np.abs(pos - c.probe))) for c in curves),
        unbalance_node=np.array([int(np.argmin(np.abs(pos - u[1]))) for u in unbalances], dtype=int),
        banded=is_bordered(rotor),
        plane_size=rotor.plane_size,
        frf_dofs=tuple((lateral_dof(rotor, *f.input), lateral_dof(rotor, *f.output)) for f in frfs),
        trial_node=np.array(nodes, dtype=int),
        trial=tuple(trial),
    )


def lateral_dof(rotor, at, direction):
    """The global DOF of the displacement in `direction` ("x" or "y") at the shaft node at
    `at` (m): plane a or plane b of `rotorjax.assembly`'s ordering."""
    node = int(np.argmin(np.abs(np.asarray(rotor.node_positions()) - at)))
    return 2 * node + (0 if direction == "x" else rotor.plane_size)


def bases(rotor, p: ResponsePlan):
    """Per curve: (HX, HY), the x and y response of the quantity per unit complex unbalance,
    each (points, U) complex; (points, U + 1) when a curve of the plan has a trial weight (the
    last column: the response to the curve's own trial weight, zero without one)."""
    if not p.curves:
        return []
    w = jnp.asarray(p.omega)
    n1 = p.plane_size
    U = len(p.unbalance_node)
    at = np.concatenate([p.unbalance_node, p.trial_node]).astype(int) if p.has_trial else p.unbalance_node
    cols = np.arange(at.shape[0])
    unit = jnp.zeros((rotor.n_dof, at.shape[0]), complex).at[2 * at, cols].set(1.0)
    unit = unit.at[n1 + 2 * at, cols].set(-1j)
    F = (w**2)[:, None, None] * unit[None]
    Q = solve(rotor, w, w, F)  # (S, N, U [+ trial nodes])
    out = []
    for k, (c, idx, node) in enumerate(zip(p.curves, p.index, p.probe_node)):
        f = (1j * w[idx]) ** c.power
        HX, HY = f[:, None] * Q[idx, 2 * node, :U], f[:, None] * Q[idx, n1 + 2 * node, :U]
        if p.has_trial:
            t = p.trial[k]
            if t is None:
                tx = ty = jnp.zeros((len(idx), 1), complex)
            else:
                j, ct = t
                tx = (ct * f * Q[idx, 2 * node, U + j])[:, None]
                ty = (ct * f * Q[idx, n1 + 2 * node, U + j])[:, None]
            HX, HY = jnp.concatenate([HX, tx], axis=1), jnp.concatenate([HY, ty], axis=1)
        out.append((HX, HY))
    return out


def frf_rows(rotor, p: ResponsePlan, f, dofs):
    """Predicted rows of the transfer function `f` (ln|H|, arg H); `dofs`: (input, output)."""
    w = jnp.asarray(f.omega)
    F = jnp.zeros((w.shape[0], rotor.n_dof, 1), complex).at[:, dofs[0], 0].set(1.0)
    spin = jnp.full(w.shape, f.rpm * np.pi / 30.0)
    Q = solve(rotor, w, spin, F)
    H = (1j * w) ** f.power * Q[:, dofs[1], 0]
    return rows(f, H)


def predict_rows(p: ResponsePlan, rotor, unbalance, out, slices, *, bs=None):
    """`out` (all rows) with the rows of every response measurement set; `slices`: per
    measurement of `p.curves + p.frfs`, its rows; `bs`: `bases(rotor, p)` when known."""
    k = 0
    if p.curves:
        c = complex_unbalance(*unbalance)
        if p.has_trial:  # the last column of the bases is the trial weight's response, c_t included
            c = jnp.concatenate([jnp.atleast_1d(c), jnp.ones(1, complex)])
        for curve, (HX, HY) in zip(p.curves, bases(rotor, p) if bs is None else bs):
            out = out.at[slices[k]].set(rows(curve, predicted(curve, HX, HY, c)))
            k += 1
    for f, dofs in zip(p.frfs, p.frf_dofs):
        out = out.at[slices[k]].set(frf_rows(rotor, p, f, dofs))
        k += 1
    return out


def complex_unbalance(kg_m, phase_deg):
    return jnp.asarray(kg_m) * jnp.exp(1j * jnp.radians(jnp.asarray(phase_deg)))


def predicted(curve, HX, HY, c):
    """The predicted complex amplitude (x, y) or the major semi-axis (real) of `curve`."""
    X, Y = HX @ c, HY @ c
    if curve.direction == "x":
        return X
    if curve.direction == "y":
        return Y
    F = 0.5 * (X + 1j * Y)
    B = 0.5 * jnp.conj(X - 1j * Y)
    return _abs(F) + _abs(B)


def rows(curve, P):
    """Predicted residual rows of `curve`: ln|P| (and arg P, radians)."""
    out = [jnp.log(jnp.maximum(_abs(P), 1e-300))]
    if curve.phase_deg is not None:
        out.append(_angle(P))
    return jnp.concatenate(out)


def linear_unbalance(p: ResponsePlan, bs, measured_rows, sigma_rows, slices):
    """The complex unbalances (U,) minimising the linearised weighted residuals of the phased
    curves, sum |Re e| / sigma_log)^2 + (Im e / sigma_phase)^2 with e = (P - Y) / Y, given the
    model (`bs` from `bases`); least squares in (Re c, Im c), differentiable."""
    A_rows, b_rows = [], []
    U = len(p.unbalance_node)
    for k in p.phased:
        curve = p.curves[k]
        HX, HY = bs[k]
        H = HX if curve.direction == "x" else HY
        s = slices[k]
        n = curve.points
        lnA = measured_rows[s][:n]
        ph = measured_rows[s][n:]
        y = jnp.exp(lnA + 1j * ph)
        sl, sp = sigma_rows[s][:n], sigma_rows[s][n:]
        a = H[:, :U] / y[:, None]  # e = a c + o - 1, o = the known trial weight's part
        o = H[:, U] / y if H.shape[1] > U else jnp.zeros(n, complex)
        for part, sig, target in ((jnp.real, sl, 1.0 - jnp.real(o)), (jnp.imag, sp, -jnp.imag(o))):
            # part(a c) = part(a) Re c + part(i a) Im c
            A_rows.append(jnp.concatenate([part(a), part(1j * a)], axis=1) / sig[:, None])
            b_rows.append(jnp.broadcast_to(target, (n,)) / sig)
    A = jnp.concatenate(A_rows, axis=0)
    b = jnp.concatenate(b_rows)
    # normal equations on a column-scaled system (2U unknowns: tiny)
    scale = jnp.sqrt(jnp.sum(A**2, axis=0))
    scale = jnp.where(scale > 0, scale, 1.0)
    As = A / scale
    x = jnp.linalg.solve(As.T @ As, As.T @ b) / scale
    return x[:U] + 1j * x[U:]


def unbalance_values(c):
    """(kg_m, phase_deg) of complex unbalances."""
    return jnp.abs(c), jnp.degrees(jnp.angle(c))


__all__ = ["ResponsePlan", "bases", "complex_unbalance", "lateral_dof", "linear_unbalance", "plan", "predicted", "rows"]
