"""Shared by the ROSS-parity tests of FRFs, stability, UCS and API 684 margins: the committed
ROSS 3.1.0 data (benchmarks/ross/make_analyses_reference.py) and independent dense numpy
references used for finite differences."""

import json
from pathlib import Path

import numpy as np
import scipy.linalg as sl
from scipy.optimize import brentq

import rotorjax as rj

DATA = json.loads((Path(__file__).parent / "data" / "ross_analyses.json").read_text())
RPM = np.pi / 30.0


def model(key):
    return rj.rotor_from_dict(DATA["models"][key], source=key)


def matrices(rotor, rpm=None):
    s = rj.assemble(rotor, rpm)
    return tuple(np.asarray(x) for x in (s.M, s.C, s.G, s.K))


def log_decs(rotor, rpm, count):
    """Log decrements of the `count` lowest modes from the inverse state matrix
    [[-K^-1 (C + Omega G), -K^-1 M], [I, 0]] (its largest eigenvalues 1/lambda are the lowest
    modes, accurate to rounding relative to themselves), scipy.linalg.eigvals."""
    M, C, G, K = matrices(rotor, rpm)
    n = K.shape[0]
    B = np.block([[-np.linalg.solve(K, C + rpm * RPM * G), -np.linalg.solve(K, M)], [np.eye(n), np.zeros((n, n))]])
    mu = sl.eigvals(B)
    lam = 1.0 / mu[np.abs(mu) > 0]
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(lam.imag)][:count]
    return -2 * np.pi * lam.real / lam.imag


def onset(rotor, near_rpm, count, width=0.05):
    """The zero crossing of the smallest log decrement within `width` (relative) of
    `near_rpm`: numpy's inverse state matrix (as `log_decs`, the matrices assembled once)
    and brentq to rounding."""
    M, C, G, K = matrices(rotor)
    n = K.shape[0]
    KM, KC, KG = (np.linalg.solve(K, X) for X in (M, C, G))

    def g(rpm):
        B = np.block([[-(KC + rpm * RPM * KG), -KM], [np.eye(n), np.zeros((n, n))]])
        mu = sl.eigvals(B)
        lam = 1.0 / mu[np.abs(mu) > 0]
        lam = lam[lam.imag > 0]
        lam = lam[np.argsort(lam.imag)][:count]
        return (-2 * np.pi * lam.real / lam.imag).min()

    return brentq(g, near_rpm * (1 - width), near_rpm * (1 + width), xtol=1e-13, rtol=1e-15)


def receptance(rotor, rpm, hz, i, o):
    """H[o, i] at one frequency by a dense numpy solve."""
    M, C, G, K = matrices(rotor, rpm)
    w = 2 * np.pi * hz
    D = K - w**2 * M + 1j * w * (C + rpm * RPM * G)
    e = np.zeros(K.shape[0], dtype=complex)
    e[i] = 1.0
    return np.linalg.solve(D, e)[o]


def dof(rotor, at, direction):
    i = int(np.argmin(np.abs(np.asarray(rotor.node_positions()) - at)))
    return 2 * i + (rotor.plane_size if direction == "y" else 0)


def fd(f, rotor, paths, rel=1e-6):
    """Central differences of f(rotor) with relative steps `rel` per path."""
    out = []
    for p in paths:
        v = float(rj.get_value(rotor, p))
        h = rel * abs(v)
        out.append((f(rj.replace_values(rotor, {p: v + h})) - f(rj.replace_values(rotor, {p: v - h}))) / (2 * h))
    return np.array(out)


def fd4(f, rotor, paths, step=1e-3):
    """d f / d p by the 4-point central difference in ln p (relative step `step`; truncation
    ~step^4 ~1e-12, roundoff ~1e-16 / step of f per unit ln p), per path."""
    out = []
    for p in paths:
        v = float(rj.get_value(rotor, p))
        at = lambda k, p=p, v=v: f(rj.replace_values(rotor, {p: v * np.exp(k * step)}))
        out.append((8 * (at(1) - at(-1)) - (at(2) - at(-2))) / (12 * step * v))
    return np.array(out)


def assert_derivatives(g, ref, rotor, paths, value, *, rtol=1e-6, floor=1e-4):
    """Per-entry agreement of derivatives d y / d p: |g - ref| <= rtol x max(|ref|, floor x
    |value| / |p|), i.e. relative, except entries whose relative sensitivity |d ln y / d ln p|
    is below `floor`, which are checked absolutely to rtol x floor x |value| per unit ln p."""
    g, ref = np.asarray(g, dtype=float), np.asarray(ref, dtype=float)
    p = np.abs([float(rj.get_value(rotor, q)) for q in paths])
    bound = rtol * np.maximum(np.abs(ref), floor * np.abs(value) / p)
    err = np.abs(g - ref)
    assert np.all(err <= bound), {q: (a, b, e / (b / rtol)) for q, a, b, e in zip(paths, g, ref, err)}
    return float(np.max(err / (bound / rtol)))


def ad(f, rotor, paths):
    """jax.grad of f with respect to the values at `paths` (solver structure kept)."""
    import jax
    import jax.numpy as jnp

    vals = jnp.asarray([float(rj.get_value(rotor, p)) for p in paths])
    g = jax.grad(lambda v: f(rj.replace_values(rotor, dict(zip(paths, v)), structure=rotor.structure)))
    return np.asarray(g(vals))
