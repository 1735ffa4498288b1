"""Parameters by path: bounds, log/linear scales, transforms to an unconstrained space, links
and Gaussian priors.

Small composable pieces in the optax style: a `Transform` is a pair of pure functions
(`forward`: unconstrained -> value, `inverse`: value -> unconstrained) that `chain` composes;
a `Parameterisation` turns one unconstrained vector `u` into model values and applies them
to a rotor with `rotorjax.replace_values` (inside the traced function, so the solver
`structure` follows the values: fitting `kxx` without a link to `kyy` moves an isotropic
model to the Hermitian solver, a link keeps it isotropic).

Coordinates used throughout identification, per parameter:

* `u`, unconstrained (what the optimiser moves): bounds can never be crossed;
* `z`, natural: `ln x` for `scale = "log"`, `x` for `scale = "linear"` (priors, covariances
  and standard deviations live here);
* `x`, the physical value in SI units.

Paths are model value paths (`rotorjax.value_paths`) or the study's unbalances,
`unbalance.<name>.kg_m` (kg m) and `unbalance.<name>.phase_deg` (degrees): those are not in
the rotor; `unbalance_values` gives them to the response predictions.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..model import Rotor, get_value, replace_values

SCALES = ("log", "linear")
#: prefix of the paths of the study's unbalances, and their fields
UNBALANCE = "unbalance"
UNBALANCE_FIELDS = ("kg_m", "phase_deg")


def unbalance_path(path: str):
    """(name, field) of an `unbalance.<name>.<field>` path, else None."""
    parts = path.split(".")
    if len(parts) == 3 and parts[0] == UNBALANCE:
        return parts[1], parts[2]
    return None


class Transform(NamedTuple):
    """A bijection: `forward(u) -> x`, `inverse(x) -> u` (pure, elementwise, jit-able)."""

    forward: Callable
    inverse: Callable


def chain(*transforms: Transform) -> Transform:
    """Compose transforms: `chain(a, b).forward(u) == b.forward(a.forward(u))`."""

    def forward(u):
        for t in transforms:
            u = t.forward(u)
        return u

    def inverse(x):
        for t in reversed(transforms):
            x = t.inverse(x)
        return x

    return Transform(forward, inverse)


def exp_transform() -> Transform:
    """z -> exp(z): log scale (values stay positive)."""
    return Transform(jnp.exp, jnp.log)


def interval(lower: float, upper: float) -> Transform:
    """u in R -> lower + (upper - lower) * sigmoid(u): strictly inside (lower, upper)."""
    lower = jnp.asarray(lower, dtype=float)
    width = jnp.asarray(upper, dtype=float) - lower

    def forward(u):
        return lower + width * jax.nn.sigmoid(u)

    def inverse(x):
        p = (x - lower) / width
        return jnp.log(p) - jnp.log1p(-p)

    return Transform(forward, inverse)


def clip(lower, upper) -> Transform:
    """Clip into [lower, upper] (a guard against rounding in exp(ln x), which can land one ulp
    outside); the derivative is always 1 (the clipped amount is a constant), so a parameter
    sitting at its bound keeps its sensitivity."""
    lower = jnp.asarray(lower, dtype=float)
    upper = jnp.asarray(upper, dtype=float)

    def forward(x):
        return x + jax.lax.stop_gradient(jnp.clip(x, lower, upper) - x)

    return Transform(forward, lambda x: x)


def natural_transform(scale: str) -> Transform:
    """Natural coordinate z -> value x: `exp` for the log scale, identity for linear."""
    if scale == "log":
        return exp_transform()
    return Transform(lambda z: z, lambda x: x)


def to_natural(x, scale: str):
    """Value -> natural coordinate (ln x for log scale)."""
    return np.log(x) if scale == "log" else x


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One fitted model value (and the paths linked to it).

    Arguments:
        path: model value path (`bearing.lower.kxx`, `disk.separator.Id`, `shaft.0.od`, ...).
        lower, upper: bounds in the value's SI units, lower < upper (> 0 for log scale).
        scale: "log" (fit ln x; priors and std in ln units) or "linear".
        initial: starting value (None: the model's value); strictly inside the bounds.
        prior_sigma: std of an optional Gaussian prior centred on `initial`, in natural units
            (ln units for log scale); None for no prior.
        link: further paths that take the same value (e.g. `bearing.lower.kyy`).
        prior: the posterior's prior (`rotorjax.identify.posterior`): "uniform" over the bounds
            on the parameter's scale, "normal:MEAN:STD" or "lognormal:MEDIAN:SIGMA_LN"
            (`rotorjax.identify._prior`); the fit itself ignores it.
    """

    path: str
    lower: float
    upper: float
    scale: str = "log"
    initial: float | None = None
    prior_sigma: float | None = None
    link: tuple = ()
    prior: str = "uniform"

    @property
    def paths(self) -> tuple:
        return (self.path, *tuple(self.link))

    @property
    def natural_bounds(self):
        return float(to_natural(self.lower, self.scale)), float(to_natural(self.upper, self.scale))

    @property
    def column_scale(self) -> float:
        """Unit of the dimensionless sensitivity: 1 ln-unit (log), the bound width (linear)."""
        return 1.0 if self.scale == "log" else float(self.upper - self.lower)

    def transform(self) -> Transform:
        """u -> x for this parameter (bounded in its natural coordinate)."""
        zlo, zhi = self.natural_bounds
        return chain(interval(zlo, zhi), natural_transform(self.scale), clip(self.lower, self.upper))


