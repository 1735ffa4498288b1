"""Critical speeds computed directly (one eigenproblem per whirl direction, no sweep)."""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

from .._errors import AnalysisError
from .._pytree import pytree_dataclass, static
from ..eigen import choose_solver, critical
from ..model import Rotor
from ._common import check_speeds, is_concrete, rad_s_to_rpm, whirl_names


@pytree_dataclass
class CriticalSpeeds:
    """Synchronous critical speeds for excitation order `order`, ascending.

    Fields:
        rpm: critical speeds (rpm), shape (M,); `inf` for modes that never become critical
            (gyroscopic stiffening); entries above `max_rpm` are kept but not `valid`.
        whirl: +1 forward, -1 backward.
        valid: finite and at most `max_rpm`.
        order: excitation order n (whirl frequency = n x spin).
        solver: "isotropic" (exact), or "hermitian"; "undamped" is added where the model
            has damping or cross-coupling, which these undamped critical speeds ignore.
    """

    rpm: jax.Array
    whirl: jax.Array
    valid: jax.Array
    order: jax.Array
    solver: str = static()

    @property
    def hz(self):
        """Critical speeds as rotation frequency (Hz)."""
        return self.rpm / 60.0

    def listed(self):
        """[(rpm, 'forward'|'backward'), ...] of the valid critical speeds (concrete only)."""
        import numpy as np

        v = np.asarray(self.valid)
        return [(float(r), whirl_names(w)) for r, w, ok in zip(np.asarray(self.rpm), np.asarray(self.whirl), v) if ok]


@partial(jax.jit, static_argnames=("solver",))
def _critical(rotor, order, max_rpm, solver):
    sol = critical(rotor, order, "isotropic" if solver == "isotropic" else "hermitian")
    rpm = rad_s_to_rpm(sol.omega)
    return CriticalSpeeds(
        rpm=rpm,
        whirl=sol.whirl,
        valid=jnp.isfinite(rpm) & (rpm <= max_rpm),
        order=jnp.asarray(order, dtype=float),
        solver=solver if solver != "general" else "hermitian (undamped, symmetric stiffness)",
    )


def critical_speeds(rotor: Rotor, order=1.0, max_rpm=jnp.inf, solver: str | None = None) -> CriticalSpeeds:
    """Critical speeds where a whirl frequency equals `order` x spin, up to `max_rpm`.

    Solved directly as a generalized eigenproblem in Omega^2 (see `rotorjax.eigen.critical`):
    no sweep, no Newton iteration, differentiable (jit, vmap, grad).

    Arguments:
        rotor: the model.
        order: excitation order n > 0 (1 for unbalance: 1X).
        max_rpm: highest speed of interest (rpm).
        solver: None (from the model) or a more general path.

    Returns:
        A `CriticalSpeeds`.
    """
    if is_concrete(order) and not float(order) > 0:
        raise AnalysisError(f"order: must be > 0, got {order!r}")
    if is_concrete(max_rpm) and not float(max_rpm) > 0:
        raise AnalysisError(f"max_rpm: must be > 0, got {max_rpm!r}")
    return _critical(rotor, order, max_rpm, choose_solver(rotor, solver))


__all__ = ["CriticalSpeeds", "critical_speeds"]
