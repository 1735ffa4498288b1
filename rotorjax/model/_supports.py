"""Support elements: bearings (to the ground or to a housing) and housings (pedestals).

Both are `SupportElement`s (`_support_base`: the interface every consumer reads, and the
registry of support types by model-file table), in the style of ROSS's `Element`:

* `dofs(rotor)`: the global DOFs it touches (static), x DOFs first, then the y DOFs;
* `stiffness(rpm)`, `damping(rpm)`, `mass()`: small dense blocks on those DOFs, jit-able and
  differentiable in every value and table entry;
* `is_isotropic`, `is_symmetric`, `is_damped`, `is_speed_dependent`: the facts that pick an
  eigen-solver path;
* `from_table`: its reader of a `[[bearing]]` / `[[housing]]` table; `fields`, `mirror`: its
  value-path fields with their ranges and their x/y mirror.

`rotorjax.assembly.assemble(rotor, rpm)` adds every support element's blocks to the shaft's
matrices; nothing else knows what a bearing is made of.

Speed-dependent bearings carry a table: strictly increasing speeds `rpm` (static) and each
coefficient either a number or an array of the table's length. Coefficients are evaluated at
the rotor speed (synchronous whirl, as ROSS does for a speed table) by piecewise cubic Hermite
interpolation with Fritsch-Carlson slopes ("pchip", the same interpolant as
`scipy.interpolate.PchipInterpolator`) or linearly ("linear"). Outside the table the end
values are held (ROSS extrapolates from the end slopes, which can turn a stiffness negative);
`warn_outside_tables` warns once when an analysis asks for such a speed.
"""

from __future__ import annotations

import warnings
from types import MappingProxyType
from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._errors import ModelError
from .._pytree import pytree_dataclass, static
from ._fields import BEARING_FIELD_TABLE, HOUSING_FIELD_TABLE, TABLE_SPEED
from ._support_base import (
    Reader,
    SupportElement,
    block,
    concrete,
    register_support,
    same,
    support_types,
    variants,
    zero,
)

if TYPE_CHECKING:
    from ._rotor import Rotor

COEFFICIENTS = tuple(f.name for f in BEARING_FIELD_TABLE)
STIFFNESS = ("kxx", "kxy", "kyx", "kyy")
DAMPING = ("cxx", "cxy", "cyx", "cyy")
INTERPOLATIONS = ("pchip", "linear")
#: outside a speed table: "hold" the end values (rotorjax's default) or continue "linear"ly with the
#: interpolant's end slope (ROSS 3.x's `_AxisInterpolator`, written into converted ROSS models)
EXTRAPOLATIONS = ("hold", "linear")
#: the x/y twin of a support: kxx <-> kyy and cxx <-> cyy, the cross terms kept. Reflecting the
#: machine in the plane x = y swaps every xx with yy and xy with yx, but it also reverses the
#: spin (the rotations are a pseudo-vector); the machine spinning the other way has the
#: eigenvalues of the one with transposed supports (det D(-W) = det D(W)^T, G skew), which
#: swaps xy with yx back. So the twin with the same natural frequencies, critical speeds and
#: stability at the same spin swaps the direct terms only (the reflection with the cross
#: terms swapped too is the machine at minus the speed: tests/test_support_elements.py)
MIRROR = MappingProxyType({"kxx": "kyy", "kyy": "kxx", "cxx": "cyy", "cyy": "cxx"})
#: pairs whose equality keeps a support isotropic (x and y) or Hermitian (cross terms)
PAIRS = (("kxx", "kyy"), ("kxy", "kyx"))


# ---------------------------------------------------------------------------------------
def _edge_slope(h0, h1, m0, m1):
    """End slope of the Fritsch-Carlson interpolant (scipy's `PchipInterpolator._edge_case`):
    the one-sided three-point estimate, zeroed when its sign differs from the end secant and
    limited to 3x the secant when the secants change sign."""
    d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    flip = jnp.sign(d) != jnp.sign(m0)
    over = (jnp.sign(m0) != jnp.sign(m1)) & (jnp.abs(d) > 3 * jnp.abs(m0))
    return jnp.where(flip, 0.0, jnp.where(over, 3 * m0, d))


