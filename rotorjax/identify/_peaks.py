"""Run-up peaks as measurements: the rotor speed of a peak of the steady-state unbalance
response at a probe, as a smooth, differentiable function of the model values.

The run-up curve is the displacement, velocity or acceleration (`quantity`: the displacement
amplitude times Omega^power, power 0, 1, 2; `QUANTITIES`) of the orbit's major semi-axis, or
of the x or y amplitude (`of`), at the probe node.

Method (`peak_speed`):

1. locate: the run-up curve on a grid of `GRID_POINTS` speeds over the search window, on a
   reduced model with its gradient stopped (for a model without speed-dependent bearings:
   the pseudo-modal basis of `rotorjax.reduction.system_basis`, `LOCATE_MODES` rest modes
   with their gyroscopic corrections and the static attachment modes of the supports, plus
   the static responses to the unbalances; on the ACWW model with supports from 1e5 to
   1e10 N/m the reduced curve agrees with the full one to 4e-8 relative, and a grid point
   then costs a solve of ~18 unknowns instead of the model's size; with speed-dependent
   bearings the full model); its local maxima by `find_peaks` (parabolic refinement);
   maxima below `MIN_RELATIVE` of the highest one in the window are ignored; the one
   nearest the measured value is taken.
2. refine: `NEWTON_STEPS` Newton steps (gradient stopped) on h'(Omega) = 0 with
   h = 1 / p, p = |X|^2 (or major^2, times Omega^(2 power)): the reciprocal of a resonance
   curve is close to a polynomial in Omega, so Newton converges from anywhere on the peak,
   not only from its concave top (each step is clipped to two grid steps). p, p', p'' come
   from one factorisation of D(Omega) = K - Omega^2 M + i Omega (C + Omega G) per step and
   the derivatives of D Q = Omega^2 U: Q' = D^-1 (F' - D' Q), Q'' = D^-1 (F'' - 2 D' Q'
   - D'' Q) (on the full model by the forced-response kernel,
   `rotorjax.forced.synchronous_derivatives`); on the reduced model first, then one step on
   the full model (which removes the reduction's error: Newton's convergence is quadratic).
3. differentiate: one last Newton step Omega* = Omega0 - h'(Omega0) / h''(Omega0) on the
   full model from the converged Omega0 (gradient stopped) with the model values traced.
   Its value is Omega0 to rounding; its derivative is exactly the implicit-function
   derivative dOmega*/dp = -(d h'/dp) / h'' (the term with h'(Omega0) = 0 vanishes), smooth
   in p (jax.grad, jacfwd and vmap work; no piecewise-constant grid index survives).

The predicted peak is NaN (a fit rejects the step) when the window has no peak, when Newton
did not converge to a maximum, or when it left the window. The peak amplitude at Omega* is
returned too (differentiable the same way: a maximum's value has zero derivative in Omega),
in the quantity's SI unit.

`band_peaks` lists every peak of the curve in a band (a post-fit check: are the measured
peaks the largest ones?).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .._compile import compile_bound_jit
from ..analyses import CIRCLE_TOLERANCE, find_peaks, node_index, orbit_of, unbalance_force
from ..assembly import assemble, complex_stiffness
from ..forced import forced_system, synchronous_derivatives
from ..model import Rotor
from ..reduction import bearing_dofs, max_size, system_basis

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
#: run-up curve quantities: SI unit and the power of Omega that turns a displacement into it
QUANTITIES = {"displacement": ("m", 0), "velocity": ("m/s", 1), "acceleration": ("m/s^2", 2)}
#: rest modes of the reduced model that locates the peaks (each with its gyroscopic correction)
LOCATE_MODES = 6
#: grid points per Hz of rotation (at least GRID_POINTS) of `band_peaks`
BAND_POINTS_PER_HZ = 100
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
        quantity: "displacement", "velocity" or "acceleration" (`QUANTITIES`).
    """

    unbalance: tuple
    probe: float
    of: str
    window_hz: tuple
    near_hz: float
    study_unbalance: bool = False
    quantity: str = "displacement"

    @property
    def power(self) -> int:
        return QUANTITIES[self.quantity][1]


def _unbalance_arrays(spec: PeakSpec, unbalance):
    at = jnp.asarray([u[0] for u in spec.unbalance], dtype=float)
    if unbalance is None:
        return at, *(jnp.asarray([u[k] for u in spec.unbalance], dtype=float) for k in (1, 2))
    return at, jnp.asarray(unbalance[0], dtype=float), jnp.asarray(unbalance[1], dtype=float)


