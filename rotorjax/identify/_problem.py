"""A study's residuals as pure functions (`Problem`, made by `make_problem`): the
predictions of every measurement kind at natural coordinates, the pairing, the compiled
evaluations the fit and the checks after it share, and the reduced basis used inside fits
(`fit_basis`)."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .._compile import compile_bound_jit
from ..eigen import choose_solver
from ..model import Rotor, get_value, replace_values, value_paths
from ..reduction import frozen_basis
from . import kinds
from ._parameters import Parameterisation
from .kinds import kind_of
from .kinds.spectral import Layout, PairingError, check_measurements, nearest, pair, spectra


class Evaluation(NamedTuple):
    """One evaluation of a problem at natural coordinates z (`Problem.evaluate_and_jacobian_z`)."""

    predicted: jax.Array  # predicted rows
    position: jax.Array  # 0-based position of each measurement's paired mode (0: none)
    whirl: jax.Array  # whirl code of each paired mode, critical speed or peak (+1 / -1, 0: none)
    residuals: jax.Array  # weighted residuals, measurement rows then priors
    jacobian: jax.Array  # d residuals / dz


@dataclasses.dataclass(frozen=True, eq=False)
class Problem:
    """Weighted residuals of one study as pure functions (hashable by identity, so the
    compiled fit loop is reused for every pairing and every data set of the problem).

    Every measurement contributes residual rows (`rotorjax.identify.kinds`: one for a
    frequency or a peak, one or two per point of a curve). The data argument is a dict: "hz"
    (measured rows, shape (R,): Hz, m, ln amplitude, phase in radians, as the kinds lay them
    out) and "pairing" (the arrays of `rotorjax.identify.pair`). `residuals_z(z, data)` takes
    natural coordinates, `residuals_u(u, data)` unconstrained ones. The first `n_data`
    residuals are (predicted - measured) / sigma (angle rows wrapped), then the priors.
    """

    rotor: object
    parameterisation: Parameterisation
    measurements: tuple
    plan: kinds.Plan
    reduction: object = "full"  # "full" or the basis size of the modes / critical speeds (`fit_basis`)

    @property
    def layout(self) -> Layout:
        """The spectral measurements' `Layout` (indices relative to `plan.spectral`)."""
        return self.plan.layout

    @property
    def n_data(self) -> int:
        """Number of measurement residual rows."""
        return int(self.plan.measured.shape[0])

    @property
    def sigma(self) -> np.ndarray:
        return self.plan.sigma

    @property
    def measured(self) -> np.ndarray:
        return self.plan.measured

    def rotor_at(self, z):
        p = self.parameterisation
        return p.apply_values(self.rotor, p.values_from_natural(z))

    def unbalance_at(self, z):
        p = self.parameterisation
        return p.unbalance_values(p.values_from_natural(z))

    def predict_z(self, z, pairing, *, with_whirl: bool = False):
        """(predicted rows, 0-based paired positions per measurement) at natural coordinates z.

        On a reduced problem the modes are projected on the basis of the model at z, rebuilt
        from its values but differentiated as a frozen basis (`rotorjax.reduction.FrozenBasis`):
        the values are the rebuilt basis's (accurate at every iterate), and a Jacobian no longer
        carries the derivative of a full-size rest-mode solve, which made most of a fit
        iteration's cost and of its compilation. The frozen derivative differs from the exact one
        to first order in the basis error (~1e-5 relative where the frequencies agree to 1e-11),
        which only slows the Gauss-Newton step by as much; the optimum is the reduced model's,
        and the covariance is computed on the full model."""
        rotor = self.rotor_at(z)
        reduction = self.reduction
        if reduction != "full":
            frozen = jax.tree_util.tree_map(jax.lax.stop_gradient, rotor)
            reduction = frozen_basis(frozen, choose_solver(rotor, None), reduction)
        return kinds.predict(self.plan, rotor, self.unbalance_at(z), pairing, reduction, with_whirl=with_whirl)

    def residuals_z(self, z, data):
        rows, _ = self.predict_z(z, data["pairing"])
        r = kinds.weighted(self.plan, rows, data["hz"])
        return jnp.concatenate([r, self.parameterisation.prior_residuals(z)])

    def residuals_u(self, u, data):
        return self.residuals_z(self.parameterisation.natural_from_u(u), data)

    def weighted_rows(self, rows) -> np.ndarray:
        """(predicted - measured) / sigma of predicted rows (numpy)."""
        return np.asarray(kinds.weighted(self.plan, jnp.asarray(rows), jnp.asarray(self.measured)))

    def spectral_at_u(self, u):
        p = self.parameterisation
        x = p.values(u)
        return spectra(p.apply_values(self.rotor, x), self.layout, p.unbalance_values(x), self.reduction)

    def self_paired_residuals_z(self, z):
        """Weighted residuals at z with every measurement paired on the model at z itself
        (no pairing data): a named `mode` by its position, otherwise the nearest predicted
        natural frequency or critical speed (of the named whirl; not one-to-one, so a lower
        bound of the paired loss); response peaks as always (searched in their window). What
        the global screen evaluates at thousands of candidates in one call."""
        sp = spectra(self.rotor_at(z), self.layout, self.unbalance_at(z), self.reduction)
        hz = nearest(sp, self.layout, self.plan.spectral, jnp.asarray(self.measured)[self.plan.spectral_rows])
        rows, _ = kinds.predict(self.plan, self.rotor_at(z), self.unbalance_at(z), None, self.reduction, spectral=False)
        rows = rows.at[self.plan.spectral_rows].set(hz)
        r = kinds.weighted(self.plan, rows, jnp.asarray(self.measured))
        return jnp.concatenate([r, self.parameterisation.prior_residuals(z)])

    @functools.cached_property
    def screen_loss_u(self):
        """u -> the self-paired loss (`self_paired_residuals_z`); a stable function object
        for `rotorjax.identify.screen`."""

        def loss(u):
            r = self.self_paired_residuals_z(self.parameterisation.natural_from_u(u))
            return r @ r

        return loss

    # compiled helpers (one compilation per problem)
    @functools.cached_property
    def spectra_u(self):
        return compile_bound_jit(self.spectral_at_u)

    @functools.cached_property
    def full_model(self):
        """The same problem on the full model (itself if it is one)."""
        return self if self.reduction == "full" else dataclasses.replace(self, reduction="full")

    @functools.cached_property
    def evaluate_and_jacobian_z(self):
        """jit: (z, data) -> `Evaluation` (predicted, positions, whirl codes, residuals,
        d residuals / dz), one pass."""

        def ev(z, data):
            def res(zz):
                hz, pos, whirl = self.predict_z(zz, data["pairing"], with_whirl=True)
                r = jnp.concatenate(
                    [kinds.weighted(self.plan, hz, data["hz"]), self.parameterisation.prior_residuals(zz)]
                )
                return r, (hz, pos, whirl, r)

            J, (hz, pos, whirl, r) = jax.jacfwd(res, has_aux=True)(z)
            return Evaluation(hz, pos, whirl, r, J)

        return compile_bound_jit(ev)

    @functools.cached_property
    def evaluate_z(self):
        """jit: (z, data) -> (predicted Hz, positions, residuals)."""

        def ev(z, data):
            hz, pos = self.predict_z(z, data["pairing"])
            return hz, pos, self.residuals_z(z, data)

        return compile_bound_jit(ev)

    @functools.cached_property
    def jacobian_z(self):
        """jit: (z, data) -> d residuals / dz (forward mode)."""
        return compile_bound_jit(jax.jacfwd(self.residuals_z))

    def pair_at(self, u, *, check: bool = True):
        """Pairing arrays and start positions (per measurement) on the model at unconstrained u.
        A study of response peaks alone has nothing to pair: with `check`, the model at u must
        have each peak in its window (PairingError), else nothing is evaluated (positions 0).

        Raises PairingError also for a response peak or curve on a model without damping
        (every bearing c = 0 there): its run-up peaks are infinite (use critical speeds)."""
        responses = [m for m in self.plan.spectral if kind_of(m).needs_damping]
        responses += [self.measurements[i] for i in self.plan.response_index]
        if responses:
            rotor = self.parameterisation.apply(self.rotor, jnp.asarray(u, dtype=float))
            # a bearing's coefficient may be a table over speed; a damped housing damps too
            if not any(s.is_damped for s in rotor.supports):
                m = responses[0]
                raise PairingError(
                    f"measurement {m.name!r}: the model has no damping (every support cxx, cyy, cxy, cyx is 0), "
                    "so its unbalance response peaks are infinite; give "
                    'the bearings damping or use kind = "critical_speed"'
                )
        lay = self.layout
        if not lay.pairs:
            # response peaks only: nothing to pair (each peak is searched in its window at every
            # iterate), so no program of its own; that the model at u has every peak is read off
            # the full-model evaluation that every check after a fit runs (`evaluate_and_jacobian_z`)
            pairing = {}
            if not (check and lay.parts):
                return pairing, (0,) * len(self.measurements)
            z = self.parameterisation.natural_from_u(jnp.asarray(u, dtype=float))
            e = self.full_model.evaluate_and_jacobian_z(z, self.data(pairing))
            hz, pos = np.asarray(e.predicted), np.asarray(e.position)
            for i, m in zip(self.plan.spectral_index, self.plan.spectral):
                if not np.all(np.isfinite(hz[self.plan.slices[i]])):
                    raise kind_of(m).missing(m)
            return pairing, tuple(int(k) for k in pos)
        pairing, start = pair(self.spectra_u(jnp.asarray(u, dtype=float)), self.plan.spectral, lay)
        full = [0] * len(self.measurements)
        for j, i in enumerate(self.plan.spectral_index):
            full[i] = start[j]
        return pairing, tuple(full)

    def data(self, pairing, hz=None):
        return {
            "hz": jnp.asarray(self.measured if hz is None else hz),
            "pairing": jax.tree_util.tree_map(jnp.asarray, pairing),
        }