def pchip_slopes(x, y):
    """Fritsch-Carlson derivatives at the knots `x` (concrete, strictly increasing, (T,)) of
    values `y` (..., T): weighted harmonic means of neighbouring secants, zero at a local
    extremum; two knots give the secant."""
    x = np.asarray(x, dtype=float)
    h = jnp.asarray(np.diff(x))
    m = (y[..., 1:] - y[..., :-1]) / h
    if x.shape[0] == 2:
        return jnp.stack([m[..., 0], m[..., 0]], axis=-1)
    ml, mr = m[..., :-1], m[..., 1:]
    same = jnp.sign(ml) * jnp.sign(mr) > 0
    w1 = 2 * h[1:] + h[:-1]
    w2 = h[1:] + 2 * h[:-1]
    inv = (w1 / jnp.where(same, ml, 1.0) + w2 / jnp.where(same, mr, 1.0)) / (w1 + w2)
    inner = jnp.where(same, 1.0 / jnp.where(same, inv, 1.0), 0.0)
    first = _edge_slope(h[0], h[1], m[..., 0], m[..., 1])
    last = _edge_slope(h[-1], h[-2], m[..., -1], m[..., -2])
    return jnp.concatenate([first[..., None], inner, last[..., None]], axis=-1)


def interpolate(
    x: ArrayLike, y: ArrayLike, at: ArrayLike, method: str = "pchip", extrapolation: str = "hold"
) -> jax.Array:
    """Table `y` (T,) at knots `x` (concrete, strictly increasing) evaluated at `at` (any shape).

    Outside [x_0, x_T-1] `extrapolation` "hold" keeps the end values; "linear" continues with the
    interpolant's end slope (the end secant for "linear", the Fritsch-Carlson end derivative for
    "pchip": `scipy.interpolate.PchipInterpolator(...).derivative()` at the ends, as ROSS 3.x's
    tables extrapolate). Differentiable in `y` and `at`."""
    x = np.asarray(x, dtype=float)
    y = jnp.asarray(y, dtype=float)
    at = jnp.asarray(at, dtype=float)
    xc = jnp.clip(at, x[0], x[-1])
    if method == "linear" or x.shape[0] == 2:
        inside = jnp.interp(xc, jnp.asarray(x), y)
        if extrapolation == "hold":
            return inside
        first, last = (y[1] - y[0]) / (x[1] - x[0]), (y[-1] - y[-2]) / (x[-1] - x[-2])
        return inside + jnp.where(at < x[0], first, last) * (at - xc)
    d = pchip_slopes(x, y)
    if extrapolation == "linear":
        inside = interpolate(x, y, xc, "pchip")
        return inside + jnp.where(at < x[0], d[0], d[-1]) * (at - xc)
    k = jnp.clip(jnp.searchsorted(jnp.asarray(x), xc, side="right") - 1, 0, x.shape[0] - 2)
    x0, h = jnp.asarray(x)[k], jnp.asarray(np.diff(x))[k]
    t = (xc - x0) / h
    t2, t3 = t * t, t * t * t
    return (
        (2 * t3 - 3 * t2 + 1) * y[k]
        + (t3 - 2 * t2 + t) * h * d[k]
        + (-2 * t3 + 3 * t2) * y[k + 1]
        + (t3 - t2) * h * d[k + 1]
    )


def _link(k2):
    """The 4x4 block of a 2x2 spring between DOFs [a_x, b_x, a_y, b_y] (force -k (u_a - u_b)
    on a, the opposite on b), x DOFs first as `dofs` orders them."""
    s = jnp.array([[1.0, -1.0], [-1.0, 1.0]])
    top = jnp.concatenate([k2[..., 0, 0, None, None] * s, k2[..., 0, 1, None, None] * s], axis=-1)
    bot = jnp.concatenate([k2[..., 1, 0, None, None] * s, k2[..., 1, 1, None, None] * s], axis=-1)
    return jnp.concatenate([top, bot], axis=-2)