class _Curve(NamedTuple):
    """The run-up curve's system D(w) Q = w^2 U, D(w) = K - w^2 M + i w (C + w G), probe rows
    rx, ry (X = rx . Q, Y = ry . Q): the full model's forced-response kernel (`forced`, a
    `rotorjax.forced.ForcedSystem`, speed tables included), or the matrices of a reduced
    model (M, C, G, K; `_poles` puts them in pole-residue form)."""

    U: Any
    rx: Any
    ry: Any
    forced: Any = None
    M: Any = None
    C: Any = None
    G: Any = None
    K: Any = None


def _curve(rotor, spec: PeakSpec, unbalance=None, V=None, system=None) -> _Curve:
    """The full model's curve system, or its projection on the basis V (N, r); `system`: the
    rotor's assembled matrices (`assemble`), when the caller has them."""
    at, kg, ph = _unbalance_arrays(spec, unbalance)
    U = unbalance_force(rotor, at, kg, ph)
    i = node_index(rotor.node_positions(), spec.probe)
    n = rotor.n_dof
    rx = jnp.zeros(n).at[2 * i].set(1.0)
    ry = jnp.zeros(n).at[rotor.plane_size + 2 * i].set(1.0)
    if V is None:
        return _Curve(U, rx.astype(complex), ry.astype(complex), forced=forced_system(rotor, system=system))
    s = assemble(rotor) if system is None else system
    M, C, G, K = ((V.T @ x @ V).astype(complex) for x in (s.M, s.C, s.G, complex_stiffness(s)))
    U, rx, ry = V.T @ U, V.T @ rx, V.T @ ry
    return _Curve(U, rx.astype(complex), ry.astype(complex), M=M, C=C, G=G, K=K)


