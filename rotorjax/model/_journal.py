"""Fluid-film plain journal bearings from their geometry: `[[bearing]] type = "journal"`.

A `JournalBearing` is a `SupportElement` whose eight coefficients follow, at every rotor speed,
from the static equilibrium of the journal under its `load` and the linearised film force
about it (isothermal, incompressible, laminar, aligned journal). It lives in the `[[bearing]]`
table (a *variant* of `Bearing`, chosen by `type`; `register_variant`), so its value paths are
`bearing.<name>.radial_clearance`, `.viscosity`, `.length`, `.diameter` and `.load`.

Convention. Spin is +Omega about +z (x toward y). `load_direction` is the direction of the
static load acting on the journal, an angle alpha from +x toward +y. The journal centre settles
at the eccentricity e = eps c at the attitude angle phi from the load direction toward the spin.
The textbook's coefficients (below) are in the frame (u, v) with the load along -v and the spin
from u toward v: with `load_direction = "-y"` (270 degrees) that frame is x, y, and otherwise the
blocks in x, y are R K_uv R^T and R C_uv R^T with R the rotation by alpha - 270 degrees. ROSS's
`CylindricalBearing` (weight "positive in the -Y direction") puts the same expressions into x, y
unrotated: its frame is rotorjax's with `load_direction = "-y"` (not x along the load: the
direct term that grows without bound as eps -> 1, b_vv and a_vv, is the one along the load).

Models.

* `"short"` (Ocvirk's short bearing, Gumbel / half-Sommerfeld film: the pi film of positive
  pressure). Friswell, Penny, Garvey & Lees, *Dynamics of Rotating Machines* (2010), section
  5.5.2: the modified Sommerfeld number Ss = D Omega mu L^3 / (8 W c^2) (their eq. 5.77), the
  eccentricity ratio from the quartic in eps^2 (eq. 5.78; solved here in its equivalent
  monotone log form, below), the attitude angle tan phi = pi sqrt(1 - eps^2) / (4 eps)
  (eq. 5.79), and the dimensionless stiffness a_ij and damping b_ij (eq. 5.80 / 5.81):
  K = (W / c) a, C = (W / (c Omega)) b.
* `"finite"`: the isothermal Reynolds equation on a (theta, z) grid, Gumbel condition
  (the full-Sommerfeld solution with its negative pressures set to zero, integrated over the
  positive region), the equilibrium by Newton's method on the film force, and K, C the
  Jacobians of the film force with respect to the journal's displacement and velocity by
  `jax.jacfwd` (`rotorjax.model._reynolds`). Options: `grooves = "two-axial"` (two axial grooves
  of `groove_arc` degrees centred 90 degrees from the load, zero pressure over them) and
  `cavitation = "swift-stieber"` (the Reynolds condition as a linear complementarity problem,
  with grooves), checked against Lund & Thomsen (1978) in the tests.

Equilibrium. The eccentricity (short) or journal position (finite) is found by a bounded
iteration whose iterates carry no derivative: derivatives come from the implicit function
theorem (`jax.custom_jvp` of the short bearing's eccentricity equation; `jax.lax.custom_root`
for the finite bearing), so grads with respect to clearance, viscosity, length, diameter and
load are those of the exact equilibrium.

At rest. The film has no stiffness at zero speed (eps -> 1 as Omega -> 0): below the bearing's
`min_rpm` (default 60 rpm) its coefficients are those at `min_rpm`, and an analysis asking for
a slower concrete speed warns once (`outside_speeds`). A rotor held only by journal bearings
has no well-posed rest-frequency analysis (0 rpm modes are those of the film at `min_rpm`).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .._errors import ModelError
from .._pytree import pytree_dataclass, static
from ._fields import Field
from ._short_bearing import modified_sommerfeld, short_attitude, short_dimensionless, short_eccentricity
from ._support_base import Reader, SupportElement, block, concrete, register_variant
from ._supports import Bearing, NodeBearingBlocks

#: the journal bearing's numeric fields (value paths)
JOURNAL_FIELDS = (
    Field("diameter", "m", "journal diameter", low=0.0, strict=True),
    Field("length", "m", "bearing length", low=0.0, strict=True),
    Field("radial_clearance", "m", "radial clearance", low=0.0, strict=True),
    Field("viscosity", "Pa s", "lubricant dynamic viscosity", low=0.0, strict=True),
    Field("load", "N", "static load on the journal", low=0.0, strict=True),
)
MODELS = ("short", "finite")
#: cavitation conditions of the finite model
CAVITATION = ("gumbel", "swift-stieber")
#: groove layouts of the finite model: none (a plain 360-degree film), or two axial grooves at
#: 90 degrees from the load (the horizontal split of a gravity-loaded bearing)
GROOVES = ("none", "two-axial")
_DIRECTIONS = {"x": 0.0, "y": 90.0, "-x": 180.0, "-y": 270.0}
#: the default speed below which the coefficients are held (rpm)
MIN_RPM = 60.0
#: eccentricity ratios at or beyond this are refused when a model is read (the film would be
#: thinner than 1e-4 of the clearance, below any surface finish: the film theory does not hold)
MAX_ECCENTRICITY = 1.0 - 1e-4
_COEFFICIENTS = ("kxx", "kxy", "kyx", "kyy", "cxx", "cxy", "cyx", "cyy")


def _rotate(a, alpha):
    """R A R^T for the 2x2 blocks A (..., 2, 2) and the rotation R by alpha (rad)."""
    c, s = jnp.cos(alpha), jnp.sin(alpha)
    R = jnp.array([[c, -s], [s, c]])
    return R @ a @ R.T


# ---- the support element ------------------------------------------------------------------
@pytree_dataclass
class JournalBearing(NodeBearingBlocks, SupportElement):
    """A plain fluid-film journal bearing at a shaft node, from its geometry.

    Arguments:
        diameter, length, radial_clearance (m), viscosity (Pa s), load (N): leaves.
        node: shaft node index (static).
        name: optional name (static).
        load_direction: direction of the static load on the journal, degrees from +x toward
            +y (static).
        model: "short" or "finite" (static).
        min_rpm: speed below which the coefficients are held (rpm, static).
        speed_range: (low, high) rpm the rotor runs over (static): reduced bases and critical
            speed searches start from the coefficients at its middle.
        grid: (theta points, axial points over half the length) of the finite model (static).
        grooves: "none" or "two-axial" (finite model, static): two axial grooves of
            `groove_arc` degrees centred 90 degrees from the load, pressure zero over them.
        groove_arc: the grooves' arc in degrees (static).
        cavitation: "gumbel" or "swift-stieber" (finite model, static; Swift-Stieber needs
            grooves).
        housing: name of the housing the bearing connects the shaft to; "" for the ground.
    """

    diameter: float
    length: float
    radial_clearance: float
    viscosity: float
    load: float
    node: int = static()
    name: str = static(default="")
    load_direction: float = static(default=0.0)
    model: str = static(default="short")
    min_rpm: float = static(default=MIN_RPM)
    speed_range: tuple = static(default=(MIN_RPM, 6000.0))
    grid: tuple = static(default=(96, 8))
    grooves: str = static(default="none")
    groove_arc: float = static(default=20.0)
    cavitation: str = static(default="gumbel")
    housing: str = static(default="")

    table = "bearing"
    fields = JOURNAL_FIELDS
    rotor_field = "bearings"
    variant = "journal"

    # ---- facts ------------------------------------------------------------------------
    @property
    def rpm(self) -> tuple:
        """The speed range (rpm) the solvers take as the element's table range."""
        return tuple(self.speed_range)

    @property
    def is_speed_dependent(self) -> bool:
        return True

    @property
    def is_damped(self) -> bool:
        return True

    @property
    def is_symmetric(self) -> bool:
        return False

    @property
    def is_isotropic(self) -> bool:
        return False

    # ---- equilibrium and coefficients ----------------------------------------------------
    def _omega(self, rpm):
        at = jnp.asarray(0.0 if rpm is None else rpm, dtype=float)
        return jnp.maximum(at, self.min_rpm) * (jnp.pi / 30.0)

    def sommerfeld(self, rpm=None):
        """The modified Sommerfeld number Ss at the speeds `rpm` (held below `min_rpm`)."""
        return modified_sommerfeld(
            self.diameter, self.length, self.radial_clearance, self.viscosity, self.load, self._omega(rpm)
        )

    def equilibrium(self, rpm=None) -> tuple:
        """(eccentricity ratio, attitude angle in rad) at the speeds `rpm`, each rpm's shape."""
        if self.model == "short":
            eps = short_eccentricity(-jnp.log(self.sommerfeld(rpm)))
            return eps, short_attitude(eps)
        from ._reynolds import finite_equilibrium

        return finite_equilibrium(self._dimensionless_load(rpm), self.length / self.diameter, self.grid, self._film)

    @property
    def _film(self):
        """The finite model's (cavitation, groove arc in degrees or 0)."""
        return (self.cavitation, float(self.groove_arc) if self.grooves == "two-axial" else 0.0)

    def _dimensionless_load(self, rpm):
        """W / (mu Omega R L (R / c)^2), the finite model's load scale."""
        r = 0.5 * self.diameter
        return self.load / (self.viscosity * self._omega(rpm) * r * self.length * (r / self.radial_clearance) ** 2)

    def textbook_frame(self, rpm=None) -> tuple:
        """(K, C) in the textbook frame (load along -v, spin from u toward v), rpm.shape + (2, 2)."""
        w, c = self.load, self.radial_clearance
        omega = self._omega(rpm)
        if self.model == "short":
            eps, _ = self.equilibrium(rpm)
            a, b = short_dimensionless(eps)
        else:
            from ._reynolds import finite_dimensionless

            a, b = finite_dimensionless(
                self._dimensionless_load(rpm), self.length / self.diameter, self.grid, self._film
            )
        K = (w / c) * block(*a)
        C = (w / (c * omega))[..., None, None] * block(*b)
        return K, C

    def K(self, rpm=None):
        """2x2 stiffness [[kxx, kxy], [kyx, kyy]] at `rpm` (N/m), shape rpm.shape + (2, 2)."""
        return _rotate(self.textbook_frame(rpm)[0], jnp.deg2rad(self.load_direction - 270.0))

    def C(self, rpm=None):
        """2x2 damping at `rpm` (N s/m), shape rpm.shape + (2, 2)."""
        return _rotate(self.textbook_frame(rpm)[1], jnp.deg2rad(self.load_direction - 270.0))

    def coefficients(self, rpm=None) -> dict:
        """Every coefficient at the speeds `rpm`: {kxx, kxy, kyx, kyy, cxx, ...: rpm's shape}."""
        K, C = self.K(rpm), self.C(rpm)
        out = {}
        for X, p in ((K, "k"), (C, "c")):
            for i, a in enumerate("xy"):
                for j, b in enumerate("xy"):
                    out[f"{p}{a}{b}"] = X[..., i, j]
        return out

    def coefficient(self, name: str, rpm=None):
        return self.coefficients(rpm)[name]

    def at_speed(self, rpm):
        """The constant `Bearing` with this bearing's coefficients at the speed `rpm` (scalar)."""
        return Bearing(**self.coefficients(rpm), node=self.node, name=self.name, housing=self.housing)

    def supported_nodes(self, axis: str, built: dict) -> tuple:
        """Its node in both axes (a film has direct stiffness at every speed > 0)."""
        if self.housing:
            grounded = {h.name: h for h in built.get("housing", ())}
            if not float(getattr(grounded[self.housing], f"k{axis}{axis}")) > 0:
                return ()
        return (self.node,)

    def outside_speeds(self, kind: str, name: str, lo: float, hi: float) -> list:
        """Warnings for concrete speeds below `min_rpm` (the coefficients held there)."""
        if lo < self.min_rpm:
            return [
                f"{kind} {name!r}: a journal bearing's film has no stiffness at rest; speeds below its "
                f"min_rpm ({self.min_rpm:g} rpm) use the coefficients at {self.min_rpm:g} rpm"
            ]
        return []

    # ---- model file ----------------------------------------------------------------------
    @classmethod
    def table_keys(cls) -> tuple:
        return (
            "name",
            "at",
            "type",
            "housing",
            "load_direction",
            "model",
            "min_rpm",
            "speed_range",
            "grid",
            "grooves",
            "groove_arc",
            "cavitation",
            *(f.name for f in cls.fields),
        )

    @classmethod
    def from_table(cls, table: dict, where: str, reader: Reader, seen: set) -> JournalBearing:
        """A `[[bearing]]` table with `type = "journal"` (see the module docstring)."""
        reader.keys(table, cls.table_keys(), where)
        bname = reader.name(table, where, seen, "bearing")
        node = reader.node(table, where)
        vals = {f.name: reader.field(table, f, where) for f in cls.fields}
        model = table.get("model", "short")
        if model not in MODELS:
            raise ModelError(f"{where}.model: must be one of {', '.join(MODELS)}, got {model!r}")
        alpha = _direction(table.get("load_direction", "x"), f"{where}.load_direction")
        min_rpm = reader.number(table, "min_rpm", where, required=False, default=MIN_RPM)
        if not min_rpm > 0:
            raise ModelError(f"{where}.min_rpm: must be > 0 (the film has no stiffness at rest), got {min_rpm}")
        rng = table.get("speed_range", [min_rpm, max(100 * min_rpm, 6000.0)])
        if (
            not isinstance(rng, list)
            or len(rng) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in rng)
            or not 0 <= rng[0] < rng[1]
        ):
            raise ModelError(f"{where}.speed_range: expected [low, high] rpm with 0 <= low < high, got {rng!r}")
        grid = table.get("grid", [96, 8])
        if not (
            isinstance(grid, list)
            and len(grid) == 2
            and all(isinstance(g, int) and not isinstance(g, bool) for g in grid)
            and grid[0] >= 16
            and grid[0] % 2 == 0
            and grid[1] >= 2
        ):
            raise ModelError(f"{where}.grid: expected [theta points (even, >= 16), axial points (>= 2)], got {grid!r}")
        grooves = table.get("grooves", "none")
        if grooves not in GROOVES:
            raise ModelError(f"{where}.grooves: must be one of {', '.join(GROOVES)}, got {grooves!r}")
        cavitation = table.get("cavitation", "gumbel")
        if cavitation not in CAVITATION:
            raise ModelError(f"{where}.cavitation: must be one of {', '.join(CAVITATION)}, got {cavitation!r}")
        arc = reader.number(table, "groove_arc", where, required=False, default=20.0)
        if model != "finite" and ("grooves" in table or "cavitation" in table or "groove_arc" in table):
            raise ModelError(f'{where}: grooves, groove_arc and cavitation are options of model = "finite"')
        if cavitation == "swift-stieber" and grooves == "none":
            raise ModelError(f'{where}.cavitation: swift-stieber needs grooves = "two-axial" (the pads\' edges)')
        if grooves != "none":
            cells = arc * grid[0] / 720.0  # theta cells over half a groove
            if not (0 < arc < 180 and abs(cells - round(cells)) < 1e-9 and cells >= 1):
                raise ModelError(
                    f"{where}.groove_arc: half the arc must be a positive whole number of theta cells "
                    f"(360 / {grid[0]} degrees) and the arc below 180, got {arc!r}"
                )
        housing = table.get("housing", "")
        housing_names = [h.name for h in reader.built.get("housing", ())]
        if not isinstance(housing, str) or (housing and housing not in housing_names):
            known = ", ".join(housing_names) or "none defined"
            raise ModelError(f"{where}.housing: unknown housing {housing!r}; housings: {known}")
        b = cls(
            **vals,
            node=node,
            name=bname,
            load_direction=alpha,
            model=model,
            min_rpm=float(min_rpm),
            speed_range=(float(rng[0]), float(rng[1])),
            grid=tuple(grid),
            grooves=grooves,
            groove_arc=float(arc),
            cavitation=cavitation,
            housing=housing,
        )
        b.check(where)
        return b

    def check(self, where: str) -> None:
        """One-line ModelError unless the film carries the load at `min_rpm` (the slowest speed
        the coefficients are evaluated at, where the eccentricity is largest) with an eccentricity
        ratio below MAX_ECCENTRICITY (concrete values only)."""
        if not all(concrete(getattr(self, f.name)) for f in self.fields):
            return
        eps = float(np.asarray(self.equilibrium(self.min_rpm)[0]))
        if not eps < MAX_ECCENTRICITY:
            raise ModelError(
                f"{where}.load: {float(self.load):g} N is more than the film carries at min_rpm "
                f"({self.min_rpm:g} rpm): eccentricity ratio {eps:.6f} reaches 1 (raise min_rpm, the "
                "clearance ratio or the viscosity)"
            )


def _direction(value, where) -> float:
    """A load direction: "x", "-x", "y", "-y" or degrees from +x toward +y."""
    if isinstance(value, str):
        if value not in _DIRECTIONS:
            raise ModelError(f"{where}: must be one of x, -x, y, -y or an angle in degrees, got {value!r}")
        return _DIRECTIONS[value]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise ModelError(f"{where}: must be one of x, -x, y, -y or an angle in degrees, got {value!r}")
    return float(value)


register_variant(JournalBearing)


__all__ = [
    "CAVITATION",
    "GROOVES",
    "JOURNAL_FIELDS",
    "MAX_ECCENTRICITY",
    "MODELS",
    "JournalBearing",
    "modified_sommerfeld",
    "short_attitude",
    "short_dimensionless",
    "short_eccentricity",
]