# ---------------------------------------------------------------------------------------
def _speed_table(table, where):
    """The bearing's table speeds (rpm) as a tuple, or () when it has none."""
    if "rpm" not in table:
        if "interpolation" in table:
            raise ModelError(f"{where}.interpolation: only for a speed table; give the table speeds 'rpm' too")
        if "extrapolation" in table:
            raise ModelError(f"{where}.extrapolation: only for a speed table; give the table speeds 'rpm' too")
        return ()
    rpm = table["rpm"]
    if not isinstance(rpm, list) or len(rpm) < 2:
        raise ModelError(f"{where}.rpm: expected a list of at least 2 table speeds (rpm), got {rpm!r}")
    out = []
    for j, v in enumerate(rpm):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ModelError(f"{where}.rpm[{j}]: expected a number, got {v!r}")
        TABLE_SPEED.check(float(v), f"{where}.rpm[{j}]", ModelError)
        if out and not float(v) > out[-1]:
            raise ModelError(
                f"{where}.rpm[{j}]: table speeds must be strictly increasing, got {float(v):g} after {out[-1]:g}"
            )
        out.append(float(v))
    return tuple(out)


def _coefficient(table, f, where, speeds, reader):
    """A bearing coefficient: a number, or (with table speeds) a list of their length."""
    value = table.get(f.name, 0.0)
    if isinstance(value, list):
        if not speeds:
            raise ModelError(f"{where}.{f.name}: a list of values needs the table speeds 'rpm', got {value!r}")
        if len(value) != len(speeds):
            raise ModelError(
                f"{where}.{f.name}: {len(value)} values, but the table has {len(speeds)} speeds (rpm); "
                "give one value per speed or a single number"
            )
        vals = []
        for j, v in enumerate(value):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ModelError(f"{where}.{f.name}[{j}]: expected a number, got {v!r}")
            f.check(float(v), f"{where}.{f.name}[{j}]", ModelError)
            vals.append(float(v))
        return np.asarray(vals)
    return reader.field(table, f, where, required=False, default=0.0)


class NodeBearingBlocks:
    """The blocks of a bearing at a shaft `node`, to the ground or to its `housing`, from its
    2x2 `K(rpm)` and `C(rpm)`: shared by `Bearing` and the bearing variants (a journal bearing)."""

    def dofs(self, rotor) -> tuple:
        """Global DOFs: (x, y) of the shaft node, or (x_node, x_housing, y_node, y_housing)."""
        n1 = rotor.plane_size
        if not self.housing:
            return (2 * self.node, n1 + 2 * self.node)
        hx, hy = rotor.housing_dofs(self.housing)
        return (2 * self.node, hx, n1 + 2 * self.node, hy)

    def _blocked(self, k2):
        return _link(k2) if self.housing else k2

    def stiffness(self, rpm=None, frequency=None):
        """Stiffness block on `dofs` at the speed `rpm` (N/m); independent of `frequency`."""
        return self._blocked(self.K(rpm))

    def damping(self, rpm=None, frequency=None):
        """Damping block on `dofs` at the speed `rpm` (N s/m); independent of `frequency`."""
        return self._blocked(self.C(rpm))

    def mass(self):
        """Mass block on `dofs` (a bearing has none)."""
        d = 4 if self.housing else 2
        return jnp.zeros((d, d))


