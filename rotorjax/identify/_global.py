"""The global search: a space-filling screen over the bounds (`design_u`, `latin_hypercube`,
`screen`), local fits from the best distinct candidates (`distinct_best`, sized by
`default_candidates` / `default_starts`), the clustering of their optima into solutions
(`cluster`) and the chi-square quantile that judges them (`chi2_quantile`). Every piece takes
plain functions of the fitted coordinates, so any residual (any measurement kind) goes
through it."""

from __future__ import annotations

import math
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._compile import compile_bound_jit

#: design edge: candidates cover the middle (1 - 2 EDGE) of every bound range (the bounded
#: transform's derivative vanishes at a bound, so a start there could not move)
EDGE = 0.01


def default_candidates(n_parameters: int) -> int:
    """Screened candidates for P parameters: 128 P, between 256 and 2048."""
    return int(min(2048, max(256, 128 * n_parameters)))


def default_starts(n_parameters: int) -> int:
    """Local starts per round for P parameters (the initial values plus the best distinct
    candidates): 2 P + 2, between 4 and 24 (further rounds add starts where needed)."""
    return int(min(24, max(4, 2 * n_parameters + 2)))


def latin_hypercube(n: int, dim: int, seed: int = 0, *, trials: int = 16) -> np.ndarray:
    """A Latin hypercube of n points in (0, 1)^dim (each coordinate hits each of n strata once,
    at a random point in it), the best of `trials` seeded draws by the smallest pairwise
    distance (maximin). Shape (n, dim)."""
    rng = np.random.default_rng(seed)
    best, best_d = None, -1.0
    for _ in range(max(1, trials)):
        strata = np.stack([rng.permutation(n) for _ in range(dim)], axis=1)
        x = (strata + rng.uniform(size=(n, dim))) / n
        if n > 1:
            sq = np.sum(x**2, axis=1)
            d2 = sq[:, None] + sq[None, :] - 2.0 * x @ x.T
            np.fill_diagonal(d2, np.inf)
            d = float(np.min(d2))
        else:
            d = 0.0
        if d > best_d:
            best, best_d = x, d
    return best


def design_u(n: int, dim: int, seed: int = 0) -> np.ndarray:
    """Screen candidates in the unconstrained coordinates u of a `Parameterisation` (its
    natural coordinate is lower + width sigmoid(u)): a Latin hypercube, uniform in the
    natural coordinates (ln x for log scale) over the middle of the bounds. Shape (n, dim)."""
    q = EDGE + (1.0 - 2.0 * EDGE) * latin_hypercube(n, dim, seed)
    return np.log(q) - np.log1p(-q)


@compile_bound_jit(static_argnames=("loss_fn", "batch_size"))
def screen(loss_fn, u, batch_size: int = 128):
    """loss_fn(u) for every row of u (N, P) in one compiled call, vmapped in chunks of
    `batch_size` (memory). Non-finite losses become inf."""
    out = jax.lax.map(loss_fn, u, batch_size=min(batch_size, u.shape[0]))
    return jnp.where(jnp.isfinite(out), out, jnp.inf)


def distinct_best(q: ArrayLike, loss: ArrayLike, k: int, *, min_distance: float, exclude: Sequence = ()) -> list:
    """Indices of up to k rows of q (unit-cube coordinates, (N, P)) in increasing loss, each
    at least `min_distance` (Euclidean) from those chosen before and from the points
    `exclude` ((E, P)). Rows with infinite loss are not chosen."""
    order = np.argsort(np.where(np.isfinite(loss), loss, np.inf), kind="stable")
    chosen = [np.asarray(e, dtype=float) for e in exclude]
    out = []
    for i in order:
        if len(out) >= k or not np.isfinite(loss[i]):
            break
        if all(np.linalg.norm(q[i] - c) >= min_distance for c in chosen):
            out.append(int(i))
            chosen.append(q[i])
    return out


def cluster(
    z: ArrayLike, loss: ArrayLike, jacobians: Sequence, *, scales: ArrayLike, radius: float = 1e-6, chi2: float = 1.0
) -> list:
    """Group optima into distinct solutions.

    Two optima are one solution when their (dimensionless: ln units, or bound widths)
    coordinates agree to `radius`, or when either lies inside the other's chi-square
    neighbourhood: (za - zb)^T J^T J (za - zb) <= `chi2` with J the weighted residual
    Jacobian (in z) at the better one (a flat valley the data cannot see is one solution).

    Arguments:
        z: (B, P) natural coordinates of the optima.
        loss: (B,) their losses (inf for failed starts, never clustered).
        jacobians: (B, R, P) d residuals / dz at each optimum.
        scales: (P,) column scales (1 for log scale, the bound width for linear).

    Returns:
        A list of lists of indices, best solution first, each group best first.
    """
    z = np.asarray(z, dtype=float)
    s = np.asarray(scales, dtype=float)
    order = [int(i) for i in np.argsort(loss, kind="stable") if np.isfinite(loss[i])]
    groups = []
    for i in order:
        for g in groups:
            h = g[0]
            d = z[i] - z[h]
            close = np.max(np.abs(d / s)) <= radius
            if not close:
                for a in (h, i):
                    Ja = np.asarray(jacobians[a])
                    if np.all(np.isfinite(Ja)) and float(np.sum((Ja @ d) ** 2)) <= chi2:
                        close = True
                        break
            if close:
                g.append(i)
                break
        else:
            groups.append([i])
    return groups


def _regularised_gamma_p(a: float, x: float) -> float:
    """P(a, x), the regularised lower incomplete gamma function, in plain floats (series for
    x < a + 1, Lentz's continued fraction of Q = 1 - P beyond; Numerical Recipes 6.2): a host
    number, so no compiled program of its own (`jax.scipy.special.gammainc` cost a compilation
    in every cold run)."""
    if x <= 0.0:
        return 0.0
    log_front = a * math.log(x) - x - math.lgamma(a)
    if x < a + 1.0:
        term = total = 1.0 / a
        n = a
        for _ in range(1000):
            n += 1.0
            term *= x / n
            total += term
            if abs(term) < abs(total) * 1e-16:
                break
        return min(1.0, total * math.exp(log_front))
    tiny = 1e-300
    b = x + 1.0 - a
    c = 1.0 / tiny
    d = 1.0 / b
    h = d
    for i in range(1, 1000):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = tiny if abs(d) < tiny else d
        c = b + an / c
        c = tiny if abs(c) < tiny else c
        d = 1.0 / d
        step = d * c
        h *= step
        if abs(step - 1.0) < 1e-16:
            break
    return max(0.0, 1.0 - math.exp(log_front) * h)


def chi2_quantile(p: float, dof: int) -> float:
    """The p-quantile of the chi-square distribution with `dof` degrees of freedom
    (bisection on the regularised incomplete gamma function)."""
    a = 0.5 * dof
    lo, hi = 0.0, max(10.0, 10.0 * dof)
    while _regularised_gamma_p(a, 0.5 * hi) < p:
        hi *= 2.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if _regularised_gamma_p(a, 0.5 * mid) < p:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


__all__ = [
    "EDGE",
    "chi2_quantile",
    "cluster",
    "default_candidates",
    "default_starts",
    "design_u",
    "distinct_best",
    "latin_hypercube",
    "screen",
]
