"""Steady-state synchronous unbalance response over a speed grid (one compiled call).

Conventions (see `rotorjax.assembly` for the DOF ordering and `rotorjax.model` for the axes):
spin is +Omega about +z; the rotor's angle at time t is Omega t from +x towards +y. An
unbalance `kg_m` (mass x eccentricity, kg m) at phase `phase_deg` lies at angle
Omega t + phase from +x, so its centrifugal force

    Fx = kg_m Omega^2 cos(Omega t + phase),   Fy = kg_m Omega^2 sin(Omega t + phase)

turns with the spin (a FORWARD rotating force). With q(t) = Re(Q e^{i Omega t}) and
sin(a) = Re(-i e^{i a}), its complex amplitude is Omega^2 kg_m e^{i phase} at the node's ux
DOF and -i times that at its uy DOF (plane a index 2 node, plane b index n1 + 2 node; no
moment: a static unbalance). The steady state solves

    (K - Omega^2 M + i Omega (C + Omega G)) Q = Omega^2 U

at every speed. Amplitudes are zero-to-peak; a phase phi means x(t) = |X| cos(Omega t + phi),
measured like the unbalance phase (the response lags the unbalance by phase - phi).

The solve is the forced-response kernel's (`rotorjax.forced`); the API 684 separation margins
of the peaks are in `rotorjax.analyses._margins`.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import AnalysisError
from .._pytree import pytree_dataclass
from .._validate import node_on_shaft
from ..forced import forced_system
from ..model import Rotor, warn_outside_tables
from ._common import ArrayLike, is_concrete, rpm_to_rad_s

#: relative size below which one circular component of an orbit is roundoff (set to zero)
CIRCLE_TOLERANCE = 1e-8
KINDS = ("displacement", "velocity", "acceleration")
DIRECTIONS = ("x", "y")


# ---------------------------------------------------------------------------------------
# differentiable magnitudes and angles, finite (zero-gradient) at exactly zero
def complex_magnitude(z: ArrayLike) -> jax.Array:
    """|z|, with a finite (zero) derivative at z = 0 where `jnp.abs` gives NaN."""
    s = jnp.real(z) ** 2 + jnp.imag(z) ** 2
    pos = s > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, s, 1.0)), 0.0)


def complex_phase(z: ArrayLike) -> jax.Array:
    """arg z (rad), 0 with a zero derivative at z = 0 where `jnp.angle` gives NaN."""
    pos = (jnp.real(z) ** 2 + jnp.imag(z) ** 2) > 0
    zs = jnp.where(pos, z, 1.0)
    return jnp.where(pos, jnp.angle(zs), 0.0)


_abs, _angle = complex_magnitude, complex_phase


# ---------------------------------------------------------------------------------------
@pytree_dataclass
class Unbalance:
    """A static unbalance.

    Arguments:
        at: axial position of its node (m).
        kg_m: mass x eccentricity (kg m), > 0.
        phase_deg: angular position at t = 0, from +x towards +y (degrees).
    """

    at: float
    kg_m: float
    phase_deg: float = 0.0


def _as_unbalances(unbalance: Any) -> list:
    if isinstance(unbalance, Unbalance):
        return [unbalance]
    if isinstance(unbalance, (tuple, list)) and unbalance and not isinstance(unbalance[0], (Unbalance, tuple, list)):
        unbalance = [unbalance]  # a single (at, kg_m[, phase_deg]) tuple
    try:
        items = list(unbalance)
    except TypeError:
        raise AnalysisError(f"unbalance: expected an Unbalance or a list of them, got {unbalance!r}") from None
    if not items:
        raise AnalysisError("unbalance: at least one unbalance is needed, got none")
    out = []
    for i, u in enumerate(items):
        if isinstance(u, Unbalance):
            out.append(u)
        elif isinstance(u, (tuple, list)) and len(u) in (2, 3):
            out.append(Unbalance(*u))
        else:
            raise AnalysisError(
                f"unbalance[{i}]: expected Unbalance(at, kg_m, phase_deg) or (at, kg_m[, phase_deg]), got {u!r}"
            )
    return out


def node_index(positions: ArrayLike, at: ArrayLike, name: str = "at") -> Any:
    """Index of the node at axial position `at` (m) (nearest node; traced-safe).

    When `positions` and `at` are concrete, raises AnalysisError unless `at` is on a node
    (within `rotorjax._validate.NODE_TOLERANCE` of the shaft length), naming the nearest nodes.
    """
    positions = jnp.asarray(positions, dtype=float)
    if is_concrete((positions, at)):
        p = np.asarray(positions)
        a = np.asarray(at, dtype=float)
        if a.ndim != 0 or not np.isfinite(a):
            raise AnalysisError(f"{name}: expected a finite axial position (m), got {at!r}")
        return node_on_shaft(p, float(a), name, AnalysisError)
    return jnp.argmin(jnp.abs(positions - at))


# ---------------------------------------------------------------------------------------
@pytree_dataclass
class Orbit:
    """Elliptic orbit of a node over one revolution, per speed (each array (S,)).

    Fields:
        major, minor: semi-axes (m, or m/s, m/s^2 for a velocity/acceleration orbit), >= 0.
        inclination_deg: angle of the major axis from +x towards +y, in (-90, 90] (0 for a
            circle).
        whirl: +1 forward (turning with the spin), -1 backward, 0 none (planar, or at rest).
        forward, backward: radii of the forward and backward circular components
            (major = forward + backward, minor = |forward - backward|); a component below
            `CIRCLE_TOLERANCE` (1e-8) of the other is set to 0 (roundoff of a circular orbit).

    Derivatives: `major` and `minor` have a kink at an exactly circular orbit (isotropic
    rotor) for perturbations that make it elliptic; there the derivative returned is that
    of the forward radius alone.
    """

    major: jax.Array
    minor: jax.Array
    inclination_deg: jax.Array
    whirl: jax.Array
    forward: jax.Array
    backward: jax.Array


@jax.jit
def orbit_of(X: ArrayLike, Y: ArrayLike) -> Orbit:
    """The orbit x + i y = Re(X e^{i theta}) + i Re(Y e^{i theta}) of complex amplitudes X, Y.

    Written as F e^{i theta} + B e^{-i theta} with F = (X + iY) / 2 and B = conj(X - iY) / 2;
    e^{i theta} turns with the spin, so |F| > |B| is forward whirl.
    """
    F = 0.5 * (X + 1j * Y)
    B = 0.5 * jnp.conj(X - 1j * Y)
    # a component below CIRCLE_TOLERANCE of the other is roundoff of a circular orbit (an
    # isotropic rotor's solve leaves |B| / |F| ~ 1e-10 near resonance): count it as zero,
    # with zero derivative, so that derivatives of `major` and `minor` at a circle are those
    # of |F| alone instead of roundoff's arbitrary direction (a circle is a kink of the
    # semi-axes for perturbations that make it elliptic)
    f, b = _abs(F), _abs(B)
    f, b = jnp.where(f <= CIRCLE_TOLERANCE * b, 0.0, f), jnp.where(b <= CIRCLE_TOLERANCE * f, 0.0, b)
    F, B = jnp.where(f > 0, F, 0.0), jnp.where(b > 0, B, 0.0)
    major = f + b
    d = f - b
    minor = jnp.abs(d)
    planar = minor <= 1e-9 * major
    whirl = jnp.where((major > 0) & ~planar, jnp.sign(d), 0).astype(jnp.int32)
    incl = jnp.degrees(0.5 * _angle(F * B))
    incl = jnp.where(incl <= -90.0, incl + 180.0, incl)
    return Orbit(major=major, minor=minor, inclination_deg=incl, whirl=whirl, forward=f, backward=b)


@pytree_dataclass
class Peaks:
    """Peaks of a curve over a speed grid, ascending in speed, padded to a fixed count.

    Fields:
        rpm: refined peak speeds (rpm), `inf` in padding entries.
        amplitude: refined peak values (units of the curve), 0 in padding entries.
        index: grid index of each peak's highest sample (-1 in padding entries).
        valid: which entries are peaks.
    """

    rpm: jax.Array
    amplitude: jax.Array
    index: jax.Array
    valid: jax.Array

    def listed(self) -> list[tuple[float, float]]:
        """[(rpm, amplitude), ...] of the valid peaks (concrete only)."""
        v = np.asarray(self.valid)
        return [(float(r), float(a)) for r, a, ok in zip(np.asarray(self.rpm), np.asarray(self.amplitude), v) if ok]


def find_peaks(rpm: ArrayLike, amplitude: ArrayLike, *, count: int | None = None, min_relative: float = 0.0) -> Peaks:
    """Local maxima of `amplitude` over the grid `rpm`, refined by parabolic interpolation.

    A peak is an interior sample higher than its left neighbour and not lower than its right
    one (and above `min_relative` x the curve's maximum); the parabola through it and its two
    neighbours (any spacing) gives the refined speed and value, which are differentiable in
    the amplitudes (jit, vmap and grad work; `count` is static).

    Arguments:
        rpm: increasing speed grid (rpm), shape (S,).
        amplitude: curve values, shape (S,).
        count: entries returned (static); default S // 2, enough for every possible peak.
        min_relative: ignore maxima below this fraction of the largest sample.

    Returns:
        A `Peaks` (valid peaks first, in ascending speed).

    Example::

        >>> import numpy as np, rotorjax as rj
        >>> x = np.linspace(0.0, 4.0, 41)
        >>> rj.find_peaks(x, np.exp(-((x - 1.23) ** 2) / 0.1), count=2).listed()
        [(1.229..., 0.998...)]
    """
    rpm = jnp.asarray(rpm, dtype=float)
    a = jnp.asarray(amplitude)
    if rpm.ndim != 1 or a.shape != rpm.shape:
        raise AnalysisError(f"amplitude: expected the shape of rpm {tuple(rpm.shape)}, got {tuple(a.shape)}")
    S = rpm.shape[0]
    if count is None:
        count = max(S // 2, 1)
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise AnalysisError(f"count: must be a positive integer, got {count!r}")
    if is_concrete(rpm) and S > 1 and not np.all(np.diff(np.asarray(rpm)) > 0):
        raise AnalysisError("rpm: the speed grid must be strictly increasing for peak finding")
    if S < 3:
        z = jnp.zeros(count)
        return Peaks(rpm=z + jnp.inf, amplitude=z, index=-jnp.ones(count, jnp.int32), valid=z > 1)
    return _find_peaks(rpm, a, count, min_relative)


@partial(jax.jit, static_argnames=("count",))
def _find_peaks(rpm, a, count, min_relative):
    mid = a[1:-1]
    high = jnp.where(min_relative > 0, mid >= min_relative * jnp.max(a), True)
    is_peak = (mid > a[:-2]) & (mid >= a[2:]) & high
    n = jnp.sum(is_peak)
    idx = jnp.nonzero(is_peak, size=count, fill_value=0)[0] + 1
    valid = jnp.arange(count) < n
    x0, x1, x2 = rpm[idx - 1], rpm[idx], rpm[idx + 1]
    y0, y1, y2 = a[idx - 1], a[idx], a[idx + 1]
    # p(x) = y1 + b d + c d^2 with d = x - x1, through the three samples
    d0, d2 = x0 - x1, x2 - x1
    s0, s2 = (y0 - y1) / d0, (y2 - y1) / d2
    c = (s2 - s0) / (d2 - d0)
    b = s0 - c * d0
    concave = c < 0
    cs = jnp.where(concave, c, -1.0)
    xv = jnp.where(concave, x1 - b / (2 * cs), x1)
    yv = jnp.where(concave, y1 - b**2 / (4 * cs), y1)
    return Peaks(
        rpm=jnp.where(valid, xv, jnp.inf),
        amplitude=jnp.where(valid, yv, 0.0),
        index=jnp.where(valid, idx, -1).astype(jnp.int32),
        valid=valid,
    )


# ---------------------------------------------------------------------------------------
@pytree_dataclass
class UnbalanceResponse:
    """Steady-state unbalance response q(t) = Re(Q e^{i Omega t}) over a speed grid.

    Fields:
        rpm: speeds (rpm), shape (S,).
        q: complex displacement amplitudes (m, rad) at every DOF in the global ordering
            (`rotorjax.assembly`), shape (S, N).
        positions: axial positions of the nodes (m), shape (n_nodes,).
        unbalance_at, unbalance_kg_m, unbalance_phase_deg: the unbalances, each (U,).

    Every helper is a differentiable function of the fields (jit, vmap, grad); a probe
    position `at` (m) must be on a node.
    """

    rpm: jax.Array
    q: jax.Array
    positions: jax.Array
    unbalance_at: jax.Array
    unbalance_kg_m: jax.Array
    unbalance_phase_deg: jax.Array

    @property
    def omega(self) -> jax.Array:
        """Speeds (rad/s), shape (S,)."""
        return rpm_to_rad_s(self.rpm)

    def node(self, at: ArrayLike) -> Any:
        """Index of the node at axial position `at` (m)."""
        return node_index(self.positions, at)

    def _factor(self, kind: str):
        if kind not in KINDS:
            raise AnalysisError(f"kind: must be one of {', '.join(KINDS)}, got {kind!r}")
        w = self.omega
        return {"displacement": jnp.ones_like(w), "velocity": 1j * w, "acceleration": -(w**2)}[kind]

    def node_amplitudes(self, at: ArrayLike, *, kind: str = "displacement") -> tuple:
        """Complex (ux, uy, rx, ry) at the node at `at`, each (S,) (m, rad; per second for
        velocity, per second squared for acceleration)."""
        i = self.node(at)
        n1 = self.q.shape[-1] // 2
        f = self._factor(kind)
        q = self.q
        return (f * q[:, 2 * i], f * q[:, n1 + 2 * i], -f * q[:, n1 + 2 * i + 1], f * q[:, 2 * i + 1])

    def displacement(self, at: ArrayLike) -> tuple:
        """Complex displacement amplitudes (X, Y) at `at` (m), each (S,)."""
        ux, uy, _, _ = self.node_amplitudes(at)
        return ux, uy

    def velocity(self, at: ArrayLike) -> tuple:
        """Complex velocity amplitudes (i Omega X, i Omega Y) at `at` (m/s), each (S,)."""
        ux, uy, _, _ = self.node_amplitudes(at, kind="velocity")
        return ux, uy

    def _component(self, at, direction, kind):
        if direction not in DIRECTIONS:
            raise AnalysisError(f"direction: must be one of {', '.join(DIRECTIONS)}, got {direction!r}")
        ux, uy, _, _ = self.node_amplitudes(at, kind=kind)
        return ux if direction == "x" else uy

    def amplitude(self, at: ArrayLike, direction: str = "x", *, kind: str = "displacement") -> jax.Array:
        """Zero-to-peak amplitude |X| (or |Y|) at `at` over the grid, (S,): m, m/s or m/s^2."""
        return _abs(self._component(at, direction, kind))

    def phase_deg(self, at: ArrayLike, direction: str = "x", *, kind: str = "displacement") -> jax.Array:
        """Phase phi (degrees, in (-180, 180]) with x(t) = |X| cos(Omega t + phi), (S,)."""
        return jnp.degrees(_angle(self._component(at, direction, kind)))

    def orbit(self, at: ArrayLike, *, kind: str = "displacement") -> Orbit:
        """The orbit ellipse of the node at `at` at every speed of the grid (an `Orbit`)."""
        ux, uy, _, _ = self.node_amplitudes(at, kind=kind)
        return orbit_of(ux, uy)

    def orbit_points(self, at: ArrayLike, points: int = 73, *, kind: str = "displacement") -> tuple:
        """(x, y) of the node at `at` over one revolution, each (S, points): t = 0 first."""
        ux, uy, _, _ = self.node_amplitudes(at, kind=kind)
        e = jnp.exp(1j * jnp.linspace(0.0, 2 * jnp.pi, points))
        return jnp.real(ux[:, None] * e), jnp.real(uy[:, None] * e)

    def peaks(
        self,
        at: ArrayLike,
        *,
        of: str = "major",
        kind: str = "displacement",
        count: int | None = None,
        min_relative: float = 0.0,
    ) -> Peaks:
        """Peaks of the run-up curve at `at`: of the orbit's major semi-axis (`of="major"`)
        or of the x or y amplitude; see `find_peaks`."""
        if of == "major":
            curve = self.orbit(at, kind=kind).major
        elif of in DIRECTIONS:
            curve = self.amplitude(at, of, kind=kind)
        else:
            raise AnalysisError(f"of: must be one of major, x, y, got {of!r}")
        return find_peaks(self.rpm, curve, count=count, min_relative=min_relative)


def unbalance_force(rotor: Rotor, at: ArrayLike, kg_m: ArrayLike, phase_deg: ArrayLike) -> jax.Array:
    """Complex unbalance force pattern U (per Omega^2: N s^2 = kg m) in the global ordering.

    Arguments:
        rotor: the model (for its nodes).
        at, kg_m, phase_deg: arrays (U,) of axial positions (m, nearest node), mass x
            eccentricity (kg m) and phase (degrees).

    Returns:
        U, shape (N,) complex: kg_m e^{i phase} at ux and -i kg_m e^{i phase} at uy.
    """
    pos = rotor.node_positions()
    nodes = jnp.argmin(jnp.abs(pos[None, :] - jnp.asarray(at, dtype=float)[:, None]), axis=1)
    u = jnp.asarray(kg_m, dtype=float) * jnp.exp(1j * jnp.radians(jnp.asarray(phase_deg, dtype=float)))
    n1 = rotor.plane_size
    U = jnp.zeros(rotor.n_dof, dtype=complex)
    return U.at[2 * nodes].add(u).at[n1 + 2 * nodes].add(-1j * u)


@jax.jit
def response_to_unbalance_arrays(
    rotor: Rotor, at: ArrayLike, kg_m: ArrayLike, phase_deg: ArrayLike, rpm: ArrayLike
) -> UnbalanceResponse:
    """`unbalance_response` with the unbalances as arrays (positions `at` in m, amounts `kg_m` in
    kg m, phases in degrees, each (U,)) so that amounts and phases can be traced (fitted)."""
    U = unbalance_force(rotor, at, kg_m, phase_deg)
    w = rpm_to_rad_s(rpm)
    # every speed in one call of the forced-response kernel (node by node where it pays)
    q = forced_system(rotor).operator(w, w).solve((w**2)[:, None, None] * U[None, :, None])[..., 0]
    return UnbalanceResponse(
        rpm=rpm,
        q=q,
        positions=rotor.node_positions(),
        unbalance_at=at,
        unbalance_kg_m=kg_m,
        unbalance_phase_deg=phase_deg,
    )


def unbalance_response(
    rotor: Rotor,
    unbalance: Unbalance | tuple | Sequence[Unbalance | tuple],
    rpm: ArrayLike,
) -> UnbalanceResponse:
    """Steady-state synchronous response of `rotor` to one or more unbalances over `rpm`.

    Solves (K - Omega^2 M + i Omega (C + Omega G)) Q = Omega^2 U at every speed in one
    compiled call of the forced-response kernel (`rotorjax.forced`: node by node where the
    supports allow it and it pays, no loop over speeds; speed-dependent bearings with their
    coefficients at each speed); see the module docstring for the sign conventions.
    Works under jit, vmap and grad (with respect to any model value, the
    unbalance amounts and phases; positions pick nodes and have no derivative).

    Arguments:
        rotor: the model (bearing damping C enters; any supports).
        unbalance: an `Unbalance`, a tuple (at, kg_m[, phase_deg]) or a list of either.
        rpm: speed grid (rpm), 1-D.

    Returns:
        An `UnbalanceResponse`.

    Example (1 g m of unbalance on the ACWW 1000 separator, run up to 1000 rpm: the undamped
    orbit of the separator node peaks at the forward 1X critical speed, 689 rpm; a rotating
    unbalance force does not excite the backward one at 515 rpm)::

        >>> import numpy as np, rotorjax as rj
        >>> rotor = rj.examples.acww1000()
        >>> r = rj.unbalance_response(rotor, rj.Unbalance(at=1.2, kg_m=1e-3), np.linspace(0.0, 1000.0, 201))
        >>> [round(rpm, -1) for rpm, _ in r.peaks(1.2).listed()]
        [690.0]
    """
    items = _as_unbalances(unbalance)
    rpm = jnp.atleast_1d(jnp.asarray(rpm, dtype=float))
    if rpm.ndim != 1:
        raise AnalysisError(f"rpm: expected a 1-D array of speeds, got shape {tuple(rpm.shape)}")
    if is_concrete(rpm) and not np.all(np.isfinite(np.asarray(rpm))):
        raise AnalysisError(f"rpm: speeds must be finite, got {np.asarray(rpm)!r}")
    if rotor.speed_dependent:
        warn_outside_tables(rotor, rpm)
    positions = rotor.node_positions()
    for i, u in enumerate(items):
        node_index(positions, u.at, f"unbalance[{i}].at")
        if is_concrete(u.kg_m):
            v = np.asarray(u.kg_m, dtype=float)
            if v.ndim != 0 or not np.isfinite(v) or v <= 0:
                raise AnalysisError(f"unbalance[{i}].kg_m: must be a finite number > 0 (kg m), got {u.kg_m!r}")
        if is_concrete(u.phase_deg):
            v = np.asarray(u.phase_deg, dtype=float)
            if v.ndim != 0 or not np.isfinite(v):
                raise AnalysisError(f"unbalance[{i}].phase_deg: must be a finite number (degrees), got {u.phase_deg!r}")
    stack = lambda f: jnp.stack([jnp.asarray(getattr(u, f), dtype=float) for u in items])
    return response_to_unbalance_arrays(rotor, stack("at"), stack("kg_m"), stack("phase_deg"), rpm)


__all__ = [
    "Orbit",
    "Peaks",
    "Unbalance",
    "UnbalanceResponse",
    "find_peaks",
    "node_index",
    "orbit_of",
    "unbalance_force",
    "unbalance_response",
]
