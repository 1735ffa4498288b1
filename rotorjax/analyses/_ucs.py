"""The undamped critical speed map: natural frequencies at rest against bearing stiffness.

Every bearing is replaced by an isotropic spring k (kxx = kyy = k, no cross-coupling, no
damping), so the rotor at rest whirls in degenerate x/y pairs and one bending plane suffices:
(Kp + k P) R = w^2 Mp R, with P the sum of e_j e_j^T over the bearing nodes' displacement
DOFs. It is solved as the symmetric problem L^-1 Mp L^-T y = (1 / w^2) y with L the Cholesky
factor of Kp + k P, whose largest eigenvalues (the lowest frequencies) are accurate to
rounding relative to themselves. One value per pair, as ROSS's `run_ucs`; all stiffnesses in
one vmapped call. Bearing housings are left out (each bearing becomes a spring to the ground), as
in ROSS 3.1.0's `run_ucs`, which removes the bearings and point masses at link nodes
(`Rotor._remove_housing_bearings`) and grounds the shaft bearings' links before it sets k.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np

from .._errors import AnalysisError
from .._pytree import pytree_dataclass
from ..assembly import plane_matrices
from ..eigen import eigh_values_vectors
from ..model import Rotor
from ._common import ArrayLike, check_count, is_concrete


@pytree_dataclass
class UCS:
    """Undamped natural frequencies at rest over a bearing stiffness grid.

    Fields:
        stiffness: the isotropic bearing stiffness k (N/m), shape (S,).
        frequency_hz: the lowest `count` natural frequencies (Hz), one per degenerate x/y
            pair, ascending, shape (S, count).
    """

    stiffness: jax.Array
    frequency_hz: jax.Array


@partial(jax.jit, static_argnames=("count",))
def _ucs(rotor, stiffness, count):
    pm = plane_matrices(rotor)
    nodes = jnp.asarray([b.node for b in rotor.bearings])

    def one(k):
        L = jnp.linalg.cholesky(pm.K.at[2 * nodes, 2 * nodes].add(k))
        X = jsl.solve_triangular(L, pm.M, lower=True)
        A = jsl.solve_triangular(L, X.T, lower=True).T
        mu, _ = eigh_values_vectors(0.5 * (A + A.T))
        mu = mu[::-1][:count]  # the largest 1 / w^2: the lowest frequencies
        return 1.0 / (2 * jnp.pi * jnp.sqrt(mu))

    return UCS(stiffness=stiffness, frequency_hz=jax.vmap(one)(stiffness))


def ucs(rotor: Rotor, stiffness: ArrayLike, *, count: int = 4) -> UCS:
    """Undamped critical speed map of `rotor`: every bearing set to isotropic stiffness k.

    Works under jit, vmap and grad (with respect to any shaft or disk value and k; the
    bearings' own values do not enter).

    Arguments:
        rotor: the model (its bearings give the support nodes).
        stiffness: bearing stiffnesses k (N/m), 1-D, finite, > 0 (e.g. `numpy.logspace`).
        count: frequencies per stiffness (static), one per x/y pair.

    Returns:
        A `UCS`.
    """
    k = jnp.atleast_1d(jnp.asarray(stiffness, dtype=float))
    if k.ndim != 1 or k.shape[0] < 1:
        raise AnalysisError(f"stiffness: expected a non-empty 1-D array (N/m), got shape {tuple(k.shape)}")
    if is_concrete(k):
        v = np.asarray(k)
        if not np.all(np.isfinite(v)) or np.any(v <= 0):
            raise AnalysisError(f"stiffness: values must be finite and > 0 (N/m), got {v!r}")
    count = check_count(count, 2 * rotor.n_nodes)
    return _ucs(rotor, k, count)


__all__ = ["UCS", "ucs"]