#: a reduced basis is used inside fits from this many DOFs (smaller models are solved in full)
FIT_BASIS_MIN_DOF = 64
#: reduced-basis predictions must agree with the full model's within this many sigma at the
#: optimum, else the fit is finished on the full model
FIT_BASIS_TOLERANCE_SIGMA = 0.01


def fit_basis(rotor: Rotor, lay: Layout, *, structure: str | None = None) -> int | str:
    """Basis size of the reduced model used inside fits: the smallest whose model has 4 modes
    more than the fit computes (`Modes.count` of the natural frequencies), or "full" for small models (fewer than
    `FIT_BASIS_MIN_DOF` DOFs), when no basis would be smaller than half the model, and when
    the full model is the cheaper one: critical speeds (one pencil of the DOFs' size) and
    natural frequencies at rest of an undamped rotor (the real pencil K q = w^2 M q) cost less
    than the rebuilt basis, whose rest modes need that very solve (measured on the ACWW model at
    24 / 96 elements: 2.9 / 74 ms against 16 / 321 ms per Jacobian at rest, 8.2 / 236 ms against
    14 / 318 ms for critical speeds). Spinning natural frequencies are reduced. The basis is
    rebuilt from every iterate's model (its rest modes and their gyroscopic corrections), and
    `identify` checks the optimum on the full model."""
    from ..eigen import choose_solver, solver_path
    from ..reduction import capacity, max_size

    solver = structure or choose_solver(rotor, None)
    modes = lay.part("freq")  # `natural_frequency.Modes`: the speeds and the modes per speed
    speeds = modes.speeds if modes is not None else ()
    spinning = [s for s in speeds if s != 0.0 or not solver_path(solver).real_at_rest]
    if rotor.n_dof < FIT_BASIS_MIN_DOF or not spinning:
        return "full"
    for m in range(2, max_size(rotor, solver) // 2 + 1):
        if capacity(rotor, solver, m) >= modes.count + 4:
            return m
    return "full"


def make_problem(
    rotor: Rotor, parameterisation: Parameterisation, measurements: Sequence, *, reduction: Any = "auto"
) -> Problem:
    """The `Problem` of fitting `parameterisation` on `rotor` to `measurements` (the study's
    unbalances come with the parameterisation: `parameterise(..., unbalances)`); `reduction`:
    "auto" (`fit_basis`), "full", or a basis size."""
    measurements = tuple(measurements)
    check_measurements(measurements, rotor)
    plan = kinds.make_plan(measurements, rotor, parameterisation.unbalances)
    lay = plan.layout
    if reduction == "auto":  # sized on the model as the fit traces it (its solver path)
        seen = []
        jax.eval_shape(lambda u: seen.append(parameterisation.apply(rotor, u)) or 0.0, parameterisation.init())
        reduction = fit_basis(rotor, lay, structure=seen[0].structure)
    return Problem(rotor, parameterisation, measurements, plan, reduction)


def sensitivity_to_others(problem: Problem, z: jax.Array, data: Any, r: jax.Array) -> list:
    """Loss gradient w.r.t. ln x of every non-fitted, non-zero model value at z.

    Returns [(path, dloss/dln x, factor)], largest |gradient| first; `factor` is the
    first-order (Gauss-Newton) change of that value alone that would cancel the part of the
    residual it can see.
    """
    fitted = {q for p in problem.parameterisation.parameters for q in p.paths}
    rotor = problem.rotor_at(jnp.asarray(z))
    cands = []
    for path in value_paths(rotor):
        if path in fitted:
            continue
        v = float(np.asarray(get_value(rotor, path)))
        if v != 0.0 and np.isfinite(v):
            cands.append((path, v))
    if not cands:
        return []
    paths = [c[0] for c in cands]
    base = np.array([c[1] for c in cands])

    def res(t, zz):
        rr = problem.rotor_at(zz)
        rr = replace_values(rr, {p: base[i] * jnp.exp(t[i]) for i, p in enumerate(paths)})
        hz, _ = kinds.predict(problem.plan, rr, problem.unbalance_at(zz), data["pairing"], problem.reduction)
        return kinds.weighted(problem.plan, hz, data["hz"])

    J = np.asarray(compile_bound_jit(jax.jacfwd(res))(jnp.zeros(len(paths)), jnp.asarray(z)))
    rd = np.asarray(r)[: problem.n_data]
    grad = 2.0 * J.T @ rd
    out = []
    for i in np.argsort(-np.abs(grad)):
        jj = J[:, i] @ J[:, i]
        step = -(J[:, i] @ rd) / jj if jj > 0 else 0.0
        out.append((paths[i], float(grad[i]), float(np.exp(np.clip(step, -50, 50)))))
    return out


__all__ = [
    "FIT_BASIS_MIN_DOF",
    "FIT_BASIS_TOLERANCE_SIGMA",
    "Evaluation",
    "Problem",
    "fit_basis",
    "make_problem",
    "sensitivity_to_others",
]
