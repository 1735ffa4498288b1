"""Run-up peaks as measurements: the rotor speed of a peak of the steady-state unbalance
response at a probe, as a smooth, differentiable function of the model values.

Method (`peak_speed`):

1. locate: the run-up curve (orbit major semi-axis, or the x or y amplitude, at the probe
   node) on a grid of `GRID_POINTS` speeds over the search window, computed by
   `rotorjax.analyses.unbalance_response` on the model with its gradient stopped; its local
   maxima by `find_peaks` (parabolic refinement); maxima below `MIN_RELATIVE` of the highest
   one in the window are ignored; the one nearest the measured value is taken.
2. refine: `NEWTON_STEPS` Newton steps (gradient stopped) on h'(Omega) = 0 with
   h = 1 / p, p = |X|^2 (or major^2): the reciprocal of a resonance curve is close to a
   polynomial in Omega, so Newton converges from anywhere on the peak, not only from its
   concave top (each step is clipped to two grid steps). p, p', p'' come from one LU
   factorisation of D(Omega) = K - Omega^2 M + i Omega (C + Omega G) per step and the
   derivatives of D Q = Omega^2 U: Q' = D^-1 (F' - D' Q), Q'' = D^-1 (F'' - 2 D' Q' - D'' Q).
3. differentiate: one last Newton step Omega* = Omega0 - h'(Omega0) / h''(Omega0) from the
   converged Omega0 (gradient stopped) with the model values traced. Its value is Omega0 to
   rounding; its derivative is exactly the implicit-function derivative
   dOmega*/dp = -(d h'/dp) / h'' (the term with h'(Omega0) = 0 vanishes), smooth in p
   (jax.grad, jacfwd and vmap work; no piecewise-constant grid index survives).

The predicted peak is NaN (a fit rejects the step) when the window has no peak, when Newton
did not converge to a maximum, or when it left the window. The peak amplitude at Omega* is
returned too (differentiable the same way: a maximum's value has zero derivative in Omega).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl

from ..analyses import CIRCLE_TOLERANCE, node_index, response_to_unbalance_arrays, unbalance_force
from ..assembly import assemble
from ..eigen import speed_dependent_factors
from ..model import Rotor

#: speeds on the locating grid, per search window
GRID_POINTS = 241
#: local maxima below this fraction of the window's highest maximum are not peaks
MIN_RELATIVE = 0.02
#: gradient-stopped Newton steps after the grid (then one differentiable step)
NEWTON_STEPS = 8
#: default search window: measured hz x (1 -+ DEFAULT_WINDOW)
DEFAULT_WINDOW = 0.25
#: the refined peak must have converged to this relative step
CONVERGED = 1e-9
OFS = ("major", "x", "y")
TWO_PI = 2.0 * math.pi


@dataclasses.dataclass(frozen=True)
class PeakSpec:
    """The static description of one response peak (hashable).

    Fields:
        unbalance: ((at m, kg_m kg m, phase_deg), ...), at least one.
        probe: axial position of the probed node (m).
        of: "major" (orbit major semi-axis), "x" or "y" (amplitude of that displacement).
        window_hz: (low, high) search window, Hz of rotation.
        near_hz: the measured value: of several peaks in the window, the nearest is used.
        study_unbalance: the unbalance is the study's (amounts and phases passed to
            `peak_speed`, which may be fitted).
    """

    unbalance: tuple
    probe: float
    of: str
    window_hz: tuple
    near_hz: float
    study_unbalance: bool = False


def _unbalance_arrays(spec: PeakSpec, unbalance):
    at = jnp.asarray([u[0] for u in spec.unbalance], dtype=float)
    if unbalance is None:
        return at, *(jnp.asarray([u[k] for u in spec.unbalance], dtype=float) for k in (1, 2))
    return at, jnp.asarray(unbalance[0], dtype=float), jnp.asarray(unbalance[1], dtype=float)


def _curve_derivatives(rotor, spec: PeakSpec, omega, unbalance=None):
    """p, p', p'' (d/dOmega) of the squared run-up curve at the probe, and (X, Y)."""
    at, kg, ph = _unbalance_arrays(spec, unbalance)
    U = unbalance_force(rotor, at, kg, ph)
    w = omega
    if rotor.speed_dependent:  # K(Omega), C(Omega) from the bearing tables: D', D'' by forward mode
        sd = speed_dependent_factors(rotor, "general")

        def dynamic(w):
            s = sd.matrices(w * (30.0 / jnp.pi))
            return s.K - w**2 * s.M + 1j * w * (s.C + w * s.G)

        D = dynamic(w)
        D1 = jax.jacfwd(dynamic)(w)
        D2 = jax.jacfwd(jax.jacfwd(dynamic))(w)
    else:
        s = assemble(rotor)
        M, C, G, K = (x.astype(complex) for x in (s.M, s.C, s.G, s.K))
        D = K - w**2 * M + 1j * w * (C + w * G)
        D1 = -2.0 * w * M + 1j * C + 2j * w * G
        D2 = -2.0 * M + 2j * G
    lu = jsl.lu_factor(D)
    Q = jsl.lu_solve(lu, w**2 * U)
    Q1 = jsl.lu_solve(lu, 2.0 * w * U - D1 @ Q)
    Q2 = jsl.lu_solve(lu, 2.0 * U - 2.0 * (D1 @ Q1) - D2 @ Q)
    i = node_index(rotor.node_positions(), spec.probe)
    n1 = rotor.plane_size
    X, Y = Q[2 * i], Q[n1 + 2 * i]
    X1, Y1 = Q1[2 * i], Q1[n1 + 2 * i]
    X2, Y2 = Q2[2 * i], Q2[n1 + 2 * i]

    def sq(z, z1, z2):  # |z|^2 and its two derivatives
        return (
            jnp.real(z * jnp.conj(z)),
            2.0 * jnp.real(jnp.conj(z) * z1),
            2.0 * (jnp.real(z1 * jnp.conj(z1)) + jnp.real(jnp.conj(z) * z2)),
        )

    if spec.of == "x":
        return sq(X, X1, X2), (X, Y)
    if spec.of == "y":
        return sq(Y, Y1, Y2), (X, Y)
    # major = |F| + |B|, F = (X + iY) / 2, B = conj(X - iY) / 2 (see rotorjax.analyses orbit_of)
    F, F1, F2 = (0.5 * (a + 1j * b) for a, b in ((X, Y), (X1, Y1), (X2, Y2)))
    B, B1, B2 = (0.5 * jnp.conj(a - 1j * b) for a, b in ((X, Y), (X1, Y1), (X2, Y2)))

    def mag(z, z1, z2):  # |z| and its two derivatives, 0 for a zero z
        p, p1, p2 = sq(z, z1, z2)
        pos = p > 0
        r = jnp.sqrt(jnp.where(pos, p, 1.0))
        d1 = p1 / (2.0 * r)
        d2 = p2 / (2.0 * r) - p1**2 / (4.0 * r**3)
        return tuple(jnp.where(pos, v, 0.0) for v in (r, d1, d2))

    f = mag(F, F1, F2)
    b = mag(B, B1, B2)
    # a component below CIRCLE_TOLERANCE of the other is roundoff of a circular orbit
    f = tuple(jnp.where(f[0] <= CIRCLE_TOLERANCE * b[0], 0.0, v) for v in f)
    b = tuple(jnp.where(b[0] <= CIRCLE_TOLERANCE * f[0], 0.0, v) for v in b)
    m, m1, m2 = (f[k] + b[k] for k in range(3))
    return (m * m, 2.0 * m * m1, 2.0 * (m1 * m1 + m * m2)), (X, Y)


