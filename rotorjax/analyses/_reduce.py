"""Choosing between the full model and a reduced basis for an analysis."""

from __future__ import annotations

import numpy as np

from .._errors import AnalysisError
from ..eigen import prepare
from ..reduction import (
    basis_dim,
    capacity,
    check_speeds_for,
    choose_size,
    estimate_error,
    max_size,
    reduced_factors,
    rest_modes,
    size_ladder,
)
from ._common import is_concrete

#: models with fewer DOFs than this are solved in full by "auto" (reduction would not pay)
AUTO_MIN_DOF = 64


def _check_tolerance(tolerance):
    if is_concrete(tolerance):
        try:
            ok = not isinstance(tolerance, (bool, str)) and np.ndim(tolerance) == 0 and float(tolerance) > 0
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise AnalysisError(f"tolerance: must be a number > 0, got {tolerance!r}")


def _fixed_basis(rotor, solver, count, reduction):
    """The validated fixed basis of `reduction` (int m or (m, q)), or None if it names none."""
    fixed = None
    if _is_pair(reduction):
        p, q = (int(v) for v in reduction)
        if not (1 <= q <= p and p + q <= basis_dim(rotor, solver)):
            raise AnalysisError(
                "reduction: basis (m, q) needs 1 <= q <= m and m + q "
                f"<= {basis_dim(rotor, solver)}, got {tuple(reduction)}"
            )
        fixed = (p, q) if p != q else p
    elif isinstance(reduction, (int, np.integer)) and not isinstance(reduction, bool):
        if not 1 <= reduction <= max_size(rotor, solver):
            raise AnalysisError(f"reduction: basis size must be 1..{max_size(rotor, solver)}, got {reduction}")
        fixed = int(reduction)
    if fixed is not None and capacity(rotor, solver, fixed) < count:
        raise AnalysisError(
            f"reduction: basis size {reduction} gives {capacity(rotor, solver, fixed)} "
            f"modes on the {solver} path, fewer than count={count}"
        )
    return fixed


def _check_mode(reduction):
    if not isinstance(reduction, str) or reduction not in ("auto", "full", "reduced"):
        raise AnalysisError(
            f"reduction: must be 'auto', 'full', 'reduced', a basis size m or a pair (m, q), got {reduction!r}"
        )


def plan_rungs(rotor, solver, count, tolerance, rpm, reduction, *, order=None, min_dof=AUTO_MIN_DOF):
    """The bases an analysis that estimates its own error tries, in order (see `campbell`).

    Returns:
        (rungs, estimate): `rungs` a list of basis sizes (None: the full model) to try until
        one's estimated error meets `tolerance`; `estimate` whether the analysis estimates its
        error (False: under tracing, or for the full model). The caller falls back to the full
        model after the last rung ("auto") or raises ("reduced").
    """
    _check_tolerance(tolerance)
    concrete = is_concrete(rotor) and is_concrete(rpm) and is_concrete(order)
    fixed = _fixed_basis(rotor, solver, count, reduction)
    if fixed is not None:
        return [fixed], concrete
    _check_mode(reduction)
    if reduction == "full":
        return [None], False
    if not concrete:
        if reduction == "reduced":
            raise AnalysisError(
                "reduction: 'reduced' needs concrete model values to size the basis; pass an int basis size under jit"
            )
        return [None], False
    if reduction == "auto" and rotor.n_dof < min_dof:
        return [None], False
    return size_ladder(rotor, solver, count), True


def plan_reduction(rotor, solver, count, tolerance, rpm, reduction, *, order=None, min_dof=AUTO_MIN_DOF):
    """Decide the basis size m (None: full model), the estimated error and the rest modes the
    basis is built from (None: computed inside the analysis) for an analysis that estimates
    before it runs (`plan_rungs` decides what to try)."""
    rungs, estimate = plan_rungs(rotor, solver, count, tolerance, rpm, reduction, order=order, min_dof=min_dof)
    if rungs == [None]:
        return None, 0.0, None
    check = check_speeds_for(rpm) if rpm is not None and estimate else None
    if not isinstance(reduction, str):  # a fixed basis
        if not estimate:
            return rungs[0], float("nan"), None
        Phi = rest_modes(rotor, solver)
        return rungs[0], estimate_error(rotor, solver, rungs[0], count, check, order=order, Phi=Phi), Phi
    Phi = rest_modes(rotor, solver)
    m, err = choose_size(rotor, solver, count, tolerance, check, order=order, Phi=Phi)
    if m is None:
        if reduction == "reduced":
            raise AnalysisError(
                "reduction: no reduced basis reaches tolerance "
                f"{tolerance:g} (best estimate {err:.2g}); use the full model"
            )
        return None, 0.0, None
    return m, err, Phi


def _is_pair(x):
    return (
        isinstance(x, (tuple, list))
        and len(x) == 2
        and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in x)
    )


def reduced_or_full_factors(rotor, solver, m, Phi=None):
    return prepare(rotor, solver) if m is None else reduced_factors(rotor, solver, m, Phi)
