"""Modes at one speed: damped natural frequencies, whirl, damping ratios, mode shapes."""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

from .._pytree import pytree_dataclass, static
from ..assembly import assemble
from ..eigen import choose_solver, solve, solve_at_rest, solver_path
from ..model import Rotor, warn_outside_tables
from ..reduction import DEFAULT_TOLERANCE, FrozenBasis, basis_name, check_frozen_basis, frozen_basis_factors
from ._common import ArrayLike, check_count, check_speeds, is_concrete, rpm_to_rad_s, whirl_labels
from ._reduce import plan_reduction, reduced_or_full_factors

#: `modes` reduces automatically only from this many DOFs (one speed: the full solve is cheap)
MODES_AUTO_MIN_DOF = 600


@pytree_dataclass
class Modes:
    """The lowest modes of a rotor at one speed, ascending in damped natural frequency.

    Fields:
        rpm: spin speed (rpm).
        frequency_hz: damped natural frequency Im(lambda) / 2 pi (Hz), shape (count,); 0 for an
            overdamped mode (two real eigenvalues; its damping ratio is 1).
        whirl: +1 forward, -1 backward, 0 none (at rest or planar), shape (count,).
        damping_ratio: -Re(lambda) / |lambda|, shape (count,).
        eigenvalue: lambda (rad/s, complex), shape (count,).
        shape: complex displacement vectors in the global DOF ordering (`rotorjax.assembly`),
            largest component 1, shape (count, N).
        error_estimate: estimated max relative frequency error against the full model
            (0 for the full model).
        solver: the eigen-solver path used ("isotropic", "hermitian" or "general").
        method: "full" or "reduced(m=...)" or "reduced(m=...,q=...)" (`rotorjax.reduction.basis_spec`).
    """

    rpm: jax.Array
    frequency_hz: jax.Array
    whirl: jax.Array
    damping_ratio: jax.Array
    eigenvalue: jax.Array
    shape: jax.Array
    error_estimate: jax.Array
    solver: str = static()
    method: str = static(default="full")

    @property
    def log_decrement(self) -> jax.Array:
        """Logarithmic decrement 2 pi zeta / sqrt(1 - zeta^2) of each mode."""
        z = self.damping_ratio
        return 2 * jnp.pi * z / jnp.sqrt(1 - z**2)

    def whirl_labels(self) -> list:
        """'forward' / 'backward' / 'none' for each mode (`rotorjax.analyses.WHIRL_LABELS`)."""
        return whirl_labels(self.whirl)


@partial(jax.jit, static_argnames=("count", "solver", "m"))
def _modes(rotor, rpm, count, solver, m, error_estimate, Phi):
    sol = solve(reduced_or_full_factors(rotor, solver, m, Phi), rpm_to_rad_s(rpm))
    return _lowest(sol, rpm, count, error_estimate, solver, "full" if m is None else basis_name(m))


def _lowest(sol, rpm, count, error_estimate, solver, method) -> Modes:
    """The lowest `count` modes of an `Eigensolution` as `Modes`."""
    take = lambda a: a[:count]
    return Modes(
        rpm=jnp.asarray(rpm, dtype=float),
        frequency_hz=take(sol.omega_d) / (2 * jnp.pi),
        whirl=take(sol.whirl),
        damping_ratio=take(sol.damping_ratio),
        eigenvalue=take(sol.eigenvalue),
        shape=take(sol.shape),
        error_estimate=jnp.asarray(error_estimate, dtype=float),
        solver=solver,
        method=method,
    )


def modes(
    rotor: Rotor,
    rpm: ArrayLike = 0.0,
    *,
    count: int = 6,
    solver: str | None = None,
    reduction: str | int | tuple[int, int] | FrozenBasis = "auto",
    tolerance: float = DEFAULT_TOLERANCE,
) -> Modes:
    """Lowest `count` lateral modes of `rotor` spinning at `rpm`.

    Works under `jax.jit`, `jax.vmap` (over rotors or speeds) and `jax.grad`/`jax.jacfwd` of
    the frequencies with respect to any numeric model value. Speed-dependent bearings enter
    with their coefficients at `rpm` (synchronous).

    Arguments:
        rotor: the model.
        rpm: spin speed (rpm).
        count: number of modes (static); an isotropic pair at rest counts as two.
        solver: None (from the model's supports) or a more general path to force.
        reduction, tolerance: as for `rotorjax.campbell`; "auto" reduces only large models
            (>= 600 DOFs) and only when the estimated error meets `tolerance`. A
            `rotorjax.reduction.FrozenBasis` projects the model on that basis (no estimate:
            `error_estimate` is NaN).

    Returns:
        A `Modes`.

    Example (the embedded ACWW 1000 centrifuge rotor, at its running speed)::

        >>> import rotorjax as rj
        >>> m = rj.modes(rj.examples.acww1000(), 1800.0, count=4)
        >>> [round(float(f), 2) for f in m.frequency_hz], m.whirl_labels(), m.solver
        ([6.07, 13.91, 32.17, 61.25], ['backward', 'forward', 'backward', 'forward'], 'isotropic')
    """
    check_speeds("rpm", rpm)
    count = check_count(count, rotor.n_dof)
    solver = choose_solver(rotor, solver)
    warn_outside_tables(rotor, rpm)
    rotor = rotor.at_speed(rpm)  # speed-dependent bearings: their coefficients at this speed
    if isinstance(reduction, FrozenBasis):
        check_frozen_basis(reduction, rotor, solver, count)
        return _modes_on_basis(rotor, rpm, count, solver, reduction)
    m, err, Phi = plan_reduction(
        rotor, solver, count, tolerance, jnp.atleast_1d(rpm), reduction, min_dof=MODES_AUTO_MIN_DOF
    )
    if m is None and solver_path(solver).rest_pencil and _at_rest(rpm):
        return _modes_at_rest(rotor, count)
    return _modes(rotor, rpm, count, solver, m, err, Phi)


@partial(jax.jit, static_argnames=("count", "solver"))
def _modes_on_basis(rotor, rpm, count, solver, basis):
    sol = solve(frozen_basis_factors(rotor, solver, basis), rpm_to_rad_s(rpm))
    return _lowest(sol, rpm, count, jnp.nan, solver, "frozen")


def _at_rest(rpm) -> bool:
    """A speed known to be 0 when traced (a Python or concrete scalar)."""
    return is_concrete(rpm) and jnp.ndim(rpm) == 0 and float(rpm) == 0.0


@partial(jax.jit, static_argnames=("count",))
def _modes_at_rest(rotor, count):
    """Undamped anisotropic rotor at rest (Hermitian path, full model): the real pencil
    K q = w^2 M q (`rotorjax.eigen.solve_at_rest`), the same modes at a fraction of the cost."""
    sol = solve_at_rest(assemble(rotor), rotor.n_nodes, count)
    return _lowest(sol, 0.0, count, 0.0, "hermitian", "full")
