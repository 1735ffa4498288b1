"""The family of acceptable solutions where the data leave directions free (`solution_family`).

When the sensitivity at the optimum has a null space, the exact (or acceptable) fits form a
continuum, and any count of "solutions" is a count of where the starts happened to stop. What
is reported instead, per *reading* (the measurements' pairing with modes and whirl, the thing
that differs in kind between members), is:

* how many directions the data leave free (singular values of the dimensionless data
  sensitivity that are numerically zero) and how many are poorly determined (below 1);
* the range each parameter spans over the reading's acceptable fits, within its bounds, met by
  continuation over a fixed grid of `FAMILY_GRID` points across each parameter's bounds (its
  natural scale): from a point of the reading, each parameter is stepped outward one grid point
  at a time, both ways, the others predicted along the family's tangent and refitted with the
  stepped one held (the 2 P walks in one vmapped, compiled fit per step). A step counts when it
  is acceptable as a solution is (chi-square at most the study's threshold, every measurement
  within `accept_sigma`, the band condition of response peaks naming a band); each point met is
  labelled with its own reading. Readings are explored one at a time, the search's solutions
  first, then the first point met of each reading not yet explored (at most `MAX_READINGS`).
  A parameter is *determined* when the first-order analysis sees it (finite std, no loading on
  a poorly determined direction) and no acceptable point met lies a grid step away: the walk
  is local and may miss members (a step the band condition rejects may have neighbours it
  accepts), so narrowness alone is not taken as evidence.

The grid is fixed by the bounds, so the reported ranges do not depend on round-off in where a
start stopped: the same study gives the same report on any machine (a grid point whose
chi-square sits on the threshold is the exception, and the report says how the range is
resolved: to one grid step). Readings are ordered by their pairing (mode positions, then
whirl), not by a loss that differs only in round-off.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from . import kinds
from ._band import band_check
from ._fit import FitOptions, fit
from ._uncertainty import RTOL

#: grid points across each parameter's bounds (its natural scale: ln x for log scale)
FAMILY_GRID = 12
#: readings explored at most (each a walk of 2 P continuations)
MAX_READINGS = 4
#: singular values (dimensionless data sensitivity) below this are "poorly determined": the data
#: alone cannot narrow the direction below a factor e (or below the bound range)
POORLY_DETERMINED = 1.0


@dataclasses.dataclass(frozen=True)
class Reading:
    """One reading of the data: the measurements' pairing (`pairing_text`, one per
    measurement) and the range each parameter spans over its acceptable fits.

    Fields:
        pairing_text: what each measurement is paired with ('response peak 1 (forward) ...').
        key: the sortable pairing (mode positions, whirl codes) the readings are ordered by.
        values: the reading's solution (the parameters' SI values).
        lower, upper: the range of each parameter over the reading's acceptable fits (SI).
        at_lower_bound, at_upper_bound: whether the range reaches the last grid point inside a
            bound (the family runs on to the bound, or beyond the grid's resolution of it).
        determined: per parameter, the first-order analysis sees it and the reading's range is
            narrower than one grid step.
        solutions: how many of the identification's distinct solutions have this reading.
        explored: whether a walk started from it (from one of the search's solutions or from
            the first point met of it; at most `MAX_READINGS` readings are explored, the others
            are listed with the points met and do not count for `SolutionFamily.determined`).
    """

    pairing_text: tuple
    key: tuple
    values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    at_lower_bound: np.ndarray
    at_upper_bound: np.ndarray
    determined: np.ndarray
    solutions: int
    explored: bool


@dataclasses.dataclass(frozen=True)
class SolutionFamily:
    """What the data determine (`solution_family`).

    Fields:
        free_directions: singular values numerically zero (the family's dimension).
        poorly_determined_directions: singular values below `POORLY_DETERMINED` (zeros included).
        readings: `Reading`s, ordered by pairing.
        grid: grid points per parameter (`FAMILY_GRID`).
        steps: continuation steps run (compiled fits).
        determined: per parameter, the first-order analysis sees it (finite std, no loading on a
            poorly determined direction) and its range over every explored reading together is
            narrower than one grid step.
    """

    free_directions: int
    poorly_determined_directions: int
    readings: tuple
    grid: int
    steps: int
    determined: np.ndarray


def _grid(param):
    """(P, G) grid of natural coordinates, cell centres across each parameter's bounds."""
    zlo, zhi = (np.asarray(a) for a in param._bounds())
    f = (np.arange(FAMILY_GRID) + 0.5) / FAMILY_GRID
    return zlo[:, None] + (zhi - zlo)[:, None] * f[None, :]


def _profile_residuals(problem):
    """residuals(u, d) with the parameters of mask d["fixed"] held at d["u_fixed"]."""

    def residuals(u, d):
        return problem.residuals_u(jnp.where(d["fixed"], d["u_fixed"], u), d["inner"])

    return residuals


class _Point:
    """A member candidate evaluated on the full model: its reading, acceptance and Jacobian."""

    def __init__(self, problem, study, z, pairing, threshold, band_needed):
        data = problem.data(pairing)
        hz, pos, whirl, r, J = (np.asarray(a) for a in problem.full_model.evaluate_and_jacobian_z(jnp.asarray(z), data))
        self.z, self.J, self.pairing = np.asarray(z, dtype=float), J, pairing
        self.key = tuple((int(p), int(w)) for p, w in zip(pos, whirl))
        self.text = tuple(
            kinds.describe_pairing(m, int(p), int(w)) for m, p, w in zip(problem.measurements, pos, whirl)
        )
        loss = float(r @ r)
        ok = bool(np.isfinite(loss) and loss <= threshold)
        ok = ok and bool(np.all(kinds.within(problem.plan, r[: problem.n_data], study.accept_sigma)))
        if ok and band_needed:
            ok = all(b["ok"] for b in band_check(problem, self.z, hz))
        self.acceptable = ok


def _predict(problem, point, i, zi):
    """The point's z with z[i] moved to zi and the others moved along the family's tangent: the
    least-squares (minimum-norm, in the dimensionless coordinates) change that keeps the
    linearised weighted residuals where they are, kept inside the bounds."""
    z, J = point.z, point.J
    dz = np.zeros_like(z)
    dz[i] = zi - z[i]
    others = [j for j in range(z.size) if j != i]
    if others and np.all(np.isfinite(J)):
        S = problem.parameterisation.column_scales[others]
        step, *_ = np.linalg.lstsq(J[:, others] * S[None, :], -J[:, i] * dz[i], rcond=1e-10)
        dz[others] = step * S
    zlo, zhi = (np.asarray(a) for a in problem.parameterisation._bounds())
    margin = 1e-3 * (zhi - zlo)
    out = np.clip(z + dz, zlo + margin, zhi - margin)
    out[i] = zi
    return out


def _walk(problem, study, heads, threshold, options, residual_fn, band_needed, progress):
    """Continuation from every head point along every parameter's grid, both directions, all
    chains in one vmapped fit per step; returns the acceptable points met and the steps run."""
    param = problem.parameterisation
    P = param.size
    grid = _grid(param)
    chains = [(h, i, s) for h in range(len(heads)) for i in range(P) for s in (1, -1)]
    C = len(chains)
    targets = []  # per chain, the grid indices it walks, outward from its head
    for h, i, s in chains:
        zi = heads[h].z[i]
        above = [k for k in range(FAMILY_GRID) if grid[i, k] > zi]
        below = [k for k in range(FAMILY_GRID - 1, -1, -1) if grid[i, k] < zi]
        targets.append(above if s > 0 else below)
    current = [heads[h] for h, _, _ in chains]
    alive = np.array([len(t) > 0 for t in targets])
    fixed = np.zeros((C, P), bool)
    for c, (_, i, _) in enumerate(chains):
        fixed[c, i] = True
    stacked = jax.tree_util.tree_map(lambda *a: np.stack(a), *[problem.data(current[c].pairing) for c in range(C)])
    inner = jax.tree_util.tree_map(jnp.asarray, stacked)
    met, steps = [], 0
    total = max((len(t) for t in targets), default=0)
    for k in range(total):
        if not alive.any():
            break
        if progress is not None:
            progress(f"family: step {k + 1} of at most {total}, {int(alive.sum())} of {C} walks running")
        u_start = np.zeros((C, P))
        for c, (_, i, _) in enumerate(chains):
            zi = grid[i, targets[c][min(k, len(targets[c]) - 1)]] if targets[c] else current[c].z[i]
            z_new = _predict(problem, current[c], i, zi) if alive[c] else current[c].z
            u_start[c] = np.asarray(param.u_from_natural(jnp.asarray(z_new)))
        batch = {"fixed": jnp.asarray(fixed), "u_fixed": jnp.asarray(u_start), "inner": inner}
        res = jax.block_until_ready(fit(residual_fn, jnp.asarray(u_start), batch, problem.n_data, options=options))
        steps += 1
        U = np.where(fixed, u_start, np.asarray(res.u))
        for c in range(C):
            if not alive[c]:
                continue
            if k >= len(targets[c]) - 1:
                alive[c] = False
            z = np.asarray(param.natural_from_u(jnp.asarray(U[c])))
            if not np.all(np.isfinite(z)):
                alive[c] = False
                continue
            point = _Point(problem, study, z, current[c].pairing, threshold, band_needed)
            if point.acceptable:
                met.append(point)
                current[c] = point
            else:
                alive[c] = False
    return met, steps


def solution_family(problem, study, solutions, uncertainty, threshold, *, progress=None):
    """The `SolutionFamily` of an identification's acceptable `solutions` (dicts with "z",
    "pairing", "acceptable"; see `distinct_solutions`), or None when the sensitivity has no
    poorly determined direction (every parameter is then determined around the solution) or
    no solution is acceptable. `progress`: None or a callable taking a one-line message per step."""
    param = problem.parameterisation
    s = np.asarray(uncertainty.singular_values, dtype=float)
    if param.size == 0 or s.size == 0:
        return None
    free = int(np.sum(s <= RTOL * max(float(s.max()), 1e-300)))
    poor = int(np.sum(s < POORLY_DETERMINED))
    if poor == 0:
        return None
    band_needed = any(m.kind == "response_peak" and m.band_hz is not None for m in problem.measurements)
    heads = [
        _Point(problem, study, np.asarray(x["z"]), x["pairing"], threshold, band_needed)
        for x in solutions
        if x.get("acceptable") and x.get("pairing") is not None
    ]
    heads = [h for h in heads if h.acceptable]
    if not heads:
        return None
    options = FitOptions(quiet=True, max_iterations=study.options.max_iterations, tolerance=study.options.tolerance)
    residual_fn = _profile_residuals(problem)
    # one reading at a time (the same compiled fit, 2 P walks), from the search's solutions in the
    # order of their pairing, then from the first point met of each reading not yet explored
    queue = {}
    for h in heads:
        queue.setdefault(h.key, h)
    explored, points, steps = {}, list(heads), 0
    while queue and len(explored) < MAX_READINGS:
        key = min(queue)
        head = queue.pop(key)
        explored[key] = head
        met, n = _walk(problem, study, [head], threshold, options, residual_fn, band_needed, progress)
        steps += n
        points.extend(met)
        for pt in met:
            if pt.key not in explored and pt.key not in queue:
                queue[pt.key] = pt
    grid_step = np.array([(b - a) / FAMILY_GRID for a, b in (p.natural_bounds for p in param.parameters)])
    zlo, zhi = (np.asarray(a) for a in param._bounds())
    # determined needs both: the first-order analysis sees the parameter (finite std, no loading on a
    # poorly determined direction) and no acceptable point met lies a grid step away
    local = np.isfinite(np.asarray(uncertainty.std)) & ~np.isin(np.arange(param.size), uncertainty.poorly_determined)
    readings = []
    for key in sorted({pt.key for pt in points}):
        pts = [pt for pt in points if pt.key == key]
        Z = np.array([pt.z for pt in pts])
        first = explored.get(key, pts[0])
        lo, hi = Z.min(axis=0), Z.max(axis=0)
        readings.append(
            Reading(
                pairing_text=first.text,
                key=key,
                values=np.asarray(param.values_from_natural(jnp.asarray(first.z))),
                lower=np.asarray(param.values_from_natural(jnp.asarray(lo))),
                upper=np.asarray(param.values_from_natural(jnp.asarray(hi))),
                at_lower_bound=lo <= zlo + grid_step,
                at_upper_bound=hi >= zhi - grid_step,
                determined=local & ((hi - lo) < grid_step),
                solutions=sum(pt.key == key for pt in heads),
                explored=key in explored,
            )
        )
    Zx = np.array([pt.z for pt in points if pt.key in explored])
    determined = local & ((Zx.max(axis=0) - Zx.min(axis=0)) < grid_step)
    return SolutionFamily(
        free_directions=free,
        poorly_determined_directions=poor,
        readings=tuple(readings),
        grid=FAMILY_GRID,
        steps=steps,
        determined=determined,
    )


def _range_text(p, lo, hi, at_lo, at_hi):
    a = f"{p.lower:.4g} (bound)" if at_lo and lo <= p.lower * (1 + 1e-9) else f"{lo:.4g}"
    b = f"{p.upper:.4g} (bound)" if at_hi and hi >= p.upper * (1 - 1e-9) else f"{hi:.4g}"
    return f"{'<= ' if at_lo else ''}{a} .. {'>= ' if at_hi else ''}{b}"


def family_lines(family: SolutionFamily, problem) -> list:
    """The report's section on the family (readings and ranges), as text lines."""
    param = problem.parameterisation
    P = param.size
    det = family.determined
    n_det = int(np.sum(det)) if det.size else 0
    step = ", ".join(
        f"x {np.exp((b - a) / family.grid):.3g}" if p.scale == "log" else f"{(b - a) / family.grid:.4g}"
        for p, (a, b) in zip(param.parameters, (p.natural_bounds for p in param.parameters))
    )
    L = [
        f"What the data determine: {family.free_directions} of {P} directions are free (singular value 0) and "
        f"{family.poorly_determined_directions} poorly determined (< {POORLY_DETERMINED:g}); the acceptable fits "
        f"form a family, not a count of solutions. {n_det} of {P} parameters determined"
        + (f" ({', '.join(q for q, d in zip(param.paths, det) if d)})" if n_det else "")
        + ".",
        f"  Explored by continuation, one reading at a time (the search's solutions first, then the first point "
        f"met of each new reading, at most {MAX_READINGS}): every parameter stepped outward over a "
        f"{family.grid}-point grid across its bounds, the others refitted ({family.steps} compiled fits); a step is "
        "acceptable as a solution is (chi-square, every measurement within accept_sigma, the band condition). The "
        "ranges are those of the acceptable points met, resolved to one grid step (" + step + "); the family may "
        "reach further than a walk along one parameter at a time finds. A parameter is called determined only "
        "where the first-order analysis sees it too.",
    ]
    for k, r in enumerate(family.readings):
        L.append("")
        meas = "; ".join(f"{m.name} = {t}" for m, t in zip(problem.measurements, r.pairing_text))
        where = (
            (f"explored; {r.solutions} of the search's distinct solutions" if r.solutions else "explored from a point")
            if r.explored
            else "met by another reading's walk, not explored"
        )
        L.append(f"Reading {k + 1}: {meas} ({where})")
        rows = []
        for i, p in enumerate(param.parameters):
            rng = _range_text(p, r.lower[i], r.upper[i], r.at_lower_bound[i], r.at_upper_bound[i])
            rows.append([p.path, f"{r.values[i]:.4g}", rng, "yes" if r.determined[i] else "no"])
        L.extend(_indented_table(["parameter", "member", "range over the acceptable points met", "determined"], rows))
    return L


def _indented_table(headers, rows):
    cells = [headers, *rows]
    widths = [max(len(c[j]) for c in cells) for j in range(len(headers))]

    def line(c):
        return "  " + "  ".join(x.ljust(w) for x, w in zip(c, widths)).rstrip()

    return [line(headers), "  " + "  ".join("-" * w for w in widths), *(line(c) for c in rows)]


def family_json(family: SolutionFamily, problem) -> dict:
    """The `--json` document's "family" entry."""
    paths = problem.parameterisation.paths
    return {
        "free_directions": family.free_directions,
        "poorly_determined_directions": family.poorly_determined_directions,
        "grid": family.grid,
        "steps": family.steps,
        "determined": {q: bool(d) for q, d in zip(paths, family.determined)},
        "readings": [
            {
                "pairing": {m.name: t for m, t in zip(problem.measurements, r.pairing_text)},
                "explored": r.explored,
                "solutions": r.solutions,
                "member": {q: float(v) for q, v in zip(paths, r.values)},
                "range": {q: [float(a), float(b)] for q, a, b in zip(paths, r.lower, r.upper)},
                "reaches_bound": {q: [bool(a), bool(b)] for q, a, b in zip(paths, r.at_lower_bound, r.at_upper_bound)},
                "determined": {q: bool(d) for q, d in zip(paths, r.determined)},
            }
            for r in family.readings
        ],
    }


__all__ = [
    "FAMILY_GRID",
    "MAX_READINGS",
    "POORLY_DETERMINED",
    "Reading",
    "SolutionFamily",
    "family_json",
    "family_lines",
    "solution_family",
]
