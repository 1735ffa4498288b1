"""Uncertainty and identifiability at the optimum.

* Laplace / Gauss-Newton covariance in natural coordinates z (ln x for log-scale
  parameters): C = (J^T J)^+ with J = d(weighted residuals, priors included)/dz from
  `jax.jacfwd`. Directions the residuals cannot see (zero singular values, within
  `rtol` of the largest) get infinite variance: a parameter with a component along such a
  direction gets std = inf, never a small number.
* Identifiability: the SVD of the weighted *data* sensitivity (no priors), with columns in
  dimensionless units (1 ln-unit for log scale: a factor e; the bound width for linear
  scale). A direction is poorly determined when its singular value is below 1 (the data
  alone cannot narrow it below a factor e, or below the whole bound range) or numerically
  zero; the parameters loading it (squared component >= 0.1) are named.
* Which extra model value would help most: the loss gradient with respect to the
  logarithm of every model value that is not fitted (its sensitivity), at the optimum.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

ArrayLike = Any  # a number, a numpy or JAX array

#: singular values below rtol * largest are treated as zero (invisible directions)
RTOL = 1e-10
#: loading (squared component) above which a parameter is named for a direction
LOADING = 0.1


class Uncertainty(NamedTuple):
    """Covariance and identifiability at an optimum (numpy arrays).

    Fields:
        covariance: (P, P) in natural coordinates, inf where undetermined.
        std: (P,) natural-coordinate standard deviations (ln units for log scale), inf
            where undetermined.
        correlation: (P, P), NaN where a std is infinite.
        singular_values: (P,) of the dimensionless data sensitivity (zeros padded when
            there are fewer measurements than parameters), descending.
        directions: (P, P) right singular vectors (columns), dimensionless coordinates.
        condition_number: largest / smallest singular value (inf if one is zero).
        poorly_determined: indices of parameters loading a poorly determined direction.
        jacobian: (R, P) weighted residual Jacobian in natural coordinates (priors included).
    """

    covariance: np.ndarray
    std: np.ndarray
    correlation: np.ndarray
    singular_values: np.ndarray
    directions: np.ndarray
    condition_number: float
    poorly_determined: list
    jacobian: np.ndarray


def _svd_padded(A, P):
    _U, s, Vt = np.linalg.svd(A, full_matrices=True)
    s = np.concatenate([s, np.zeros(P - len(s))]) if len(s) < P else s
    return s, Vt.T


def covariance_from_jacobian(J: ArrayLike, column_scales: ArrayLike) -> tuple:
    """(covariance, std) in natural coordinates from a weighted Jacobian J (R, P)."""
    J = np.asarray(J, dtype=float)
    P = J.shape[1]
    S = np.asarray(column_scales, dtype=float)
    s, V = _svd_padded(J * S[None, :], P)
    null = s <= RTOL * max(s.max(initial=0.0), 1e-300)
    inv = np.where(null, 0.0, 1.0 / np.where(null, 1.0, s) ** 2)
    Cs = (V * inv[None, :]) @ V.T  # dimensionless coordinates
    C = Cs * S[:, None] * S[None, :]
    touches_null = (V[:, null] ** 2).sum(axis=1) > 1e-12 if null.any() else np.zeros(P, bool)
    var = np.where(touches_null, np.inf, np.diag(C))
    C = np.where(touches_null[:, None] | touches_null[None, :], np.inf, C)
    return C, np.sqrt(var)


def analyse(J: ArrayLike, n_data: int, column_scales: ArrayLike) -> Uncertainty:
    """Covariance (all rows) and identifiability (data rows only) from a Jacobian.

    Arguments:
        J: (R, P) weighted residual Jacobian in natural coordinates; the first `n_data`
            rows are measurements, the rest priors.
        n_data: number of measurement rows.
        column_scales: (P,) dimensionless unit of each coordinate (1 for log scale, the
            bound width for linear scale).
    """
    J = np.asarray(J, dtype=float)
    P = J.shape[1]
    C, std = covariance_from_jacobian(J, column_scales)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = C / (std[:, None] * std[None, :])
    corr = np.where(np.isfinite(std[:, None]) & np.isfinite(std[None, :]), corr, np.nan)
    S = np.asarray(column_scales, dtype=float)
    s, V = _svd_padded(J[:n_data] * S[None, :], P)
    smax = s.max(initial=0.0)
    cond = float(smax / s.min()) if s.min() > 0 else float("inf")
    weak = (s < 1.0) | (s <= RTOL * max(smax, 1e-300))
    load = (V[:, weak] ** 2) if weak.any() else np.zeros((P, 0))
    score = load.max(axis=1) if load.shape[1] else np.zeros(P)
    poor = [int(i) for i in np.argsort(-score) if score[i] >= LOADING]
    return Uncertainty(C, std, corr, s, V, cond, poor, J)


def jacobian(residual_z: Callable, z: ArrayLike) -> np.ndarray:
    """d residual_z / dz at z (forward mode, one pass per parameter)."""
    return np.asarray(jax.jacfwd(residual_z)(jnp.asarray(z, dtype=float)))


__all__ = ["LOADING", "RTOL", "Uncertainty", "analyse", "covariance_from_jacobian", "jacobian"]