@dataclasses.dataclass(frozen=True)
class Parameterisation:
    """A vector of parameters: u (unconstrained) <-> z (natural) <-> x (values) -> rotor.

    Build with `parameterise(parameters, rotor)`; it is static (hashable by identity) and
    its methods are pure functions of arrays, usable under jit, vmap and jacfwd.
    """

    parameters: tuple
    initial: tuple  # physical starting values, one per parameter
    unbalances: tuple = ()  # the study's ((name, at, kg_m, phase_deg), ...)

    @property
    def size(self) -> int:
        return len(self.parameters)

    @property
    def paths(self) -> list:
        return [p.path for p in self.parameters]

    def _bounds(self):
        zb = np.array([p.natural_bounds for p in self.parameters], dtype=float).reshape(-1, 2)
        return zb[:, 0], zb[:, 1]

    def natural_from_u(self, u):
        zlo, zhi = self._bounds()
        return interval(zlo, zhi).forward(u)

    def u_from_natural(self, z):
        zlo, zhi = self._bounds()
        return interval(zlo, zhi).inverse(z)

    def values_from_natural(self, z):
        logs = np.array([p.scale == "log" for p in self.parameters])
        x = jnp.where(logs, jnp.exp(jnp.where(logs, z, 0.0)), z)
        lo = np.array([p.lower for p in self.parameters], dtype=float)
        hi = np.array([p.upper for p in self.parameters], dtype=float)
        return clip(lo, hi).forward(x)

    def natural_from_values(self, x):
        x = np.asarray(x, dtype=float)
        logs = np.array([p.scale == "log" for p in self.parameters])
        return np.where(logs, np.log(np.where(logs, x, 1.0)), x)

    def values(self, u):
        """Physical values x (SI) for an unconstrained vector u."""
        return self.values_from_natural(self.natural_from_u(u))

    def init(self, x=None):
        """The unconstrained vector u of values `x` (default: the starting values)."""
        x = self.initial if x is None else x
        return self.u_from_natural(jnp.asarray(self.natural_from_values(x)))

    def apply_values(self, rotor, x):
        """`rotor` with every parameter (and its links) set to the values `x` (traceable).

        A parameter and its linked paths receive the same array object, which is what
        `replace_values` needs to keep a linked kxx/kyy pair isotropic.
        """
        values = {}
        for i, p in enumerate(self.parameters):
            xi = x[i]
            for path in p.paths:
                if unbalance_path(path) is None:
                    values[path] = xi
        return replace_values(rotor, values) if values else rotor

    def unbalance_values(self, x):
        """(kg_m (U,), phase_deg (U,)) of the study's unbalances at values `x` (the fitted
        ones replaced; traceable), or None when the study has none."""
        if not self.unbalances:
            return None
        names = [u[0] for u in self.unbalances]
        kg = [jnp.asarray(u[2], dtype=float) for u in self.unbalances]
        ph = [jnp.asarray(u[3], dtype=float) for u in self.unbalances]
        for i, p in enumerate(self.parameters):
            for path in p.paths:
                hit = unbalance_path(path)
                if hit is not None:
                    k = names.index(hit[0])
                    (kg if hit[1] == "kg_m" else ph)[k] = x[i]
        return jnp.stack(kg), jnp.stack(ph)

    def apply(self, rotor, u):
        """`rotor` with the values of the unconstrained vector u."""
        return self.apply_values(rotor, self.values(u))

    def prior_residuals(self, z):
        """(z - z0) / prior_sigma for the parameters that have a prior (natural units)."""
        idx = [i for i, p in enumerate(self.parameters) if p.prior_sigma is not None]
        if not idx:
            return jnp.zeros((0,))
        z0 = self.natural_from_values(self.initial)[idx]
        s = np.array([self.parameters[i].prior_sigma for i in idx], dtype=float)
        return (z[np.array(idx)] - z0) / s

    @property
    def column_scales(self) -> np.ndarray:
        return np.array([p.column_scale for p in self.parameters], dtype=float)

    def at_bound(self, z, fraction: float = 1e-3) -> list:
        """'lower' / 'upper' / None per parameter: within `fraction` of the natural range."""
        zlo, zhi = self._bounds()
        t = (np.asarray(z) - zlo) / (zhi - zlo)
        return ["lower" if ti < fraction else "upper" if ti > 1 - fraction else None for ti in t]


def base_value(rotor: Rotor, unbalances: Sequence, path: str) -> float:
    """The model's (or the study unbalance's) value at `path`."""
    hit = unbalance_path(path)
    if hit is None:
        return float(np.asarray(get_value(rotor, path)))
    u = next(u for u in unbalances if u[0] == hit[0])
    return float(u[2] if hit[1] == "kg_m" else u[3])


def parameterise(parameters: Sequence[Parameter], rotor: Rotor, unbalances: Sequence = ()) -> Parameterisation:
    """A `Parameterisation` of `parameters` on `rotor` (initial: given, else the model's, or
    the value of the study's unbalance in `unbalances`, ((name, at, kg_m, phase_deg), ...))."""
    parameters = tuple(parameters)
    unbalances = tuple(tuple(u) for u in unbalances)
    initial = tuple(
        float(p.initial) if p.initial is not None else base_value(rotor, unbalances, p.path) for p in parameters
    )
    return Parameterisation(parameters=parameters, initial=initial, unbalances=unbalances)


__all__ = [
    "SCALES",
    "UNBALANCE_FIELDS",
    "Parameter",
    "Parameterisation",
    "Transform",
    "chain",
    "clip",
    "exp_transform",
    "interval",
    "natural_transform",
    "parameterise",
    "unbalance_path",
]
