"""The posterior of a study's values given its data (`posterior`): No-U-Turn sampling
(numpyro's NUTS, dense mass matrix, every chain in one vectorized, compiled program) of

    ln p(u | data) = -1/2 |r(u)|^2 + sum_i ln p_i(z_i) + sum_i ln |dz_i/du_i| + const

in the fit's unconstrained coordinates u (`rotorjax.identify._parameters`): r are the fit's own
weighted residuals (predicted - measured) / sigma, so the likelihood is the fit's Gaussian with
the measurements' sigmas, and the rows of `prior_sigma` priors are in it as in the fit; p_i is
the parameter's `prior` in its natural coordinate z (ln x for log scale, x for linear;
`rotorjax.identify._prior`); the last term is the log-Jacobian of the bounded map u -> z
(z = lo + (hi - lo) sigmoid(u)), without which a uniform prior on the bounds would be a
logistic one on u.

Pairing: each chain pairs the measurements with modes on its starting model (the
identification's own pairing for the chains that start at its best solution) and holds that
pairing fixed while it samples. All chains, whatever their pairings, run in one vectorized
program. After sampling, the draws are checked: where the nearest pairing of a draw would
choose another mode than its chain's, it is counted (`Posterior.pairing_changed`) and reported.
Response peaks have no pairing (each is searched in its window at every draw); where a peak jumps
to another mode the likelihood is not smooth and the sampler diverges there: divergences are
counted and reported, never hidden.

The x/y mirror: where the mirror (`rotorjax.identify.mirror_permutation`: kxx <-> kyy, ...)
maps the parameters onto themselves with the same bounds and priors and leaves the likelihood
unchanged (checked at the chains' starts: frequency data cannot tell x from y; a response seen
by an x probe can), the posterior is symmetric and chains started in the two mirrors would never
mix. The draws are then folded onto one canonical half (the first mirrored parameter >= its
image, e.g. kxx >= kyy of the first bearing fitted in both directions) before any summary; the
other half is its mirror image (`Posterior.mirror`).

Summaries per parameter (`Posterior`): median, 90 % interval (5 % and 95 % quantiles),
"determined" (the 90 % interval narrower than `DETERMINED_FRACTION` = 1/10 of the prior's 90 %
interval, both on the parameter's scale: ln x for log scale), rank-normalised split R-hat (the
larger of the bulk and the folded one, Vehtari, Gelman, Simpson, Carpenter & Buerkner 2021) and
bulk effective sample size (the rank-normalised split chains' ESS, numpyro's estimator); the
posterior correlations of z, the determined combinations (principal directions of the
posterior in units of the prior widths), the predicted measured quantities with 90 % bands.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import time
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .._compile import compile_bound_jit
from ._prior import log_prior_z, prior_draws_z
from ._solutions import mirror_permutation
from .kinds.spectral import PairingError

#: a parameter's chains have mixed when its rank-normalised split R-hat is at most this
MAX_RHAT = 1.01
#: and its bulk ESS at least this many per chain (Vehtari et al. 2021: 100 per chain)
MIN_ESS_PER_CHAIN = 100
#: determined: the 90 % interval narrower than this fraction of the prior's, on the parameter's scale
DETERMINED_FRACTION = 0.1
#: draws (over all chains) at which the predicted quantities and the pairing are evaluated
CHECK_DRAWS = 200
#: z-score of the 5 % / 95 % quantiles of a normal distribution (90 % interval: +-1.645 std)
Z90 = 1.6448536269514722


class RESULTS(enum.Enum):
    """How the sampling went (the worst that applies; `Posterior.message` says every one)."""

    successful = "sampled: the chains mixed (R-hat <= 1.01, bulk ESS >= 100 per chain), no divergences"
    not_mixed = "not mixed: a chain is stuck or the chains disagree (R-hat > 1.01 or bulk ESS < 100 per chain)"
    divergent = "divergent transitions: the sampler could not follow the posterior somewhere"
    pairing_changed = "the chains' pairing of measurements to modes is not the nearest one at some draws"

    @property
    def message(self) -> str:
        return self.value


@dataclasses.dataclass(frozen=True)
class Posterior:
    """The outcome of `posterior` (arrays per parameter follow `paths`; values in SI units).

    Fields:
        paths: the parameters' paths; scales: "log" / "linear" per parameter.
        values: (chains, draws, P) the draws in SI units (folded onto the canonical mirror half).
        natural: (chains, draws, P) the same in natural coordinates (ln x for log scale).
        median, interval_90: (P,), (P, 2) posterior median and 5 % / 95 % quantiles (SI).
        prior_interval_90: (P, 2) the prior's 5 % / 95 % quantiles (SI).
        width_ratio: (P,) posterior over prior 90 % width on the parameter's scale.
        determined: (P,) width_ratio < `DETERMINED_FRACTION`.
        rhat, ess: (P,) rank-normalised split R-hat, bulk effective sample size.
        divergences: divergent transitions after warmup, all chains.
        steps: mean leapfrog steps (gradient evaluations) per draw.
        correlation: (P, P) posterior correlation of the natural coordinates.
        combinations: ((weights (P,) on z, width ratio), ...), the determined combinations.
        predicted_median, predicted_interval_90: (R,), (R, 2) the measured rows predicted.
        pairing_checked, pairing_changed: draws checked / where the nearest pairing differs.
        pairings: distinct pairings the chains ran with.
        mirror: what the x/y mirror fold did ("" when not applied).
        result, message: `RESULTS` member, one line with every finding.
        chains, warmup, samples, seed, sampler, library, wall_s: how it ran.
    """

    paths: tuple
    scales: tuple
    values: np.ndarray
    natural: np.ndarray
    median: np.ndarray
    interval_90: np.ndarray
    prior_interval_90: np.ndarray
    width_ratio: np.ndarray
    determined: np.ndarray
    rhat: np.ndarray
    ess: np.ndarray
    divergences: int
    steps: float
    correlation: np.ndarray
    combinations: tuple
    predicted_median: np.ndarray
    predicted_interval_90: np.ndarray
    pairing_checked: int
    pairing_changed: int
    pairings: int
    mirror: str
    result: RESULTS
    message: str
    chains: int
    warmup: int
    samples: int
    seed: int
    sampler: str = "nuts"
    library: str = ""
    wall_s: float = 0.0


def _log_jacobian(parameterisation, u):
    """sum_i ln |dz_i / du_i| of z = lo + (hi - lo) sigmoid(u)."""
    zlo, zhi = parameterisation._bounds()
    return jnp.sum(jnp.log(zhi - zlo) + jax.nn.log_sigmoid(u) + jax.nn.log_sigmoid(-u))


def posterior_log_density(problem: Any, pairing: Any = None, hz: Any = None, *, data: Any = None) -> Callable:
    """u -> ln p(u | data) + const of `problem` (a `Problem`) with the pairing held fixed
    (`problem.pair_at`; None: the pairing on the model at the initial values) and the measured
    rows `hz` (None: the study's), or `data` (`problem.data(pairing, hz)`, possibly traced).
    Pure and traceable (jit, grad, vmap)."""
    param = problem.parameterisation
    if data is None:
        if pairing is None:
            pairing, _ = problem.pair_at(param.init(), check=False)
        data = problem.data(pairing, hz)

    def log_density(u):
        z = param.natural_from_u(u)
        r = problem.residuals_z(z, data)
        return -0.5 * (r @ r) + log_prior_z(param.parameters, z) + _log_jacobian(param, u)

    return log_density


def _rank_normal(x):
    """Rank-normalised draws (C, N) (Vehtari et al. 2021, eq. 14)."""
    flat = x.ravel()
    r = np.empty(flat.size)
    r[np.argsort(flat, kind="stable")] = np.arange(1, flat.size + 1)
    return np.asarray(jax.scipy.special.ndtri((r - 0.375) / (flat.size + 0.25))).reshape(x.shape)


def _split(x):
    h = x.shape[1] // 2
    return np.concatenate([x[:, :h], x[:, h : 2 * h]], axis=0)


def diagnostics(draws) -> tuple:
    """(rank-normalised split R-hat (bulk and folded, the larger), bulk ESS) of draws
    (chains, draws, P), per parameter."""
    from numpyro.diagnostics import effective_sample_size, gelman_rubin

    x = np.asarray(draws, dtype=float)
    rhat, ess = [], []
    for i in range(x.shape[2]):
        xi = x[:, :, i]
        if np.ptp(xi) == 0:
            rhat.append(np.nan)
            ess.append(np.nan)
            continue
        bulk = _split(_rank_normal(xi))
        folded = _split(_rank_normal(np.abs(xi - np.median(xi))))
        rhat.append(max(float(gelman_rubin(bulk)), float(gelman_rubin(folded))))
        ess.append(float(effective_sample_size(bulk)))
    return np.array(rhat), np.array(ess)


def _symmetric_mirror(problem, u_points, screened=0):
    """The mirror permutation when the posterior is mirror-symmetric (same priors, the same
    self-paired loss at every point and at its image), else None."""
    param = problem.parameterisation
    perm = mirror_permutation(param)
    if perm is None:
        return None
    ps = param.parameters
    for i, j in enumerate(perm):
        a, b = ps[i], ps[j]
        if (a.prior, a.prior_sigma) != (b.prior, b.prior_sigma):
            return None
        if a.prior_sigma is not None and param.initial[i] != param.initial[j]:
            return None
    z = np.asarray(param.natural_from_u(jnp.asarray(u_points)))
    um = np.asarray(param.u_from_natural(jnp.asarray(z[:, perm])))
    from ._global import screen

    pts = np.concatenate([u_points, um])
    n, m = len(u_points), len(pts)
    if screened >= m:  # padded to the screen's size: the identification's compiled screen is reused
        pts = np.concatenate([pts, np.repeat(pts[:1], screened - m, axis=0)])
    loss = np.asarray(screen(problem.screen_loss_u, jnp.asarray(pts)))[:m]
    a, b = loss[:n], loss[n:]
    if not np.all(np.isfinite(loss)) or np.any(np.abs(a - b) > 1e-6 * np.maximum(a, b) + 1e-9):
        return None
    return perm


def _starts(identification, chains, rng):
    """(chains, P) starting points in u and the index of the solution each starts from: the
    acceptable distinct solutions first, then points dispersed about them (twice the Laplace
    std in u, at most 1)."""
    param = identification.problem.parameterisation
    sols = [np.asarray(s["z"]) for s in identification.solutions if s.get("acceptable")]
    sols = sols or [np.asarray(identification.z)]
    us = [np.asarray(param.u_from_natural(jnp.asarray(z))) for z in sols]
    zlo, zhi = param._bounds()
    out, which = [], []
    for k in range(chains):
        j = k % len(us)
        u = us[j]
        if k >= len(us):
            s = 1.0 / (1.0 + np.exp(-u))
            std_u = np.asarray(identification.uncertainty.std, dtype=float) / ((zhi - zlo) * s * (1 - s))
            std_u = np.where(np.isfinite(std_u), np.clip(std_u, 1e-6, 0.5), 0.5)
            u = u + 2.0 * std_u * rng.standard_normal(u.shape)
        out.append(u)
        which.append(j)
    return np.array(out), which


def _pairing_key(pairing):
    """What a pairing chooses: its integer arrays (the paired modes' positions and codes), not
    the reference mode shapes it tracks them by."""
    leaves, tree = jax.tree_util.tree_flatten(pairing)
    chosen = [np.asarray(a) for a in leaves if np.asarray(a).dtype.kind in "iub"]
    return (str(tree), *(a.astype(np.int64).tobytes() for a in chosen))


@functools.lru_cache(maxsize=8)
def _chains_program(problem, warmup, samples, dense_mass, max_tree_depth, target_accept):
    """jit: (keys (B, 2), u0 (B, P), data batched over B) -> (draws u (B, N, P), diverging (B, N),
    leapfrog steps (B, N)): every chain, with its own measured rows and pairing, in one vmapped
    program (numpyro's NUTS kernel with its warmup adaptation), compiled once per problem."""
    from numpyro.infer.hmc import hmc

    def potential_gen(data):
        log_density = posterior_log_density(problem, data=data)

        def potential(u):
            lp = log_density(u)
            return jnp.where(jnp.isfinite(lp), -lp, jnp.inf)

        return potential

    init_kernel, sample_kernel = hmc(potential_fn_gen=potential_gen, algo="NUTS")

    def chain(key, u0, data):
        state = init_kernel(
            u0,
            warmup,
            dense_mass=dense_mass,
            target_accept_prob=target_accept,
            max_tree_depth=max_tree_depth,
            model_args=(data,),
            rng_key=key,
        )

        def step(st, _):
            st = sample_kernel(st, model_args=(data,))
            return st, (st.z, st.diverging, st.num_steps)

        state, _ = jax.lax.scan(step, state, None, length=warmup)
        _, draws = jax.lax.scan(step, state, None, length=samples)
        return draws

    return compile_bound_jit(jax.vmap(chain))


def posterior_draws(
    problem: Any,
    u0: Any,
    data: Any,
    *,
    warmup: int = 500,
    samples: int = 1000,
    seed: int = 0,
    dense_mass: bool = True,
    max_tree_depth: int = 10,
    target_accept: float = 0.8,
) -> tuple:
    """NUTS chains of `problem`'s posterior, one per row of `u0` (B, P), each with its own data
    (`problem.data(pairing, hz)` stacked over B: measured rows and pairing), in one compiled,
    vmapped program. Returns numpy (draws u (B, samples, P), diverging (B, samples), leapfrog
    steps per draw (B, samples))."""
    options = (int(warmup), int(samples), bool(dense_mass), int(max_tree_depth), float(target_accept))
    run = _chains_program(problem, *options)
    keys = jax.random.split(jax.random.PRNGKey(seed), len(u0))
    u, div, steps = run(keys, jnp.asarray(u0, dtype=float), data)
    return np.asarray(u), np.asarray(div), np.asarray(steps)


def _check_draws(problem, pairing, z):
    """Predicted rows at draws z (D, P), and whether the nearest pairing differs at each.

    A loop over the few checked draws through the programs the identification compiled already
    (the full-model evaluation, the spectra of `pair_at`): a vmapped program of its own would
    cost more to compile than the loop takes."""
    data = problem.data(pairing)
    held = _pairing_key(pairing)
    ev = problem.full_model.evaluate_and_jacobian_z
    param = problem.parameterisation
    rows, changed = [], []
    for zz in np.asarray(z):
        rows.append(np.asarray(ev(jnp.asarray(zz), data).predicted))
        if problem.layout.pairs:
            try:
                near, _ = problem.pair_at(np.asarray(param.u_from_natural(jnp.asarray(zz))), check=False)
                changed.append(_pairing_key(near) != held)
            except PairingError:
                changed.append(True)
        else:
            changed.append(False)
    return np.array(rows), np.array(changed, bool)


def _combinations(z, prior_width):
    """Principal directions of the posterior of z / prior width whose 90 % width is below
    `DETERMINED_FRACTION`: ((weights on z, largest |weight| 1, width ratio), ...), narrowest first."""
    s = z / prior_width
    if s.shape[1] < 2:
        return ()
    _, vecs = np.linalg.eigh(np.cov(s, rowvar=False))
    out = []
    for v in vecs.T:
        w = s @ v
        ratio = float(np.quantile(w, 0.95) - np.quantile(w, 0.05))
        if ratio < DETERMINED_FRACTION:
            wz = v / prior_width
            wz = wz / wz[np.argmax(np.abs(wz))]
            out.append((wz, ratio))
    return tuple(sorted(out, key=lambda c: c[1]))


def posterior(
    study: Any,
    identification: Any = None,
    *,
    chains: int = 4,
    warmup: int = 500,
    samples: int = 1000,
    seed: int = 0,
    dense_mass: bool = True,
    max_tree_depth: int = 10,
    target_accept: float = 0.8,
) -> Posterior:
    """Sample the posterior of a study's parameters given its measurements (module docstring).

    Arguments:
        study: a `Study` (`load_study`); its parameters' `prior` and `prior_sigma` are the prior.
        identification: `identify(study)`'s result, whose solutions start the chains (None: run it).
        chains, warmup, samples, seed: NUTS chains side by side, adaptation steps and draws per
            chain, the seed (a study's `[posterior]` table gives them to the CLI).
        dense_mass: adapt a dense mass matrix (follows the ridges of underdetermined problems;
            False: diagonal).
        max_tree_depth, target_accept: NUTS' tree depth (at most 2^depth - 1 steps per draw) and
            the step-size adaptation's target acceptance probability.

    Returns:
        A `Posterior`; its `result` and `message` report stuck chains, divergences and pairing
        changes.
    """
    import numpyro

    t0 = time.perf_counter()
    if identification is None:
        from ._study import identify

        identification = identify(study, quiet=True)
    problem = identification.problem
    param = problem.parameterisation
    rng = np.random.default_rng(seed)
    u0, which = _starts(identification, chains, rng)
    pairings = []
    for k, u in enumerate(u0):
        if which[k] == 0:
            pairings.append(identification.pairing)
            continue
        try:
            pairings.append(problem.pair_at(u, check=False)[0])
        except PairingError:
            pairings.append(identification.pairing)
    groups = {}
    for k, p in enumerate(pairings):
        groups.setdefault(_pairing_key(p), []).append(k)
    stacked = jax.tree_util.tree_map(lambda *a: np.stack(a), *[problem.data(p) for p in pairings])
    U, div, steps = posterior_draws(
        problem,
        u0,
        stacked,
        warmup=warmup,
        samples=samples,
        seed=seed,
        dense_mass=dense_mass,
        max_tree_depth=max_tree_depth,
        target_accept=target_accept,
    )
    Z = Z_raw = np.asarray(param.natural_from_u(jnp.asarray(U)))
    perm = _symmetric_mirror(problem, u0, int(getattr(identification, "candidates", 0) or 0))
    mirror = ""
    if perm is not None:
        i0 = int(np.flatnonzero(perm != np.arange(len(perm)))[0])
        j0 = int(perm[i0])
        flip = Z[..., i0] < Z[..., j0]
        Z = np.where(flip[..., None], Z[..., perm], Z)
        paths = param.paths
        mirror = (
            f"x/y mirror folded: the likelihood and priors are mirror-symmetric, so the draws are shown on the half "
            f"{paths[i0]} >= {paths[j0]} ({np.mean(flip):.0%} of the draws were mirrored onto it); the other half "
            "is its mirror image (kxx <-> kyy, cxx <-> cyy, cross terms kept) and equally probable"
        )
    X = np.asarray(param.values_from_natural(jnp.asarray(Z)))
    flat_z, flat_x = Z.reshape(-1, param.size), X.reshape(-1, param.size)
    prior_z = prior_draws_z(param.parameters, param.initial)
    prior_width = np.quantile(prior_z, 0.95, axis=0) - np.quantile(prior_z, 0.05, axis=0)
    width = np.quantile(flat_z, 0.95, axis=0) - np.quantile(flat_z, 0.05, axis=0)
    ratio = width / prior_width
    prior_x = np.asarray(param.values_from_natural(jnp.asarray(np.quantile(prior_z, [0.05, 0.95], axis=0))))
    rhat, ess = diagnostics(Z)
    corr = np.corrcoef(flat_z, rowvar=False).reshape(param.size, param.size)

    # predictions and the pairing check at thinned draws, chain group by chain group
    per_chain = max(1, CHECK_DRAWS // chains)
    take = np.unique(np.linspace(0, samples - 1, min(per_chain, samples)).astype(int))
    rows, changed = [], []
    for idx in groups.values():
        zc = Z_raw[idx][:, take].reshape(-1, param.size)
        r, c = _check_draws(problem, pairings[idx[0]], zc)
        rows.append(r)
        changed.append(c)
    rows, changed = np.concatenate(rows), np.concatenate(changed)
    finite = np.all(np.isfinite(rows), axis=1)
    good = rows[finite] if np.any(finite) else np.full((1, rows.shape[1]), np.nan)

    result, notes = RESULTS.successful, []
    bad_r = [i for i in range(param.size) if not rhat[i] <= MAX_RHAT]
    bad_e = [i for i in range(param.size) if not ess[i] >= MIN_ESS_PER_CHAIN * chains]
    if bad_r or bad_e:
        result = RESULTS.not_mixed
        worst = max(bad_r or bad_e, key=lambda i: rhat[i] if np.isfinite(rhat[i]) else np.inf)
        notes.append(
            f"not mixed: R-hat > {MAX_RHAT} for {len(bad_r)} and bulk ESS < {MIN_ESS_PER_CHAIN * chains} for "
            f"{len(bad_e)} of {param.size} parameters (worst {param.paths[worst]}: R-hat {rhat[worst]:.3g}, "
            f"ESS {ess[worst]:.0f}); read the intervals as rough, or run more chains, warmup or samples"
        )
    n_div = int(np.sum(div))
    if n_div:
        result = RESULTS.divergent if result is RESULTS.successful else result
        notes.append(
            f"{n_div} of {div.size} transitions diverged (in {int(np.sum(np.any(div, axis=1)))} of {chains} chains): "
            "the sampler could not follow the posterior there (a response peak jumping to another mode, or a "
            "ridge too thin for the step); the intervals may miss that region"
        )
    n_changed = int(np.sum(changed))
    if n_changed:
        result = RESULTS.pairing_changed if result is RESULTS.successful else result
        notes.append(
            f"at {n_changed} of {changed.size} checked draws the nearest mode of a measurement is not the one its "
            "chain holds (paired at the chain's start)"
        )
    if len(groups) > 1:
        notes.append(f"the chains ran with {len(groups)} different pairings (started from different solutions)")
    if not notes:
        notes.append(result.message)
    head = f"{chains} chains x {samples} draws ({warmup} warmup), {float(np.mean(steps)):.1f} gradient steps per draw"
    return Posterior(
        paths=tuple(param.paths),
        scales=tuple(p.scale for p in param.parameters),
        values=X,
        natural=Z,
        median=np.median(flat_x, axis=0),
        interval_90=np.quantile(flat_x, [0.05, 0.95], axis=0).T,
        prior_interval_90=prior_x.T,
        width_ratio=ratio,
        determined=ratio < DETERMINED_FRACTION,
        rhat=rhat,
        ess=ess,
        divergences=n_div,
        steps=float(np.mean(steps)),
        correlation=corr,
        combinations=_combinations(flat_z, prior_width),
        predicted_median=np.median(good, axis=0),
        predicted_interval_90=np.quantile(good, [0.05, 0.95], axis=0).T,
        pairing_checked=int(changed.size),
        pairing_changed=n_changed,
        pairings=len(groups),
        mirror=mirror,
        result=result,
        message=head + "; " + "; ".join(notes),
        chains=chains,
        warmup=warmup,
        samples=samples,
        seed=seed,
        library=f"numpyro {numpyro.__version__}",
        wall_s=time.perf_counter() - t0,
    )


__all__ = [
    "CHECK_DRAWS",
    "DETERMINED_FRACTION",
    "MAX_RHAT",
    "MIN_ESS_PER_CHAIN",
    "RESULTS",
    "Posterior",
    "diagnostics",
    "posterior",
    "posterior_draws",
    "posterior_log_density",
]
