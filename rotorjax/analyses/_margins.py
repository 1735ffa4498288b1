"""API 684 amplification factors and separation margins of the unbalance response peaks
(`separation_margins`): the run-up curve of `rotorjax.analyses._response` at a probe, its
peaks refined by Newton's method and their half-power speeds by bisection, every solve by the
forced-response kernel (`rotorjax.forced`: the grid in one call, each Newton step one
factorisation with the curve's speed derivatives, `synchronous_derivatives`).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import AnalysisError
from .._pytree import pytree_dataclass
from ..forced import forced_system, synchronous_derivatives
from ..model import Rotor
from ._common import ArrayLike, is_concrete, rad_s_to_rpm, rpm_to_rad_s
from ._response import DIRECTIONS, Unbalance, _find_peaks, node_index, orbit_of, unbalance_force, unbalance_response

#: below this amplification factor a resonance needs no separation margin (critically damped)
AF_NO_MARGIN = 2.5
#: gradient-stopped Newton steps refining a peak from the grid (then one traced step)
PEAK_NEWTON_STEPS = 8
#: bisection steps refining a half-power speed inside its grid interval (then one traced step)
HALF_POWER_BISECTIONS = 60
POSITIONS = {-1: "below", 0: "inside", 1: "above"}


def required_margin_pct(af, position):
    """Required separation margin (%) of a resonance with amplification factor `af`.

    API 684 (SP6.8.2.10; API 617), as ROSS's report implemented it: none for AF < 2.5;
    otherwise min(16, 17 (1 - 1 / (AF - 1.5))) for a resonance below the operating range and
    min(26, 10 + 17 (1 - 1 / (AF - 1.5))) above it (`position` -1 below, +1 above; inside
    the range the rule of the nearer end applies, given as -1 or +1 by the caller).
    """
    af = jnp.asarray(af, dtype=float)
    base = 17.0 * (1.0 - 1.0 / jnp.where(af > AF_NO_MARGIN, af - 1.5, 1.0))
    req = jnp.where(position > 0, jnp.minimum(26.0, 10.0 + base), jnp.minimum(16.0, base))
    return jnp.where(af < AF_NO_MARGIN, 0.0, req)


@pytree_dataclass
class SeparationMargins:
    """Resonance peaks of an unbalance run-up with their API 684 amplification factors and
    separation margins against an operating speed range (each array (P,), padded; `valid`
    marks the peaks).

    Fields:
        rpm: peak (resonance) speed Nc (rpm).
        amplitude: peak value of the run-up curve (m, zero-to-peak).
        n1_rpm, n2_rpm: half-power speeds (amplitude = peak / sqrt 2) below and above the peak.
        amplification_factor: AF = Nc / (N2 - N1) (half-power method).
        position: -1 below, 0 inside, +1 above the operating range.
        required_margin_pct: required separation margin (%), see `required_margin_pct`.
        actual_margin_pct: (Nmin - Nc) / Nc below, (Nc - Nmax) / Nmax above (x 100); inside
            the range minus the distance to the nearer end in the same measure.
        passes: actual >= required.
        valid: which entries are peaks with both half-power speeds inside the grid.
        operating_rpm: (Nmin, Nmax).
    """

    rpm: jax.Array
    amplitude: jax.Array
    n1_rpm: jax.Array
    n2_rpm: jax.Array
    amplification_factor: jax.Array
    position: jax.Array
    required_margin_pct: jax.Array
    actual_margin_pct: jax.Array
    passes: jax.Array
    valid: jax.Array
    operating_rpm: jax.Array

    def listed(self):
        """One dict per valid peak (concrete only)."""
        out = []
        for i, ok in enumerate(np.asarray(self.valid)):
            if ok:
                g = lambda a, i=i: float(np.asarray(a)[i])
                out.append(
                    dict(
                        rpm=g(self.rpm),
                        amplitude_m=g(self.amplitude),
                        n1_rpm=g(self.n1_rpm),
                        n2_rpm=g(self.n2_rpm),
                        amplification_factor=g(self.amplification_factor),
                        position=POSITIONS[int(np.asarray(self.position)[i])],
                        required_margin_pct=g(self.required_margin_pct),
                        actual_margin_pct=g(self.actual_margin_pct),
                        passes=bool(np.asarray(self.passes)[i]),
                    )
                )
        return out


def _curve_fn(rotor, U, probe_node, of):
    """(p, derivs, grid): p(Omega), the squared run-up curve at the probe (|X|^2, |Y|^2 or
    major^2) at one speed; derivs(Omega) = (p, p', p'') (d/dOmega, from one factorisation:
    `rotorjax.forced.synchronous_derivatives`); grid(omega) = p at the speeds omega (S,)."""
    fs = forced_system(rotor)  # assembled once, solved at every Omega asked for
    n1 = rotor.plane_size

    def curve(X, Y):
        if of == "x":
            return jnp.real(X * jnp.conj(X))
        if of == "y":
            return jnp.real(Y * jnp.conj(Y))
        return orbit_of(X, Y).major ** 2

    def grid(w):
        w = jnp.atleast_1d(w)
        Q = fs.operator(w, w).solve((w**2)[:, None, None] * U[None, :, None])[..., 0]
        return curve(Q[:, 2 * probe_node], Q[:, n1 + 2 * probe_node])

    def derivs(w):
        Q = [q[0] for q in synchronous_derivatives(fs, w, U)]
        (X, X1, X2), (Y, Y1, Y2) = ([q[k] for q in Q] for k in (2 * probe_node, n1 + 2 * probe_node))
        # the curve along the second-order Taylor polynomials of X, Y in Omega: p's derivatives at 0
        local = lambda t: curve(X + t * X1 + 0.5 * t * t * X2, Y + t * Y1 + 0.5 * t * t * Y2)
        d1 = jax.grad(local)
        return local(0.0), d1(0.0), jax.grad(d1)(0.0)

    return (lambda w: grid(w)[0]), derivs, grid


@partial(jax.jit, static_argnames=("of", "count"))
def _margins(rotor, at, kg_m, phase_deg, rpm, probe_node, operating, of, count):
    fixed = jax.lax.stop_gradient(rotor)
    U = unbalance_force(rotor, at, kg_m, phase_deg)
    Uf = jax.lax.stop_gradient(U)
    pf, df, grid = _curve_fn(fixed, Uf, probe_node, of)
    pt, dt, _ = _curve_fn(rotor, U, probe_node, of)
    w_grid = rpm_to_rad_s(rpm)
    curve = jnp.sqrt(grid(w_grid))
    pk = _find_peaks(rpm, curve, count, 0.0)
    S = rpm.shape[0]
    h = jnp.max(jnp.diff(w_grid))

    def one(idx, valid, r0):
        # refine the peak: Newton on (1/p)' = 0 (gradient stopped), one traced step
        def newton(w, derivs):
            q, q1, q2 = derivs(w)
            q = jnp.maximum(q, 1e-300)
            h1 = -q1 / q**2
            h2 = -q2 / q**2 + 2.0 * q1**2 / q**3
            ok = h2 > 0
            return jnp.where(ok, -h1 / jnp.where(ok, h2, 1.0), 0.0), ok

        def body(_, w):
            step, _ = newton(w, df)
            return w + jnp.clip(step, -2 * h, 2 * h)

        w = jax.lax.stop_gradient(jax.lax.fori_loop(0, PEAK_NEWTON_STEPS, body, rpm_to_rad_s(r0)))
        step_f, maximum = newton(w, df)
        conv = jnp.abs(step_f) <= 1e-9 * w
        # the traced step: d1, d2 of h = 1/p at w with the model traced
        q, q1, q2 = dt(w)
        qf, q1f, q2f = jax.lax.stop_gradient((q, q1, q2))
        h2f = -q2f / qf**2 + 2.0 * q1f**2 / qf**3
        h1 = -q1 / q**2
        wc = w - h1 / jnp.where(maximum, h2f, 1.0)
        peak = pt(jax.lax.stop_gradient(wc))  # a maximum: its total derivative is the partial one
        target = 0.5 * peak  # half power: amplitude / sqrt 2

        def half(side):
            # grid interval bracketing the crossing nearest the peak on this side
            below = curve**2 < 0.5 * jax.lax.stop_gradient(peak)
            ids = jnp.arange(S)
            wcf = jax.lax.stop_gradient(wc)
            if side < 0:  # [last grid speed below half power left of the peak, the peak]
                j = jnp.max(jnp.where(below & (w_grid < wcf), ids, -1))
                ok = j >= 0
                ends = (w_grid[jnp.maximum(j, 0)], wcf)
            else:  # [the peak, first grid speed below half power right of it]
                j = jnp.min(jnp.where(below & (w_grid > wcf), ids, S))
                ok = j < S
                ends = (wcf, w_grid[jnp.minimum(j, S - 1)])
            tf = jax.lax.stop_gradient(target)
            g = lambda x: pf(x) - tf

            def bis(_, ab):
                a, b = ab
                m = 0.5 * (a + b)
                inside_above = g(m) > 0  # above half power: toward the peak
                if side < 0:
                    return jnp.where(inside_above, a, m), jnp.where(inside_above, m, b)
                return jnp.where(inside_above, m, a), jnp.where(inside_above, b, m)

            a, b = jax.lax.fori_loop(0, HALF_POWER_BISECTIONS, bis, ends)
            x0 = jax.lax.stop_gradient(0.5 * (a + b))
            slope = jax.lax.stop_gradient(df(x0)[1])
            ok = ok & (jnp.abs(slope) > 0)
            return x0 - (pt(x0) - target) / jnp.where(ok, slope, 1.0), ok

        w1, ok1 = half(-1)
        w2, ok2 = half(1)
        good = valid & maximum & conv & ok1 & ok2
        return wc, jnp.sqrt(peak), w1, w2, good

    # padding slots start from a finite speed: their (discarded) values stay finite, so that
    # reverse-mode derivatives do not meet 0 x NaN
    start = jnp.where(pk.valid, pk.rpm, rpm[S // 2])
    wc, amp, w1, w2, good = jax.vmap(one)(jnp.where(pk.valid, pk.index, S // 2), pk.valid, start)
    nc, n1, n2 = rad_s_to_rpm(wc), rad_s_to_rpm(w1), rad_s_to_rpm(w2)
    af = nc / jnp.where(good, n2 - n1, 1.0)
    lo, hi = operating[0], operating[1]
    position = jnp.where(nc < lo, -1, jnp.where(nc > hi, 1, 0)).astype(jnp.int32)
    d_below, d_above = (lo - nc) / nc, (nc - hi) / hi
    nearer = jnp.where(position != 0, position, jnp.where(-d_below < -d_above, -1, 1))
    actual = 100.0 * jnp.where(position < 0, d_below, jnp.where(position > 0, d_above, jnp.maximum(d_below, d_above)))
    required = required_margin_pct(af, nearer)
    nan = jnp.nan
    return SeparationMargins(
        rpm=jnp.where(good, nc, nan),
        amplitude=jnp.where(good, amp, nan),
        n1_rpm=jnp.where(good, n1, nan),
        n2_rpm=jnp.where(good, n2, nan),
        amplification_factor=jnp.where(good, af, nan),
        position=position,
        required_margin_pct=jnp.where(good, required, nan),
        actual_margin_pct=jnp.where(good, actual, nan),
        passes=good & (actual >= required),
        valid=good,
        operating_rpm=operating,
    )


def separation_margins(
    rotor: Rotor,
    unbalance: Unbalance | tuple | Sequence[Unbalance | tuple],
    rpm: ArrayLike,
    *,
    probe: float,
    operating: tuple[float, float],
    of: str = "major",
    count: int = 8,
) -> SeparationMargins:
    """API 684 amplification factors and separation margins of the unbalance response peaks.

    The run-up curve at `probe` (orbit major semi-axis, or the x or y amplitude) on the grid
    `rpm` locates the peaks; each is refined by Newton's method on the reciprocal of the
    squared curve, and its half-power speeds (amplitude = peak / sqrt 2) by bisection in
    their grid interval; one last traced Newton step of each makes the peak speed, the
    half-power speeds and AF = Nc / (N2 - N1) differentiable (implicit-function
    derivatives; jit, vmap and grad work). A peak whose half-power speed is not inside the
    grid is not valid.

    Arguments:
        rotor: the model (it needs damping for finite peaks).
        unbalance: as for `unbalance_response`.
        rpm: increasing speed grid (rpm), fine enough to separate the peaks.
        probe: axial position of the probed node (m).
        operating: (min, max) operating speed range (rpm), 0 < min <= max.
        of: "major", "x" or "y" (static).
        count: peak slots returned (static).

    Returns:
        A `SeparationMargins`.
    """
    if of not in ("major", *DIRECTIONS):
        raise AnalysisError(f"of: must be one of major, x, y, got {of!r}")
    r = unbalance_response(rotor, unbalance, rpm)  # validates the unbalance and the grid
    if r.rpm.shape[0] < 3:
        raise AnalysisError(f"rpm: need at least 3 speeds to find peaks, got {r.rpm.shape[0]}")
    if is_concrete(r.rpm) and not np.all(np.diff(np.asarray(r.rpm)) > 0):
        raise AnalysisError("rpm: the speed grid must be strictly increasing for peak finding")
    try:
        lo, hi = (float(v) for v in operating)
    except (TypeError, ValueError):
        raise AnalysisError(f"operating: expected (min rpm, max rpm), got {operating!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo <= hi):
        raise AnalysisError(f"operating: expected 0 < min <= max finite (rpm), got {operating!r}")
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise AnalysisError(f"count: must be a positive integer, got {count!r}")
    probe_node = node_index(rotor.node_positions(), probe, "probe")
    return _margins(
        rotor,
        r.unbalance_at,
        r.unbalance_kg_m,
        r.unbalance_phase_deg,
        r.rpm,
        jnp.asarray(probe_node),
        jnp.asarray([lo, hi]),
        of,
        int(count),
    )


__all__ = ["SeparationMargins", "required_margin_pct", "separation_margins"]