@pytree_dataclass
class Bearing(NodeBearingBlocks, SupportElement):
    """A linear bearing at a shaft node: springs and dampers to the ground or to a housing.

    Stiffness `k..` in N/m, damping `c..` in N s/m; `kxy` is the force in x per unit y. Each
    coefficient is a number, or, for a speed-dependent bearing, an array of the length of the
    table speeds `rpm`.

    Arguments:
        kxx, kyy, kxy, kyx, cxx, cyy, cxy, cyx: coefficients (leaves).
        node: shaft node index (static).
        name: optional name (static).
        rpm: table speeds (rpm, strictly increasing; static); () for a constant bearing.
        interpolation: "pchip" (default, as ROSS) or "linear" (static).
        extrapolation: outside the table, "hold" the end values (default) or continue "linear"ly
            with the end slope, as ROSS does (static; written into converted ROSS models).
        housing: name of the housing the bearing connects the shaft to; "" for the ground.
    """

    kxx: float
    kyy: float
    kxy: float
    kyx: float
    cxx: float
    cyy: float
    cxy: float
    cyx: float
    node: int = static()
    name: str = static(default="")
    rpm: tuple = static(default=())
    interpolation: str = static(default="pchip")
    housing: str = static(default="")
    extrapolation: str = static(default="hold")

    table = "bearing"
    fields = BEARING_FIELD_TABLE
    mirror = MIRROR
    pairs = PAIRS
    rotor_field = "bearings"

    # ---- facts -------------------------------------------------------------------
    @property
    def is_speed_dependent(self) -> bool:
        """True when some coefficient is a table over speed."""
        return bool(self.rpm) and any(np.ndim(getattr(self, f)) > 0 for f in COEFFICIENTS)

    @property
    def is_damped(self) -> bool:
        return not all(zero(getattr(self, f)) for f in DAMPING)

    @property
    def is_symmetric(self) -> bool:
        """Undamped with kxy == kyx (at every table speed): a Hermitian pencil."""
        return not self.is_damped and same(self.kxy, self.kyx)

    @property
    def is_isotropic(self) -> bool:
        """Undamped, kxx == kyy and no cross-coupling (at every table speed)."""
        return self.is_symmetric and same(self.kxx, self.kyy) and zero(self.kxy) and zero(self.kyx)

    # ---- coefficients at a speed -------------------------------------------------
    def coefficient(self, name: str, rpm=None):
        """Coefficient `name` at the speeds `rpm` (rpm; None: at rest), shape of `rpm`."""
        value = jnp.asarray(getattr(self, name), dtype=float)
        at = jnp.asarray(0.0 if rpm is None else rpm, dtype=float)
        if value.ndim == 0:
            return jnp.broadcast_to(value, at.shape)
        return interpolate(self.rpm, value, at, self.interpolation, self.extrapolation)

    def coefficients(self, rpm=None) -> dict:
        """Every coefficient at the speeds `rpm` (rpm): {name: array of rpm's shape} (N/m, N s/m).

        The public way to plot a bearing's tables (e.g. over an undamped critical speed map).
        """
        return {f: self.coefficient(f, rpm) for f in COEFFICIENTS}

    def K(self, rpm=None):
        """2x2 stiffness [[kxx, kxy], [kyx, kyy]] at `rpm` (N/m), shape rpm.shape + (2, 2)."""
        c = self.coefficients(rpm)
        return block(c["kxx"], c["kxy"], c["kyx"], c["kyy"])

    def C(self, rpm=None):
        """2x2 damping [[cxx, cxy], [cyx, cyy]] at `rpm` (N s/m), shape rpm.shape + (2, 2)."""
        c = self.coefficients(rpm)
        return block(c["cxx"], c["cxy"], c["cyx"], c["cyy"])

    def at_speed(self, rpm) -> Bearing:
        """The constant bearing with this bearing's coefficients at the speed `rpm` (scalar)."""
        if not self.rpm:
            return self
        vals = {f: self.coefficient(f, rpm) for f in COEFFICIENTS}
        return Bearing(**vals, node=self.node, name=self.name, housing=self.housing)

    # ---- model file ---------------------------------------------------------------------
    @classmethod
    def table_keys(cls) -> tuple:
        return ("name", "at", "housing", "rpm", "interpolation", "extrapolation", *COEFFICIENTS)

    @classmethod
    def from_table(cls, table: dict, where: str, reader: Reader, seen: set) -> Bearing:
        """A `[[bearing]]` table: at, coefficients (numbers, or lists over the table speeds
        `rpm` with an `interpolation`), an optional `housing` (read before the bearings)."""
        if "type" in table:  # a bearing type of its own in this table (a journal bearing)
            kinds = variants(cls.table)
            kind = table["type"]
            if kind not in kinds:
                raise ModelError(f"{where}.type: must be one of {', '.join(kinds) or 'none'}, got {kind!r}")
            return kinds[kind].from_table(table, where, reader, seen)
        reader.keys(table, cls.table_keys(), where)
        bname = reader.name(table, where, seen, "bearing")
        node = reader.node(table, where)
        speeds = _speed_table(table, where)
        vals = {f.name: _coefficient(table, f, where, speeds, reader) for f in cls.fields}
        if speeds and not any(np.ndim(v) for v in vals.values()):
            raise ModelError(f"{where}.rpm: table speeds given but no coefficient is a list of values")
        interp = table.get("interpolation", "pchip")
        if interp not in INTERPOLATIONS:
            raise ModelError(f"{where}.interpolation: must be one of {', '.join(INTERPOLATIONS)}, got {interp!r}")
        extrap = table.get("extrapolation", "hold")
        if extrap not in EXTRAPOLATIONS:
            raise ModelError(f"{where}.extrapolation: must be one of {', '.join(EXTRAPOLATIONS)}, got {extrap!r}")
        housing = table.get("housing", "")
        housing_names = [h.name for h in reader.built.get("housing", ())]
        if not isinstance(housing, str) or (housing and housing not in housing_names):
            known = ", ".join(housing_names) or "none defined"
            raise ModelError(f"{where}.housing: unknown housing {housing!r}; housings: {known}")
        return cls(
            **vals, node=node, name=bname, rpm=speeds, interpolation=interp, housing=housing, extrapolation=extrap
        )

    def supported_nodes(self, axis: str, built: dict) -> tuple:
        """Its node, when k<axis><axis> > 0 at every table speed (through a housing: the
        housing's too)."""
        k = f"k{axis}{axis}"
        if not np.min(np.asarray(getattr(self, k))) > 0:
            return ()
        if self.housing:
            grounded = {h.name: h for h in built.get("housing", ())}
            if not float(getattr(grounded[self.housing], k)) > 0:
                return ()
        return (self.node,)


