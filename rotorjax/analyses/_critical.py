"""Critical speeds computed directly (one eigenproblem per whirl direction, no sweep)."""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import AnalysisError
from .._pytree import pytree_dataclass, static
from ..eigen import choose_solver, critical, solver_path
from ..model import Rotor, warn_outside_tables
from ..reduction import DEFAULT_TOLERANCE, basis_name, reduced_critical
from ._common import ArrayLike, is_concrete, rad_s_to_rpm, whirl_labels
from ._reduce import plan_reduction

#: `critical_speeds` reduces automatically only from this many DOFs
CRITICAL_AUTO_MIN_DOF = 600
#: number of lowest critical speeds the reduction error is controlled for
CRITICAL_CHECKED = 6


@pytree_dataclass
class CriticalSpeeds:
    """Synchronous critical speeds for excitation order `order`, ascending.

    Fields:
        rpm: critical speeds (rpm), shape (M,); `inf` for modes that never become critical
            (gyroscopic stiffening); entries above `max_rpm` are kept but not `valid`.
        whirl: +1 forward, -1 backward.
        valid: finite and at most `max_rpm`.
        order: excitation order n (whirl frequency = n x spin).
        error_estimate: estimated max relative error of the lowest critical speeds against
            the full model (0 for the full model).
        solver: the eigen-solver path used: "isotropic" or "hermitian" (the critical-speed
            pencils are undamped; a "general" model is solved on the hermitian path).
        undamped: True where the model has damping or cross-coupled stiffness, which these
            critical speeds ignore (its symmetric, undamped part is solved).
        method: "full" or "reduced(m=...)" or "reduced(m=...,q=...)" (`rotorjax.reduction.basis_spec`).
    """

    rpm: jax.Array
    whirl: jax.Array
    valid: jax.Array
    order: jax.Array
    error_estimate: jax.Array
    solver: str = static()
    undamped: bool = static(default=False)
    method: str = static(default="full")

    @property
    def hz(self) -> jax.Array:
        """Critical speeds as rotation frequency (Hz)."""
        return self.rpm / 60.0

    def listed(self) -> list[tuple[float, str]]:
        """[(rpm, 'forward'|'backward'), ...] of the valid critical speeds (concrete only)."""
        v = np.asarray(self.valid)
        return list(zip(np.asarray(self.rpm)[v].tolist(), whirl_labels(np.asarray(self.whirl)[v])))


@partial(jax.jit, static_argnames=("solver", "m"))
def _critical(rotor, order, max_rpm, solver, m, error_estimate, Phi):
    path = solver_path(solver).critical_path
    sol = critical(rotor, order, path) if m is None else reduced_critical(rotor, order, path, m, Phi)
    rpm = rad_s_to_rpm(sol.omega)
    return CriticalSpeeds(
        rpm=rpm,
        whirl=sol.whirl,
        valid=jnp.isfinite(rpm) & (rpm <= max_rpm),
        order=jnp.asarray(order, dtype=float),
        error_estimate=jnp.asarray(error_estimate, dtype=float),
        solver=path,
        undamped=solver_path(solver).critical_ignores_damping,
        method="full" if m is None else basis_name(m),
    )


def critical_speeds(
    rotor: Rotor,
    *,
    order: ArrayLike = 1.0,
    max_rpm: ArrayLike = jnp.inf,
    solver: str | None = None,
    reduction: str | int | tuple[int, int] = "auto",
    tolerance: float = DEFAULT_TOLERANCE,
) -> CriticalSpeeds:
    """Critical speeds where a whirl frequency equals `order` x spin, up to `max_rpm`.

    Solved directly as a generalized eigenproblem in Omega^2 (see `rotorjax.eigen.critical`):
    no sweep, no Newton iteration, differentiable (jit, vmap, grad). With speed-dependent
    bearings, each critical speed is the fixed point where it meets `order` x speed with the
    coefficients at that speed (`rotorjax.eigen.critical_fixed_point`, full model, a Newton
    iteration per critical speed; derivatives by the implicit function theorem).

    Arguments:
        rotor: the model.
        order: excitation order n > 0 (1 for unbalance: 1X).
        max_rpm: highest speed of interest (rpm).
        solver: None (from the model) or a more general path.
        reduction, tolerance: as for `rotorjax.campbell`; "auto" reduces only large models
            (>= 600 DOFs); the error is controlled for the 6 lowest critical speeds.

    Returns:
        A `CriticalSpeeds`.

    Example (the ACWW 1000 rotor's 1X critical speeds up to 10000 rpm)::

        >>> import rotorjax as rj
        >>> cs = rj.critical_speeds(rj.examples.acww1000(), max_rpm=10000.0)
        >>> [(round(r, 1), w) for r, w in cs.listed()]
        [(514.9, 'backward'), (689.3, 'forward'), ...]
    """
    if is_concrete(order) and not float(order) > 0:
        raise AnalysisError(f"order: must be > 0, got {order!r}")
    if is_concrete(max_rpm) and not float(max_rpm) > 0:
        raise AnalysisError(f"max_rpm: must be > 0, got {max_rpm!r}")
    solver = choose_solver(rotor, solver)
    path = solver_path(solver).critical_path
    if rotor.speed_dependent:
        if reduction == "reduced" or not isinstance(reduction, str):
            raise AnalysisError(
                "reduction: critical speeds of a rotor with speed-dependent bearings use the full model "
                f"(a fixed point per critical speed), got {reduction!r}"
            )
        reduction = "full"
    checked = min(CRITICAL_CHECKED, rotor.n_dof // 2)
    m, err, Phi = plan_reduction(
        rotor, path, checked, tolerance, None, reduction, order=order, min_dof=CRITICAL_AUTO_MIN_DOF
    )
    result = _critical(rotor, order, max_rpm, solver, m, err, Phi)
    if rotor.speed_dependent and is_concrete(result.rpm):
        warn_outside_tables(rotor, np.asarray(result.rpm)[np.asarray(result.valid)])
    return result


__all__ = ["CriticalSpeeds", "critical_speeds"]
