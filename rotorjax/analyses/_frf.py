"""Frequency response functions: non-synchronous receptances at a fixed spin speed.

A harmonic force F e^{i w t} at an input DOF of a rotor spinning at Omega gives the steady
state q(t) = Re(H(w) F e^{i w t}) with the receptance

    H(w) = (K - w^2 M + i w (C + Omega G))^-1      (m/N),

the same dynamic stiffness as the unbalance response (`rotorjax.analyses._response`) with the
excitation frequency w decoupled from the spin; speed-dependent bearing coefficients are taken
at the spin speed (as ROSS does for a speed axis). Inputs and outputs are lateral displacements
`x` or `y` at nodes; every frequency is one linear solve, all of them one call of the
forced-response kernel (`rotorjax.forced`).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import AnalysisError
from .._pytree import pytree_dataclass, static
from ..forced import forced_system
from ..model import Rotor
from ._common import ArrayLike, is_concrete, rpm_to_rad_s
from ._response import DIRECTIONS, _abs, _angle, node_index


@pytree_dataclass
class FRF:
    """Receptances between lateral input and output DOFs over an excitation frequency grid.

    Fields:
        rpm: spin speed (rpm).
        hz: excitation frequencies (Hz), shape (F,).
        receptance: complex H (m/N), shape (F, O, I): output o's displacement per unit force
            at input i, x(t) = Re(H F e^{i w t}).
        input_at, output_at: axial positions (m), shapes (I,) and (O,).
        input_direction, output_direction: "x" or "y" per input / output (static).
    """

    rpm: jax.Array
    hz: jax.Array
    receptance: jax.Array
    input_at: jax.Array
    output_at: jax.Array
    input_direction: tuple = static()
    output_direction: tuple = static()

    @property
    def magnitude(self):
        """|H| (m/N), shape (F, O, I)."""
        return _abs(self.receptance)

    @property
    def phase_deg(self):
        """Phase of H (degrees, in (-180, 180]), shape (F, O, I)."""
        return jnp.degrees(_angle(self.receptance))


def _as_points(points, name: str):
    """[(at, direction), ...] from a tuple (at, direction) or a list of them."""
    if isinstance(points, tuple) and len(points) == 2 and isinstance(points[1], str):
        points = [points]
    try:
        items = list(points)
    except TypeError:
        raise AnalysisError(f"{name}: expected a list of (at, direction) pairs, got {points!r}") from None
    if not items:
        raise AnalysisError(f"{name}: at least one (at, direction) pair is needed, got none")
    out = []
    for k, p in enumerate(items):
        if not (isinstance(p, (tuple, list)) and len(p) == 2):
            raise AnalysisError(f"{name}[{k}]: expected (at, direction), e.g. (0.6, 'x'), got {p!r}")
        at, d = p
        if d not in DIRECTIONS:
            raise AnalysisError(f"{name}[{k}].direction: must be one of {', '.join(DIRECTIONS)}, got {d!r}")
        out.append((at, d))
    return out


def _dofs(rotor: Rotor, points, name: str):
    positions = rotor.node_positions()
    n1 = rotor.plane_size
    idx = []
    for k, (at, d) in enumerate(points):
        i = node_index(positions, at, f"{name}[{k}].at")
        idx.append(2 * i + (n1 if d == "y" else 0))
    return jnp.stack([jnp.asarray(i) for i in idx]).astype(jnp.int32)


@partial(jax.jit, static_argnames=("in_dir", "out_dir"))
def _frf(rotor, rpm, hz, in_at, out_at, in_dofs, out_dofs, in_dir, out_dir):
    w = 2 * jnp.pi * hz
    spin = jnp.full(w.shape, rpm_to_rad_s(rpm))  # speed-dependent supports at the spin speed
    n = rotor.n_dof
    B = jnp.zeros((1, n, in_dofs.shape[0]), dtype=complex).at[0, in_dofs, jnp.arange(in_dofs.shape[0])].set(1.0)
    # every frequency in one call of the forced-response kernel (node by node where it pays)
    H = forced_system(rotor).operator(w, spin).solve(B)[:, out_dofs, :]
    return FRF(
        rpm=jnp.asarray(rpm, dtype=float),
        hz=hz,
        receptance=H,
        input_at=in_at,
        output_at=out_at,
        input_direction=in_dir,
        output_direction=out_dir,
    )


def frf(rotor: Rotor, rpm: ArrayLike, hz: ArrayLike, *, inputs: Sequence, outputs: Sequence) -> FRF:
    """Receptances H(w) = (K - w^2 M + i w (C + Omega G))^-1 at spin speed `rpm` over `hz`.

    Non-synchronous: the spin (gyroscopic term and the model's supports) stays at `rpm` while
    the excitation frequency sweeps `hz`; x(t) = Re(H F e^{i w t}) as in ROSS's
    `run_freq_response(..., speed=...)`. One compiled call, all frequencies at once; works
    under jit, vmap and grad (with respect to any model value, the speed and the
    frequencies; positions pick nodes and have no derivative).

    Arguments:
        rotor: the model.
        rpm: spin speed (rpm), a finite number.
        hz: excitation frequencies (Hz), 1-D, finite, >= 0.
        inputs, outputs: (at, direction) pairs or lists of them: axial position (m, on a
            node) and "x" or "y".

    Returns:
        An `FRF` (receptance shape (F, outputs, inputs)).
    """
    ins = _as_points(inputs, "inputs")
    outs = _as_points(outputs, "outputs")
    hz = jnp.atleast_1d(jnp.asarray(hz, dtype=float))
    if hz.ndim != 1 or hz.shape[0] < 1:
        raise AnalysisError(f"hz: expected a non-empty 1-D array of frequencies, got shape {tuple(hz.shape)}")
    if is_concrete(hz):
        h = np.asarray(hz)
        if not np.all(np.isfinite(h)) or np.any(h < 0):
            raise AnalysisError(f"hz: frequencies must be finite and >= 0, got {h!r}")
    if is_concrete(rpm):
        r = np.asarray(rpm, dtype=float)
        if r.ndim != 0 or not np.isfinite(r):
            raise AnalysisError(f"rpm: expected a finite spin speed (rpm), got {rpm!r}")
    in_dofs, out_dofs = _dofs(rotor, ins, "inputs"), _dofs(rotor, outs, "outputs")
    stack = lambda pts: jnp.stack([jnp.asarray(a, dtype=float) for a, _ in pts])
    return _frf(
        rotor,
        jnp.asarray(rpm, dtype=float),
        hz,
        stack(ins),
        stack(outs),
        in_dofs,
        out_dofs,
        tuple(d for _, d in ins),
        tuple(d for _, d in outs),
    )


__all__ = ["FRF", "frf"]
