"""Sensitivities of natural frequencies and critical speeds to every numeric model value."""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from .._pytree import pytree_dataclass, static
from ..eigen import choose_solver, critical, prepare, solve, solver_path
from ..model import Rotor, check_path, get_value, replace_values, value_paths
from ._common import ArrayLike, check_count, check_speeds, rad_s_to_rpm, rpm_to_rad_s


@pytree_dataclass
class Sensitivity:
    """First derivatives of the lowest modes and critical speeds with respect to model values.

    Fields:
        values: the model values, shape (P,), in the order of `paths`.
        frequency_hz: the modes' damped natural frequencies at `rpm` (Hz), shape (count,).
        whirl: their whirl (+1 forward, -1 backward, 0 none).
        derivative: d f / d p (Hz per SI unit of p), shape (count, P).
        normalised: d ln f / d ln p = (p / f) df/dp, shape (count, P); 0 where p = 0
            (there only `derivative` is meaningful).
        critical_rpm: critical speeds below `max_rpm` (rpm), shape (C,) with inf padding.
        critical_whirl, critical_valid: as in `CriticalSpeeds`.
        critical_derivative: d rpm / d p, shape (C, P); critical_normalised likewise.
        paths: the value paths (static).
        solver: the solver path (static). Derivatives of an isotropic model with respect to
            kxx or kyy alone are those of its circular whirl modes (at rest: the mean over the
            degenerate pair, which is not differentiable one by one).
    """

    rpm: jax.Array
    values: jax.Array
    frequency_hz: jax.Array
    whirl: jax.Array
    derivative: jax.Array
    normalised: jax.Array
    critical_rpm: jax.Array
    critical_whirl: jax.Array
    critical_valid: jax.Array
    critical_derivative: jax.Array
    critical_normalised: jax.Array
    paths: tuple = static()
    solver: str = static()

    def ranked(
        self, mode: int, *, critical_speed: bool = False, top: int | None = None
    ) -> list[tuple[str, float | None, float]]:
        """[(path, normalised, derivative), ...] for one mode (0-based), largest |normalised| first
        (values that are 0 follow, ranked by |derivative|)."""
        norm = np.asarray(self.critical_normalised if critical_speed else self.normalised)[mode]
        der = np.asarray(self.critical_derivative if critical_speed else self.derivative)[mode]
        vals = np.asarray(self.values)
        nonzero = vals != 0
        order = sorted(
            range(len(self.paths)), key=lambda j: (not nonzero[j], -abs(norm[j]) if nonzero[j] else -abs(der[j]))
        )
        rows = [(self.paths[j], float(norm[j]) if nonzero[j] else None, float(der[j])) for j in order]
        return rows[:top] if top else rows


def _normalise(d, f, p):
    return jnp.where((p != 0)[None, :], d * p[None, :] / jnp.where(f == 0, 1.0, f)[:, None], 0.0)


@partial(jax.jit, static_argnames=("paths", "count", "solver"))
def _sensitivity(rotor, x, rpm, max_rpm, paths, count, solver):
    def build(v):
        return replace_values(rotor, dict(zip(paths, v)), structure=rotor.structure)

    def freqs(v):
        sol = solve(prepare(build(v), solver), rpm_to_rad_s(rpm))
        return sol.omega_d[:count] / (2 * jnp.pi), sol.whirl[:count]

    def crits(v):
        c = critical(build(v), 1.0, solver_path(solver).critical_path)
        rpm_c = rad_s_to_rpm(c.omega)
        return jnp.where(jnp.isfinite(rpm_c), rpm_c, 0.0), (rpm_c, c.whirl)

    f, wh = freqs(x)
    df = jax.jacfwd(lambda v: freqs(v)[0])(x)
    dc, (rc, cw) = jax.jacfwd(crits, has_aux=True)(x)
    valid = jnp.isfinite(rc) & (rc <= max_rpm)
    dc = jnp.where(valid[:, None], dc, 0.0)
    return Sensitivity(
        rpm=jnp.asarray(rpm, dtype=float),
        values=x,
        frequency_hz=f,
        whirl=wh,
        derivative=df,
        normalised=_normalise(df, f, x),
        critical_rpm=rc,
        critical_whirl=cw,
        critical_valid=valid,
        critical_derivative=dc,
        critical_normalised=_normalise(dc, jnp.where(valid, rc, 1.0), x),
        paths=paths,
        solver=solver,
    )


def sensitivity(
    rotor: Rotor,
    rpm: ArrayLike = 0.0,
    *,
    count: int = 6,
    paths: Sequence[str] | None = None,
    max_rpm: ArrayLike = 10000.0,
    solver: str | None = None,
) -> Sensitivity:
    """Sensitivities of the lowest `count` modes at `rpm` and of the 1X critical speeds below
    `max_rpm` to model values, by forward-mode differentiation (`jax.jacfwd`), one jitted call.

    Arguments:
        rotor: the model.
        rpm: speed of the modes (rpm).
        count: number of modes.
        paths: value paths to differentiate with respect to (default: every numeric value,
            `rotorjax.value_paths(rotor)`).
        max_rpm: highest critical speed of interest (rpm).
        solver: None (from the model) or a more general path.

    Returns:
        A `Sensitivity`.

    Example (which values move the ACWW 1000 rotor's first mode at rest the most)::

        >>> import rotorjax as rj
        >>> s = rj.sensitivity(rj.examples.acww1000(), count=1)
        >>> [(p, round(n, 3)) for p, n, _ in s.ranked(0, top=3)]
        [('shaft.0.od', ...), ...]
    """
    check_speeds("rpm", rpm)
    count = check_count(count, rotor.n_dof)
    paths = tuple(value_paths(rotor) if paths is None else [check_path(rotor, p) for p in paths])
    x = jnp.stack([jnp.asarray(get_value(rotor, p), dtype=float) for p in paths])
    return _sensitivity(rotor, x, rpm, max_rpm, paths, count, choose_solver(rotor, solver))


__all__ = ["Sensitivity", "sensitivity"]