def _newton_step(rotor, spec, omega, unbalance=None):
    """Newton step on h' = 0, h = 1/p; returns (step, h'' > 0, p, (X, Y))."""
    (p, p1, p2), xy = _curve_derivatives(rotor, spec, omega, unbalance)
    p = jnp.maximum(p, 1e-300)
    h1 = -p1 / p**2
    h2 = -p2 / p**2 + 2.0 * p1**2 / p**3
    ok = h2 > 0
    return jnp.where(ok, -h1 / jnp.where(ok, h2, 1.0), 0.0), ok, p, xy


def peak_speed(rotor: Rotor, spec: PeakSpec, measured_hz: float, unbalance: Any = None) -> tuple:
    """The response peak nearest `measured_hz` in `spec.window_hz` (see the module docstring).

    Arguments:
        rotor: the model (traced values welcome).
        spec: a `PeakSpec` (static).
        measured_hz: the measured peak (Hz of rotation; traced welcome): picks among the
            peaks found in the window.
        unbalance: (kg_m (U,), phase_deg (U,)) replacing the amounts and phases of
            `spec.unbalance` (traced welcome), or None.

    Returns:
        (hz, amplitude, position, whirl): the peak (Hz of rotation; NaN when none),
        its value of the run-up curve (m, zero-to-peak), the 0-based position of the
        chosen peak among the window's peaks (ascending speed; -1 when none) and the whirl
        of the orbit there (+1 forward, -1 backward, 0 planar).
    """
    lo, hi = spec.window_hz
    rpm = jnp.linspace(60.0 * lo, 60.0 * hi, GRID_POINTS)
    fixed = jax.lax.stop_gradient(rotor)
    fixed_ub = None if unbalance is None else jax.lax.stop_gradient(tuple(unbalance))
    at, kg, ph = _unbalance_arrays(spec, fixed_ub)
    r = response_to_unbalance_arrays(fixed, at, kg, ph, rpm)
    pk = r.peaks(spec.probe, of=spec.of, count=16)
    top = jnp.max(jnp.where(pk.valid, pk.amplitude, 0.0))
    usable = pk.valid & (pk.amplitude >= MIN_RELATIVE * top)
    dist = jnp.where(usable, jnp.abs(pk.rpm / 60.0 - measured_hz), jnp.inf)
    k = jnp.argmin(dist)
    found = jnp.any(usable)
    position = jnp.where(found, jnp.sum(usable & (jnp.arange(pk.rpm.shape[0]) < k)), -1)
    h = TWO_PI * (hi - lo) / (GRID_POINTS - 1)
    w0 = jnp.where(found, pk.rpm[k], 60.0 * 0.5 * (lo + hi)) * (math.pi / 30.0)

    def body(_, carry):
        w, _last = carry
        step, _, _, _ = _newton_step(fixed, spec, w, fixed_ub)
        step = jnp.clip(step, -2.0 * h, 2.0 * h)
        return w + step, step

    w, _last = jax.lax.fori_loop(0, NEWTON_STEPS, body, (w0, jnp.asarray(jnp.inf)))
    w = jax.lax.stop_gradient(w)
    step, maximum, _, _ = _newton_step(rotor, spec, w, unbalance)
    w_star = w + step
    _, _, p, (X, Y) = _newton_step(rotor, spec, jax.lax.stop_gradient(w_star), unbalance)
    # amplitude at the peak: evaluated at the (stopped) peak speed, so its derivative is the
    # partial one, which is the total one at a maximum (dp/dOmega = 0 there)
    amplitude = jnp.sqrt(p)
    conv = jnp.abs(jax.lax.stop_gradient(step)) <= CONVERGED * w
    inside = (w >= TWO_PI * lo) & (w <= TWO_PI * hi)
    good = found & maximum & conv & inside & jnp.isfinite(w_star)
    hz = jnp.where(good, w_star / TWO_PI, jnp.nan)
    F = 0.5 * (X + 1j * Y)
    B = 0.5 * jnp.conj(X - 1j * Y)
    d = jnp.abs(F) - jnp.abs(B)
    whirl = jnp.where(jnp.abs(d) <= 1e-9 * (jnp.abs(F) + jnp.abs(B)), 0, jnp.sign(d)).astype(jnp.int32)
    return hz, jnp.where(good, amplitude, jnp.nan), position.astype(jnp.int32), whirl


__all__ = ["DEFAULT_WINDOW", "GRID_POINTS", "MIN_RELATIVE", "NEWTON_STEPS", "OFS", "PeakSpec", "peak_speed"]