@pytree_dataclass
class Housing(SupportElement):
    """A bearing housing (pedestal): a lumped mass with springs and dampers to the ground.

    It adds two DOFs (x, y translation; no rotation) that bearings with `housing = name`
    connect the shaft to.

    An elastomer mount (rubber) has hysteretic damping: with a `loss_factor` eta its stiffness to
    the ground is complex, K (1 + i eta), at every whirl frequency w > 0 (the energy lost per
    cycle is independent of frequency). That is the same as a viscous damping eta K / w at the
    frequency w, which is how the solvers see it: the frequency-domain analyses (unbalance
    response, FRF, identification's kinds) add i eta K to the dynamic stiffness at each forcing
    frequency, and the modes (general eigen path) solve the complex-stiffness eigenproblem, so
    each mode carries eta K / w at its own frequency w (an isolated mount mode has damping
    ratio eta / 2). A loss factor is a value path (`housing.NAME.loss_factor`).

    Arguments:
        mx, my: mass in x and y (kg).
        kxx, kyy, kxy, kyx, cxx, cyy, cxy, cyx: coefficients to the ground (N/m, N s/m); the k's
            are the storage stiffness of a mount with a loss factor.
        loss_factor: hysteretic loss factor eta of the stiffness to the ground (0 <= eta < 2;
            rubber 0.05-0.3, a metal pedestal ~0.001-0.01; default 0).
        name: its name (static), referenced by bearings.
    """

    mx: float
    my: float
    kxx: float
    kyy: float
    kxy: float
    kyx: float
    cxx: float
    cyy: float
    cxy: float
    cyx: float
    loss_factor: float = 0.0
    name: str = static(default="")

    table = "housing"
    fields = HOUSING_FIELD_TABLE
    #: the x/y mirror: a bearing's, and the housing's masses in x and y
    mirror = MappingProxyType({**MIRROR, "mx": "my", "my": "mx"})
    pairs = (*PAIRS, ("mx", "my"))
    aliases = MappingProxyType({"mass": ("mx", "my")})
    own_dofs = ("x", "y")
    rotor_field = "housings"
    has_mass = True

    @property
    def is_damped(self) -> bool:
        return not all(zero(getattr(self, f)) for f in DAMPING) or self.is_hysteretic

    @property
    def is_hysteretic(self) -> bool:
        return not zero(self.loss_factor)

    def loss_stiffness(self, rpm=None):
        """eta times the stiffness to the ground on its DOFs (N/m): the imaginary part of the
        mount's complex stiffness K (1 + i eta)."""
        return jnp.asarray(self.loss_factor, dtype=float) * self.stiffness(rpm)

    @property
    def is_symmetric(self) -> bool:
        return not self.is_damped and same(self.kxy, self.kyx)

    @property
    def is_isotropic(self) -> bool:
        return (
            self.is_symmetric
            and same(self.kxx, self.kyy)
            and same(self.mx, self.my)
            and zero(self.kxy)
            and zero(self.kyx)
        )

    def coefficients(self, rpm=None) -> dict:
        at = jnp.asarray(0.0 if rpm is None else rpm, dtype=float)
        return {f: jnp.broadcast_to(jnp.asarray(getattr(self, f), dtype=float), at.shape) for f in COEFFICIENTS}

    def dofs(self, rotor) -> tuple:
        """Its own (x, y) translation DOFs."""
        return rotor.housing_dofs(self.name)

    def stiffness(self, rpm=None, frequency=None):
        """Stiffness to the ground on its DOFs (N/m)."""
        c = self.coefficients(rpm)
        return block(c["kxx"], c["kxy"], c["kyx"], c["kyy"])

    def damping(self, rpm=None, frequency=None):
        """Damping to the ground on its DOFs (N s/m)."""
        c = self.coefficients(rpm)
        return block(c["cxx"], c["cxy"], c["cyx"], c["cyy"])

    def mass(self):
        z = jnp.zeros_like(jnp.asarray(self.mx, dtype=float))
        return block(jnp.asarray(self.mx, dtype=float), z, z, jnp.asarray(self.my, dtype=float))

    @classmethod
    def from_table(cls, table: dict, where: str, reader: Reader, seen: set) -> Housing:
        """A `[[housing]]` table: a name (required), `mass` or both `mx` and `my`, coefficients."""
        reader.keys(table, cls.table_keys(), where)
        if not table.get("name"):
            raise ModelError(f"{where}.name: missing required key (bearings refer to a housing by name)")
        hname = reader.name(table, where, seen, "housing")
        f = {x.name: x for x in cls.fields}
        if "mass" in table and ("mx" in table or "my" in table):
            raise ModelError(f"{where}: give either 'mass' or both 'mx' and 'my', not both forms")
        if "mass" in table:
            mx = my = reader.field(table, f["mass"], where)
        elif "mx" in table and "my" in table:
            mx, my = reader.field(table, f["mx"], where), reader.field(table, f["my"], where)
        else:
            raise ModelError(f"{where}.mass: missing required key (or both 'mx' and 'my')")
        vals = {x.name: reader.field(table, x, where, required=False, default=0.0) for x in BEARING_FIELD_TABLE}
        eta = reader.field(table, f["loss_factor"], where, required=False, default=0.0)
        return cls(mx=mx, my=my, **vals, loss_factor=eta, name=hname)

    @classmethod
    def check_model(cls, elements: list, built: dict, where: str) -> None:
        """Every housing is used by a bearing."""
        used = {b.housing for b in built.get("bearing", ())}
        for i, h in enumerate(elements):
            if h.name not in used:
                raise ModelError(
                    f"{where}.housing[{i}].name: housing {h.name!r} is not used by any bearing "
                    f'(give a bearing housing = "{h.name}")'
                )