def locating_basis(rotor: Rotor, specs: Sequence[PeakSpec], unbalance=None, *, system=None):
    """The reduced basis (N, r) the peaks of `specs` are located on (see the module
    docstring), or None for a model with speed-dependent bearings or too few DOFs for it;
    `system`: the rotor's assembled matrices, when the caller has them."""
    if rotor.speed_dependent:
        return None
    m = min(LOCATE_MODES, max_size(rotor, "general") // 2)
    if m < 1:
        return None
    s = assemble(rotor) if system is None else system
    V = system_basis(s, m, attach=bearing_dofs(rotor))
    forces = []
    for ub, study in dict.fromkeys((sp.unbalance, sp.study_unbalance) for sp in specs):
        one = PeakSpec(unbalance=ub, probe=0.0, of="x", window_hz=(0.0, 0.0), near_hz=0.0, study_unbalance=study)
        at, kg, ph = _unbalance_arrays(one, unbalance if study else None)
        U = unbalance_force(rotor, at, kg, ph)
        forces += [jnp.real(U), jnp.imag(U)]
    static = jnp.linalg.solve(0.5 * (s.K + s.K.T), jnp.stack(forces, axis=1))
    V, _ = jnp.linalg.qr(jnp.concatenate([V, static], axis=1))
    return V


class _Poles(NamedTuple):
    """A curve system in pole-residue form: X(w) = w^2 sum_k ax_k / (i w - lam_k) (and Y with
    ay), from the eigenvalues of its first-order form (see `_poles`)."""

    lam: Any
    ax: Any
    ay: Any


def _poles(c: _Curve) -> _Poles:
    """The pole-residue form of a (small) constant curve system: D(w) = K + i w C - w^2 (M - i G)
    is a quadratic pencil in s = i w, so with A = [[0, I], [-M'^-1 K, -M'^-1 C]], M' = M - i G,
    and A = W diag(lam) W^-1, Q(w) = w^2 [I 0] W diag(1 / (i w - lam)) W^-1 [0; M'^-1 U]."""
    n = c.M.shape[0]
    Mp = c.M - 1j * c.G
    top = jnp.concatenate([jnp.zeros((n, n), complex), jnp.eye(n, dtype=complex)], axis=1)
    bottom = -jnp.linalg.solve(Mp, jnp.concatenate([c.K, c.C], axis=1))
    lam, W = jnp.linalg.eig(jnp.concatenate([top, bottom], axis=0))
    b = jnp.concatenate([jnp.zeros(n, complex), jnp.linalg.solve(Mp, c.U)])
    coef = jnp.linalg.solve(W, b)
    return _Poles(lam, (c.rx @ W[:n]) * coef, (c.ry @ W[:n]) * coef)


def _pole_xy(P: _Poles, w):
    """(X, X', X'', Y, Y', Y'') at the speed w (rad/s) from the pole-residue form."""
    d = 1.0 / (1j * w - P.lam)
    out = []
    for a in (P.ax, P.ay):
        S, S1, S2 = jnp.sum(a * d), jnp.sum(-1j * a * d**2), jnp.sum(-2.0 * a * d**3)
        out.append((w**2 * S, 2.0 * w * S + w**2 * S1, 2.0 * S + 4.0 * w * S1 + w**2 * S2))
    return (*out[0], *out[1])


def _system_xy(c: _Curve, w):
    """(X, X', X'', Y, Y', Y'') at the speed w (rad/s): one factorisation of D(w) by the
    forced-response kernel (`rotorjax.forced.synchronous_derivatives`)."""
    Q, Q1, Q2 = (q[0] for q in synchronous_derivatives(c.forced, w, c.U))
    return c.rx @ Q, c.rx @ Q1, c.rx @ Q2, c.ry @ Q, c.ry @ Q1, c.ry @ Q2


def _curve_derivatives(c, spec: PeakSpec, omega):
    """p, p', p'' (d/dOmega) of the squared run-up curve at the probe, and (X, Y); `c` a
    `_Curve` (solved) or `_Poles` (summed)."""
    w = omega
    X, X1, X2, Y, Y1, Y2 = _pole_xy(c, w) if isinstance(c, _Poles) else _system_xy(c, w)

    def sq(z, z1, z2):  # |z|^2 and its two derivatives
        return (
            jnp.real(z * jnp.conj(z)),
            2.0 * jnp.real(jnp.conj(z) * z1),
            2.0 * (jnp.real(z1 * jnp.conj(z1)) + jnp.real(jnp.conj(z) * z2)),
        )

    if spec.of == "x":
        out = sq(X, X1, X2)
    elif spec.of == "y":
        out = sq(Y, Y1, Y2)
    else:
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
        out = (m * m, 2.0 * m * m1, 2.0 * (m1 * m1 + m * m2))
    k = spec.power
    if k:  # the quantity's curve: w^(2k) p, by Leibniz
        p, p1, p2 = out
        a0, a1, a2 = w ** (2 * k), 2 * k * w ** (2 * k - 1), 2 * k * (2 * k - 1) * w ** (2 * k - 2)
        out = (a0 * p, a1 * p + a0 * p1, a2 * p + 2.0 * a1 * p1 + a0 * p2)
    return out, (X, Y)


def _newton_step(c: _Curve, spec, omega):
    """Newton step on h' = 0, h = 1/p; returns (step, h'' > 0, p, (X, Y))."""
    (p, p1, p2), xy = _curve_derivatives(c, spec, omega)
    p = jnp.maximum(p, 1e-300)
    h1 = -p1 / p**2
    h2 = -p2 / p**2 + 2.0 * p1**2 / p**3
    ok = h2 > 0
    return jnp.where(ok, -h1 / jnp.where(ok, h2, 1.0), 0.0), ok, p, xy


def _grid_curve(c, spec: PeakSpec, omega):
    """The run-up curve (the quantity of `spec.of`) at the speeds `omega` (rad/s), (S,); `c`
    a `_Curve` (one solve per speed) or `_Poles`."""
    if isinstance(c, _Poles):
        d = 1.0 / (1j * omega[:, None] - c.lam[None, :])
        X, Y = omega**2 * (d @ c.ax), omega**2 * (d @ c.ay)
    else:  # the full model: every speed in one call of the forced-response kernel
        Q = c.forced.operator(omega, omega).solve((omega**2)[:, None, None] * c.U[None, :, None])[..., 0]
        X, Y = Q @ c.rx, Q @ c.ry
    f = omega**spec.power
    if spec.of == "x":
        return f * jnp.abs(X)
    if spec.of == "y":
        return f * jnp.abs(Y)
    return f * orbit_of(X, Y).major


def peak_speed(rotor: Rotor, spec: PeakSpec, measured_hz: float, unbalance: Any = None, *, basis: Any = None) -> tuple:
    """The response peak nearest `measured_hz` in `spec.window_hz` (see the module docstring).

    Arguments:
        rotor: the model (traced values welcome).
        spec: a `PeakSpec` (static).
        measured_hz: the measured peak (Hz of rotation; traced welcome): picks among the
            peaks found in the window.
        unbalance: (kg_m (U,), phase_deg (U,)) replacing the amounts and phases of
            `spec.unbalance` (traced welcome), or None.
        basis: the locating basis (`locating_basis` of the rotor, shared by several peaks);
            default: built here.

    Returns:
        (hz, amplitude, position, whirl): the peak (Hz of rotation; NaN when none),
        its value of the run-up curve (the quantity's SI unit, zero-to-peak), the 0-based
        position of the chosen peak among the window's peaks (ascending speed; -1 when
        none) and the whirl of the orbit there (+1 forward, -1 backward, 0 planar).
    """
    lo, hi = spec.window_hz
    return _peak(rotor, spec, lo, hi, measured_hz, unbalance, basis, None)


def peak_speeds(
    rotor: Rotor, specs: Sequence[PeakSpec], unbalance: Any = None, *, basis: Any = None, system: Any = None
) -> tuple:
    """`peak_speed` of every spec (near its `near_hz`), the specs of one curve (same
    unbalance, probe, `of` and quantity) in one vmapped evaluation over their windows
    (one compiled copy of the method per curve, however many peaks it has); `unbalance` is
    used by the specs with `study_unbalance`. Returns the four outputs stacked, (K,) each,
    in the order of `specs`. `basis`: `locating_basis` of the rotor; `system`: its assembled
    matrices (both built here when not given; passing them saves tracing time)."""
    specs = tuple(specs)
    if system is None and not rotor.speed_dependent:
        system = assemble(rotor)
    if basis is None:
        fixed = jax.lax.stop_gradient(rotor)
        basis = locating_basis(fixed, specs, jax.lax.stop_gradient(unbalance), system=jax.lax.stop_gradient(system))
    groups = {}
    for j, sp in enumerate(specs):
        key = dataclasses.replace(sp, window_hz=(0.0, 0.0), near_hz=0.0)
        groups.setdefault(key, []).append(j)
    parts = [None] * len(specs)
    for key, js in groups.items():
        lo = jnp.asarray([specs[j].window_hz[0] for j in js], dtype=float)
        hi = jnp.asarray([specs[j].window_hz[1] for j in js], dtype=float)
        near = jnp.asarray([specs[j].near_hz for j in js], dtype=float)
        ub = unbalance if key.study_unbalance else None
        out = jax.vmap(lambda a, b, c, key=key, ub=ub: _peak(rotor, key, a, b, c, ub, basis, system))(lo, hi, near)
        for k, j in enumerate(js):
            parts[j] = tuple(o[k] for o in out)
    return tuple(jnp.stack([p[k] for p in parts]) for k in range(4))


def _peak(rotor, spec, lo, hi, measured_hz, unbalance, basis, system):
    """`peak_speed` with the window (lo, hi) Hz and the measured value traced; `system`: the
    rotor's assembled matrices or None."""
    if system is None and not rotor.speed_dependent:
        system = assemble(rotor)
    fixed = jax.lax.stop_gradient(rotor)
    fixed_sys = jax.lax.stop_gradient(system)
    fixed_ub = None if unbalance is None else jax.lax.stop_gradient(tuple(unbalance))
    V = locating_basis(fixed, (spec,), fixed_ub, system=fixed_sys) if basis is None else jax.lax.stop_gradient(basis)
    small = _curve(fixed, spec, fixed_ub, V, fixed_sys)
    if V is not None:
        small = _poles(small)
    omega = jnp.linspace(TWO_PI * lo, TWO_PI * hi, GRID_POINTS)
    rpm = omega * (30.0 / math.pi)
    pk = find_peaks(rpm, _grid_curve(small, spec, omega), count=16)
    top = jnp.max(jnp.where(pk.valid, pk.amplitude, 0.0))
    usable = pk.valid & (pk.amplitude >= MIN_RELATIVE * top)
    dist = jnp.where(usable, jnp.abs(pk.rpm / 60.0 - measured_hz), jnp.inf)
    k = jnp.argmin(dist)
    found = jnp.any(usable)
    position = jnp.where(found, jnp.sum(usable & (jnp.arange(pk.rpm.shape[0]) < k)), -1)
    h = TWO_PI * (hi - lo) / (GRID_POINTS - 1)
    w0 = jnp.where(found, pk.rpm[k], 60.0 * 0.5 * (lo + hi)) * (math.pi / 30.0)

    def body(_, w):
        step, _, _, _ = _newton_step(small, spec, w)
        return w + jnp.clip(step, -2.0 * h, 2.0 * h)

    w = jax.lax.fori_loop(0, NEWTON_STEPS, body, w0)
    if V is not None:  # one full-model step removes the reduction's error (quadratic convergence)
        step, _, _, _ = _newton_step(_curve(fixed, spec, fixed_ub, system=fixed_sys), spec, w)
        w = w + jnp.clip(step, -2.0 * h, 2.0 * h)
    w = jax.lax.stop_gradient(w)
    step, maximum, p, (X, Y) = _newton_step(_curve(rotor, spec, unbalance, system=system), spec, w)
    w_star = w + step
    # amplitude at the (stopped) converged speed: its derivative is the partial one, which is
    # the total one at a maximum (dp/dOmega = 0 there)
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


def band_peaks(
    rotor: Rotor, spec: PeakSpec, band_hz: tuple, unbalance: Any = None, *, prominence: bool = False
) -> tuple:
    """Every peak of the run-up curve of `spec` (its probe, `of`, quantity and unbalance)
    in `band_hz` (Hz of rotation), located on `BAND_POINTS_PER_HZ` speeds per Hz and
    refined by parabolic interpolation: (hz (K,), amplitude (K,)) as numpy arrays, largest
    first (the quantity's SI unit); with `prominence` also each peak's `prominence_ratio`
    on the band's curve. For reports and checks (not differentiated)."""
    lo, hi = (float(v) for v in band_hz)
    n = max(GRID_POINTS, math.ceil(BAND_POINTS_PER_HZ * (hi - lo)) + 1)
    rpm, curve = _band_curve(rotor, spec, lo, hi, n, unbalance)
    pk = find_peaks(rpm, curve, count=32)
    ok = np.asarray(pk.valid)
    hz = np.asarray(pk.rpm)[ok] / 60.0
    amp = np.asarray(pk.amplitude)[ok]
    order = np.argsort(-amp, kind="stable")
    if not prominence:
        return hz[order], amp[order]
    grid_hz = np.asarray(rpm) / 60.0
    ratio = prominence_ratio(grid_hz, np.asarray(curve), hz[order], amp[order])
    return hz[order], amp[order], ratio


def prominence_ratio(grid_hz, curve, peak_hz, peak_amplitude) -> np.ndarray:
    """Each peak's height over its base on the sampled curve: amplitude / the higher of the two
    lowest points between the peak and the nearest higher sample on either side (or the end
    of the curve), the topographic prominence as a ratio. A resonance whose half-power points
    lie inside its valleys has a ratio of at least sqrt(2); a shoulder on a rising flank, a
    maximum of a nearly flat curve, has a ratio near 1."""
    curve = np.asarray(curve, dtype=float)
    out = []
    for f, a in zip(np.asarray(peak_hz), np.asarray(peak_amplitude)):
        k = int(np.argmin(np.abs(grid_hz - f)))
        higher = np.flatnonzero(curve > a)
        left = higher[higher < k]
        right = higher[higher > k]
        lo = curve[(left[-1] + 1 if left.size else 0) : k + 1].min()
        hi = curve[k : (right[0] if right.size else curve.size)].min()
        base = max(lo, hi)
        out.append(a / base if base > 0 else np.inf)
    return np.asarray(out, dtype=float)


def curve_on_grid(rotor: Rotor, spec: PeakSpec, band_hz: tuple, n: int, unbalance: Any = None) -> tuple:
    """The run-up curve of `spec` on n speeds over `band_hz` (Hz of rotation): (hz (n,),
    value (n,)) numpy arrays, the quantity's SI unit (reduced model, as `band_peaks`)."""
    rpm, curve = _band_curve(rotor, spec, float(band_hz[0]), float(band_hz[1]), int(n), unbalance)
    return np.asarray(rpm) / 60.0, np.asarray(curve)


@compile_bound_jit(static_argnames=("spec", "n"))
def _band_curve(rotor, spec, lo, hi, n, unbalance):
    system = None if rotor.speed_dependent else assemble(rotor)
    V = locating_basis(rotor, (spec,), unbalance, system=system)
    c = _curve(rotor, spec, unbalance, V, system)
    c = c if V is None else _poles(c)
    omega = jnp.linspace(TWO_PI * lo, TWO_PI * hi, n)
    return omega * (30.0 / math.pi), _grid_curve(c, spec, omega)


__all__ = [
    "DEFAULT_WINDOW",
    "GRID_POINTS",
    "LOCATE_MODES",
    "MIN_RELATIVE",
    "NEWTON_STEPS",
    "OFS",
    "QUANTITIES",
    "PeakSpec",
    "band_peaks",
    "curve_on_grid",
    "locating_basis",
    "peak_speed",
    "peak_speeds",
    "prominence_ratio",
]
