"""The distinct solutions of a study's fits (`distinct_solutions`: the optima of all starts
clustered, each judged acceptable or not) and the x/y mirror of the best one
(`mirror_permutation`), a twin the data may not separate."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..model import support_type
from . import kinds
from ._fit import CONVERGED_REASONS
from ._global import cluster
from ._parameters import Parameterisation
from .kinds.spectral import PairingError


def _mirror_path(path: str) -> str:
    """The path's image under the x/y twin: its support type's `mirror` (a bearing's or
    housing's kxx <-> kyy, cxx <-> cyy, the cross terms kept: `rotorjax.model._supports.MIRROR`
    says why); other paths map to themselves."""
    parts = path.split(".")
    support = support_type(parts[0])
    if support is not None and parts[-1] in support.mirror:
        return ".".join([*parts[:-1], support.mirror[parts[-1]]])
    return path


def mirror_permutation(parameterisation: Parameterisation) -> np.ndarray | None:
    """The x/y mirror as a permutation of the fitted parameters (parameter i takes the value
    of parameter perm[i]), or None when the parameters have no such image (a fitted kxx
    without its kyy, other bounds or scale) or the mirror moves nothing."""
    params = parameterisation.parameters
    key = {frozenset(p.paths): j for j, p in enumerate(params)}
    perm = []
    for p in params:
        j = key.get(frozenset(_mirror_path(q) for q in p.paths))
        if j is None:
            return None
        o = params[j]
        if (o.lower, o.upper, o.scale) != (p.lower, p.upper, p.scale):
            return None
        perm.append(j)
    if perm == list(range(len(params))):
        return None
    return np.array(perm)


MIRROR_NOTE = (
    "the x/y mirror of solution 1 (kxx <-> kyy and cxx <-> cyy on every bearing and housing, a "
    "housing's mx <-> my, cross-coupled terms kept): it mirrors the rotor at the same spin, so natural "
    "frequencies, critical speeds and orbit-major peaks are identical; to separate the twins, measure in "
    "one direction (a y-only sensor, a mode shape or response read in x or y), a phase, or a cross-coupled "
    "term"
)


def distinct_solutions(
    problem, study, res, pairings, best, z_best, J_best, loss_best, hz_best, ok_best, threshold, within
):
    """The distinct solutions, best first: dicts with z, values, loss, converged, predicted,
    acceptable, starts, pairing (the measurements' pairing at that optimum), note (see
    `identify`)."""
    param = problem.parameterisation
    scales = param.column_scales
    B = len(pairings)
    zs = np.array(jax.vmap(param.natural_from_u)(res.u))
    zs[best] = z_best
    losses = np.array(res.loss, dtype=float)
    losses[best] = loss_best
    conv = np.isin(np.asarray(res.reason), CONVERGED_REASONS)
    Js, preds = [], []
    for b in range(B):
        d = problem.data(pairings[b])
        if b == best:
            Js.append(J_best)
            preds.append(hz_best)
            continue
        if not np.isfinite(losses[b]):
            Js.append(np.full_like(J_best, np.nan))
            preds.append(np.full(problem.n_data, np.nan))
            continue
        hz_b, _, _, r_b, J_b = problem.full_model.evaluate_and_jacobian_z(jnp.asarray(zs[b]), d)
        losses[b] = float(np.asarray(r_b) @ np.asarray(r_b))  # on the full model, as the best's
        Js.append(np.asarray(J_b))
        preds.append(np.asarray(hz_b))
    order = np.argsort(np.where(np.isfinite(losses), losses, np.inf), kind="stable")
    order = np.array([best] + [int(i) for i in order if i != best], dtype=int)
    groups = cluster(zs[order], losses[order], [Js[i] for i in order], scales=scales)
    groups = [[int(order[i]) for i in g] for g in groups]
    # the reported best (`_best_in_band` may pick another than the lowest loss) heads the first
    mine = next(k for k, g in enumerate(groups) if best in g)
    head = groups.pop(mine)
    groups.insert(0, [best] + [i for i in head if i != best])

    def acceptable(loss, pred):
        return bool(
            loss <= threshold and np.all(kinds.within(problem.plan, problem.weighted_rows(pred), study.accept_sigma))
        )

    out = []
    for g in groups:
        h = g[0]
        out.append(
            {
                "z": zs[h],
                "values": np.asarray(param.values_from_natural(jnp.asarray(zs[h]))),
                "loss": float(losses[h]),
                "converged": bool(ok_best if h == best else conv[h]),
                "predicted": preds[h],
                "acceptable": acceptable(losses[h], preds[h]),
                "starts": len(g),
                "pairing": pairings[h],
                "note": "",
            }
        )
    perm = mirror_permutation(param)
    if perm is not None:
        zm = np.asarray(z_best)[perm]
        um = np.asarray(param.u_from_natural(jnp.asarray(zm)))
        try:
            pm, _ = problem.pair_at(um, check=False)
            ev = problem.full_model.evaluate_and_jacobian_z
            hm, _, _, rm, _ = (np.asarray(a) for a in ev(jnp.asarray(zm), problem.data(pm)))
            lm = float(rm @ rm)
        except PairingError:
            lm = np.inf
        distinct = np.max(np.abs(zm - z_best) / scales) > 1e-6
        if distinct and np.isfinite(lm) and abs(lm - loss_best) <= 1e-6 * loss_best + 1e-9:
            twin = None
            for k, s in enumerate(out[1:], start=1):
                d = zm - s["z"]
                if np.max(np.abs(d / scales)) <= 1e-4 or float(np.sum((J_best[:, perm] @ d) ** 2)) <= 1.0:
                    twin = k
                    break
            if twin is None:
                out.append(
                    {
                        "z": zm,
                        "values": np.asarray(param.values_from_natural(jnp.asarray(zm))),
                        "loss": lm,
                        "converged": bool(ok_best),
                        "predicted": hm,
                        "acceptable": acceptable(lm, hm),
                        "starts": 0,
                        "pairing": pm,
                        "note": MIRROR_NOTE + " (constructed from solution 1; no start ended there)",
                    }
                )
                twin = len(out) - 1
            else:
                out[twin]["note"] = MIRROR_NOTE
            out[0]["note"] = f"best; solution {twin + 1} is its x/y mirror"
    if not out[0]["note"]:
        out[0]["note"] = "best" + ("" if out[0]["acceptable"] else " (its fit is not acceptable)")
    for s in out[1:]:
        if not s["note"]:
            s["note"] = f"another optimum that fits acceptably (chi-square {s['loss']:.3g} <= {threshold:.3g})"
    kept = [out[0]] + [s for s in out[1:] if s["acceptable"]]
    twin = next((j for j, t in enumerate(kept) if t["note"].startswith(MIRROR_NOTE)), None)
    if out[0]["note"].startswith("best; solution"):  # renumbered after dropping unacceptable optima
        out[0]["note"] = f"best; solution {twin + 1} is its x/y mirror" if twin is not None else "best"
    return kept


__all__ = [
    "MIRROR_NOTE",
    "distinct_solutions",
    "mirror_permutation",
]
