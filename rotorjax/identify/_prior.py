"""Priors of the posterior (`rotorjax.identify.posterior`) and the study's `[posterior]` options.

A parameter's `prior` (the `[[parameter]]` key, `Parameter.prior`) is one of

* ``"uniform"`` (the default): uniform over the bounds on the parameter's scale (uniform in
  ln x for ``scale = "log"``, in x for ``"linear"``);
* ``"normal:MEAN:STD"``: x ~ Normal(MEAN, STD) in the value's SI units, truncated to the bounds;
* ``"lognormal:MEDIAN:SIGMA_LN"``: ln x ~ Normal(ln MEDIAN, SIGMA_LN), truncated to the bounds.

The existing ``prior_sigma`` keeps its meaning: a Gaussian of that std in the natural coordinate
(ln x for log scale), centred on the initial value, on top of the uniform one (it is a residual
row of the fit, so it enters the likelihood term -1/2 |r|^2 as in the fit).

Densities are written in the natural coordinate z (ln x for log scale, x for linear);
`log_prior_z` drops constants (the truncation's normalisation is one).
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np

PRIORS = ("uniform", "normal", "lognormal")
SAMPLERS = ("nuts",)
PRIOR_FORMAT = "'uniform', 'normal:MEAN:STD' or 'lognormal:MEDIAN:SIGMA_LN' (STD, SIGMA_LN > 0; MEDIAN > 0)"


@dataclasses.dataclass(frozen=True)
class PosteriorOptions:
    """The study's `[posterior]` table (`rotorjax identify --posterior` uses the defaults).

    Fields:
        sampler: "nuts" (numpyro's No-U-Turn sampler, the only one).
        chains: Markov chains, run side by side (vectorized: one compiled program).
        warmup: adaptation steps per chain (step size and the mass matrix), discarded.
        samples: draws kept per chain.
        seed: seed of the chains' random numbers and of the dispersed starts.
    """

    sampler: str = "nuts"
    chains: int = 4
    warmup: int = 500
    samples: int = 1000
    seed: int = 0


def parse_prior(text) -> tuple | None:
    """("uniform",), ("normal", mean, std) or ("lognormal", median, sigma_ln); None if malformed."""
    if not isinstance(text, str):
        return None
    parts = text.strip().split(":")
    if parts == ["uniform"]:
        return ("uniform",)
    if len(parts) != 3 or parts[0] not in ("normal", "lognormal"):
        return None
    try:
        a, b = float(parts[1]), float(parts[2])
    except ValueError:
        return None
    if not (math.isfinite(a) and math.isfinite(b)) or b <= 0 or (parts[0] == "lognormal" and a <= 0):
        return None
    return (parts[0], a, b)


def prior_of(parameter) -> tuple:
    """The parsed prior of a `Parameter` (uniform when it has none)."""
    spec = parse_prior(getattr(parameter, "prior", "uniform"))
    if spec is None:
        raise ValueError(f"{parameter.path}: prior must be {PRIOR_FORMAT}, got {parameter.prior!r}")
    return spec


def log_prior_z(parameters, z):
    """Sum over parameters of ln p(z_i), up to a constant (traceable; z: natural coordinates)."""
    total = jnp.zeros((), dtype=z.dtype)
    for i, p in enumerate(parameters):
        spec = prior_of(p)
        if spec[0] == "uniform":
            continue
        zi = z[i]
        log = p.scale == "log"
        if spec[0] == "normal":
            x = jnp.exp(zi) if log else zi
            total = total - 0.5 * ((x - spec[1]) / spec[2]) ** 2 + (zi if log else 0.0)  # + ln |dx/dz|
        else:
            lnx = zi if log else jnp.log(zi)
            total = total - 0.5 * ((lnx - math.log(spec[1])) / spec[2]) ** 2 - (0.0 if log else lnx)
    return total


def prior_draws_z(parameters, initial, count: int = 20000, seed: int = 12345) -> np.ndarray:
    """(count, P) independent draws of every parameter's prior in natural coordinates (the
    truncation by rejection), for the prior's interval; a prior with almost no mass inside the
    bounds falls back to the uniform one."""
    rng = np.random.default_rng(seed)
    out = np.empty((count, len(parameters)))
    for i, p in enumerate(parameters):
        zlo, zhi = p.natural_bounds
        spec = prior_of(p)
        log = p.scale == "log"
        n = 20 * count
        if spec[0] == "normal":
            x = rng.normal(spec[1], spec[2], n)
            ok = (x > p.lower) & (x < p.upper)
            z = np.log(np.where(ok, x, 1.0)) if log else x
        elif spec[0] == "lognormal":
            lnx = rng.normal(math.log(spec[1]), spec[2], n)
            z = lnx if log else np.exp(lnx)
            ok = (z > zlo) & (z < zhi)
        else:
            z = rng.uniform(zlo, zhi, n)
            ok = np.ones(n, bool)
        if p.prior_sigma is not None:  # the fit's Gaussian prior row, centred on the initial value
            z0 = math.log(initial[i]) if log else initial[i]
            ok &= rng.uniform(size=n) < np.exp(-0.5 * ((z - z0) / p.prior_sigma) ** 2)
        z = z[ok]
        out[:, i] = z[:count] if z.size >= count else rng.uniform(zlo, zhi, count)
    return out


__all__ = ["PRIORS", "PRIOR_FORMAT", "SAMPLERS", "PosteriorOptions", "log_prior_z", "parse_prior", "prior_draws_z"]
