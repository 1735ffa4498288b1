"""kind = "mode_shape": a measured mode shape at sensor positions (optionally with its natural
frequency), as from a rap test read at a few accelerometers.

    at = [0.0, 0.45, 1.2]        # m, on nodes
    direction = "x"              # the displacement read: "x" or "y"
    values = [0.31, -0.05, 1.0]  # real, any scale and sign
    sigma = 0.02                 # std of each value after scaling to the largest |value| = 1
    rpm = 0.0                    # rotor speed of the test (default 0)
    hz = 9.8                     # optional: its natural frequency, with sigma_hz
    sigma_hz = 0.05

Pairing: at every evaluation, the predicted mode (of the `MODE_COUNT` lowest at `rpm`) whose
shape at the sensors has the largest MAC with the measured values (MAC = |p^H v|^2 /
(|p|^2 |v|^2), independent of scale and sign).

Residuals (chosen over 1 - MAC, which is flat to first order at a perfect match and gives no
covariance): the scaled component differences. The measured values are scaled to the largest
|value| = 1; the predicted sensor values p (complex for a damped or spinning mode) are scaled
by the least-squares complex factor alpha = p^H v / p^H p, which removes the arbitrary scale
and phase of a mode; one row per sensor Re(alpha p_i) - v_i, over `sigma`, then (with `hz`) the
frequency row (f - hz) / sigma_hz.

A degenerate pair (the x and y modes of an isotropic rotor at rest) has no unique shape: its
derivatives are undefined; read such a rotor's shapes with the supports' anisotropy fitted, or
at a speed that splits the pair.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from ...analyses import modes
from .._tables import ConfigError, num, on_node, string
from ._base import Kind

#: modes computed at the test speed, among which the shape is paired
MODE_COUNT = 12


@dataclasses.dataclass(frozen=True, eq=False)
class ModeShape:
    kind: str
    name: str
    at: tuple
    direction: str
    values: np.ndarray  # scaled to max |value| = 1
    sigma_value: float
    rpm: float
    hz: float | None
    sigma_hz: float | None
    dofs: tuple

    unit = "1"

    @property
    def points(self) -> int:
        return len(self.at)

    @property
    def size(self) -> int:
        return self.points + (self.hz is not None)

    @property
    def rows_measured(self) -> np.ndarray:
        return np.concatenate([self.values, [self.hz] if self.hz is not None else []])

    @property
    def rows_sigma(self) -> np.ndarray:
        return np.concatenate([np.full(self.points, self.sigma_value), [self.sigma_hz] if self.hz is not None else []])

    @property
    def rows_wrap(self) -> np.ndarray:
        return np.zeros(self.size, bool)

    @property
    def file(self) -> str:
        return f"{self.points} sensors"

    @property
    def sigma_text(self) -> str:
        return f"sigma {self.sigma_value:g}" + (f", {self.sigma_hz:g} Hz" if self.hz is not None else "")

    def describe(self) -> str:
        return KIND.describe(self)

    def predict_rows(self, rotor):
        """Predicted rows (scaled sensor values, and the frequency) on `rotor` (traceable)."""
        m = modes(rotor, self.rpm, count=min(MODE_COUNT, rotor.n_dof), reduction="full")
        P = m.shape[:, np.asarray(self.dofs)]  # (K, S)
        v = jnp.asarray(self.values)
        num_ = jnp.abs(jnp.conj(P) @ v) ** 2
        mac = num_ / (jnp.sum(jnp.abs(P) ** 2, axis=1) * (v @ v))
        k = jnp.argmax(mac)
        p = P[k]
        alpha = (jnp.conj(p) @ v) / jnp.real(jnp.conj(p) @ p)
        out = [jnp.real(alpha * p)]
        if self.hz is not None:
            out.append(m.frequency_hz[k][None])
        return jnp.concatenate(out)


class ModeShapeKind(Kind):
    name = "mode_shape"
    unit = "1"
    keys = ("at", "direction", "values", "sigma", "rpm", "hz", "sigma_hz")
    family = "direct"

    def from_table(self, table, where, ctx):
        at, values = table.get("at"), table.get("values")
        for key, v in (("at", at), ("values", values)):
            if v is None:
                raise ConfigError(f"{where}.{key}: missing required key (a list of numbers)")
            if (
                not isinstance(v, list)
                or len(v) < 2
                or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v)
            ):
                raise ConfigError(f"{where}.{key}: expected a list of at least 2 numbers, got {v!r}")
        if len(at) != len(values):
            raise ConfigError(f"{where}.values: {len(values)} values for {len(at)} positions in at, got {values!r}")
        positions = np.asarray(ctx.rotor.node_positions())
        n1 = ctx.rotor.plane_size
        direction = string(table, "direction", where, choices=("x", "y"), required=True)
        dofs = tuple(
            2 * on_node(positions, float(a), f"{where}.at[{j}]") + (0 if direction == "x" else n1)
            for j, a in enumerate(at)
        )
        v = np.asarray(values, dtype=float)
        top = np.max(np.abs(v))
        if not top > 0:
            raise ConfigError(f"{where}.values: all zero, got {values!r}")
        sigma = num(table, "sigma", where, required=True, positive=True)
        rpm = num(table, "rpm", where, default=0.0, nonnegative=True)
        hz = num(table, "hz", where, positive=True)
        sigma_hz = num(table, "sigma_hz", where, positive=True)
        if (hz is None) != (sigma_hz is None):
            have, need = ("hz", "sigma_hz") if sigma_hz is None else ("sigma_hz", "hz")
            raise ConfigError(f"{where}.{need}: missing required key (given {have} = {table[have]!r}; both or neither)")
        return [
            ModeShape(
                self.name,
                table["name"],
                tuple(float(a) for a in at),
                direction,
                v / top,
                sigma,
                rpm,
                hz,
                sigma_hz,
                dofs,
            )
        ]

    def describe(self, m):
        f = f", {m.hz:g} Hz" if m.hz is not None else ""
        return f"mode shape {m.direction} at {m.points} sensors, {m.rpm:g} rpm{f}"


KIND = ModeShapeKind()