# in the order the model reader reads them: housings first, which bearings refer to
register_support(Housing)
register_support(Bearing)


# ---------------------------------------------------------------------------------------
def table_range(rotor: Rotor) -> tuple[float, float] | None:
    """(lowest, highest) table speed over the speed-dependent support elements (rpm), or None."""
    tables = [s.rpm for s in rotor.supports if s.is_speed_dependent]
    if not tables:
        return None
    return min(t[0] for t in tables), max(t[-1] for t in tables)


def warn_outside_tables(rotor: Rotor, rpm: ArrayLike) -> None:
    """Warn (once per support element and side) when concrete speeds `rpm` leave a bearing's
    (or another speed-dependent support's) table: there its end values are held. A table with
    `extrapolation = "linear"` (asked for in the file) is extrapolated without a warning."""
    if not concrete(rpm):
        return
    r = np.asarray(rpm, dtype=float)
    if r.size == 0:
        return
    lo, hi = float(np.min(r)), float(np.max(r))
    tabulated = [(k, i, s) for k in support_types() for i, s in enumerate(rotor.supports_of(k)) if s.is_speed_dependent]
    for kind, i, b in tabulated:
        for message in b.outside_speeds(kind, b.name or str(i), lo, hi):
            warnings.warn(message, stacklevel=3)


__all__ = [
    "COEFFICIENTS",
    "EXTRAPOLATIONS",
    "INTERPOLATIONS",
    "Bearing",
    "Housing",
    "interpolate",
    "pchip_slopes",
    "table_range",
    "warn_outside_tables",
]
