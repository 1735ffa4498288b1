"""Derivatives of every differentiable result against central finite differences, on every path.

Quantities x paths: damped natural frequencies and damping ratios (`modes` at rest and at
7000 rpm), Campbell branches (3 speeds), critical speeds, on the full model and on reduced
bases (an int m and a pair (m, q)), for the isotropic, Hermitian (anisotropic, undamped) and
general (damped, cross-coupled with kxy != kyx and cxy != cyx) solver paths; unbalance response
amplitudes, phases, orbits and peaks, run-up peaks as measurements and identification losses.

Derivatives are taken in ln units (d y / d ln p) with `jax.jacfwd` and compared entry by entry
with a 4-point central difference, relative step `STEP` = 1e-3 (truncation ~1e-12, float64),
on the ACWW example coarsened to 8 elements (`ELEMENTS`: each path and basis as on 24, at a
fraction of the cost; one compiled program per case computes the values, `jax.jacfwd` and the
differences of the same call, vmapped over the stencil):

* reduced bases: the difference of the same reduced call, step `REDUCED_STEP` = 3e-3 (the
  reduced values carry ~3e-11 of rounding from the basis);
* the full model: the difference of an independent dense reference (scipy, the inverse
  state-space form as in tests/test_reduction.py, and the undamped critical-speed pencil):
  the full general first-order solver is only accurate to ~1e-10 of the value, which a
  difference with step 1e-3 would turn into 1e-7 of the value per unit ln p, while its
  derivative (first-order perturbation theory) has no such amplification;
* response, peaks and losses (dense solves): the difference of the same call (grid peaks:
  steps per value, `GRID_STEP`).

Tolerance: `RTOL` = 1e-6 of each entry, with an absolute floor of `FLOOR` x |value| per unit
ln p (FLOOR = 3e-2): entries whose relative sensitivity |d ln y / d ln p| is below 3 % are
checked to an absolute 3e-8 x |value| per unit ln p. They include those exactly zero by symmetry
(an x-mode's frequency against kxx at rest on the Hermitian path, the damping ratios of undamped
models, which are exactly 0 on both sides) and the tiny ones (a frequency against bearing
damping), whose difference is dominated by roundoff: the general path's eigensolvers leave
~1e-12 of |lambda| in a value (a difference with step 1e-3 makes that 1e-9 per unit ln p), and
a damping ratio, being relative to |lambda|, carries it absolutely, so its floor scale is 1.
Measured worst (printed with -s; per entry, in units of the tolerance's reference): isotropic,
all bases, 6.3e-8; Hermitian full 1.4e-8, reduced 2.3e-7; general full 1.4e-8, (10, 6) 2.3e-7,
12 6.4e-7 (a frequency against a damping, ~0, under the floor: the reduced call's rounding over
the step; 9.6e-7 with step 1e-3, and 1.2e-6 of truncation elsewhere with 3e-3); responses
1.1e-8; peaks 9.8e-8; identification residuals and loss 6.3e-8.
"""

from __future__ import annotations

import functools
import tomllib

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sl

import rotorjax as rj
import rotorjax.identify as rid
from rotorjax.assembly import assemble
from rotorjax.examples import EXAMPLES

STEP = 1e-3  # relative (ln units)
#: step of the reduced calls' difference: their values carry ~3e-11 of rounding from the basis
#: (a frequency's derivative in a damping, ~0, was off by 0.96 of its floor at step 1e-3, 0.64
#: at 2e-3; at 3e-3 truncation leaves 1.2e-6 in the 6th mode against Id at 7000 rpm)
REDUCED_STEP = 2e-3
RTOL = 1e-6
FLOOR = 3e-2
SPEEDS = (0.0, 7000.0)  # rpm of `modes`
CAMPBELL_RPM = (100.0, 3500.0, 7000.0)
COUNT = 6

#: the three solver paths on the ACWW example (`ELEMENTS` elements)
SUPPORTS = {
    "isotropic": {},
    "hermitian": {"bearing.lower.kyy": 0.7e8, "bearing.upper.kyy": 0.7e8},
    "general": {
        "bearing.lower.kyy": 0.7e8,
        "bearing.upper.kyy": 0.7e8,
        "bearing.lower.kxy": 1e7,
        "bearing.lower.kyx": -0.6e7,
        "bearing.lower.cxx": 2e3,
        "bearing.lower.cyy": 3e3,
        "bearing.lower.cxy": 5e2,
        "bearing.lower.cyx": -2e2,
        "bearing.upper.cxx": 1e3,
        "bearing.upper.cyy": 1e3,
    },
}
#: values differentiated, per path: groups of paths that take one value (an isotropic bearing
#: stays isotropic when kxx and kyy move together)
VALUES = {
    "isotropic": [("bearing.lower.kxx", "bearing.lower.kyy"), ("disk.separator.Id",), ("shaft.0.od",)],
    "hermitian": [("bearing.lower.kxx",), ("bearing.lower.kyy",), ("disk.separator.Id",), ("shaft.0.od",)],
    "general": [
        ("bearing.lower.kxx",),
        ("bearing.lower.kxy",),
        ("bearing.lower.cxx",),
        ("bearing.lower.cyx",),
        ("disk.separator.Id",),
        ("shaft.0.od",),
    ],
}
#: the bases compared, per path: "full", the first rung of `rotorjax.reduction.size_ladder` for
#: 6 modes (a pair (m, q)) and its int rung m (what reduction="auto" / "reduced" pick for
#: count = 6); on these every reported entry is a converged Ritz value (a basis too small for
#: an entry leaves first-order roundoff of the basis in it: ~4e-11 relative for the 5th critical
#: speed of (5, 3) on the Hermitian path, which a difference with step 1e-3 amplifies to 5e-6)
REDUCTIONS = {"isotropic": ("full", 6, (5, 3)), "hermitian": ("full", 12, (10, 6)), "general": ("full", 12, (10, 6))}
CASES = [(s, r) for s, rs in REDUCTIONS.items() for r in rs]


#: the ACWW example on 8 elements (the bearings and disks stay on nodes): every path as on 24,
#: at a fraction of the cost; and its dynamic matrix near a resonance is ~80x better
#: conditioned, which is what limits a difference of the response there (its rounding,
#: ~3e-10 of a peak on 24 elements, over the step is the difference's error)
ELEMENTS = 8


@functools.cache
def coarse_acww():
    d = tomllib.loads(EXAMPLES["acww1000"].read_text())
    d["shaft"][0]["elements"] = ELEMENTS
    return rj.rotor_from_dict(d)


@functools.cache
def model(support):
    r = rj.replace_values(coarse_acww(), SUPPORTS[support])
    assert r.structure == support
    return r


def base_values(support):
    return np.array([float(rj.get_value(model(support), g[0])) for g in VALUES[support]])


def with_values(support, t):
    """The model with value group j scaled by exp(t[j]) (t traced or concrete)."""
    x = base_values(support) * jnp.exp(t)
    vals = {p: x[j] for j, g in enumerate(VALUES[support]) for p in g}
    return rj.replace_values(model(support), vals, structure=support)


def stencil(t0, step=STEP):
    """The 4 P points of the central difference: t0 + k step_j e_j, k = 1, -1, 2, -2 (`step` a
    number or one per value)."""
    P = t0.shape[0]
    D = jnp.diag(jnp.broadcast_to(jnp.asarray(step, dtype=float), (P,)))
    return jnp.concatenate([t0[None, :] + k * D for k in (1, -1, 2, -2)])


def central(vals, P, step=STEP):
    """The 4-point central difference from the values at `stencil` points: (out, P)."""
    v = np.asarray(vals).reshape(4, P, -1)
    h = np.broadcast_to(np.asarray(step, dtype=float), (P,))[:, None]
    return ((8 * (v[0] - v[1]) - (v[2] - v[3])) / (12 * h)).T


def check(J, fd, value, label):
    """Per-entry agreement (see the module docstring); returns the worst error in units of
    the tolerance's reference."""
    J, fd, value = np.asarray(J), np.asarray(fd), np.asarray(value)
    assert J.shape == fd.shape == (*value.shape, J.shape[-1]), (J.shape, fd.shape, value.shape)
    assert np.all(np.isfinite(J)) and np.all(np.isfinite(fd)), label
    ref = np.maximum(np.abs(fd), FLOOR * np.abs(value)[:, None])
    err = np.where(J == fd, 0.0, np.abs(J - fd) / np.where(ref > 0, ref, 1.0))
    i, j = np.unravel_index(np.argmax(err), err.shape)
    print(f"{label}: worst {err.max():.1e} (entry {i}, value {j}: AD {J[i, j]:.9e}, FD {fd[i, j]:.9e})")
    return err.max(), (label, i, j, J[i, j], fd[i, j])


def check_all(J, fd, value, label):
    """`check` on every item of the dicts; asserts once all are printed."""
    worst = [check(J[k], fd[k], value[k], f"{label} {k}") for k in value]
    bad = [w for e, w in worst if e > RTOL]
    assert not bad, bad


# ============================================================================ eigen quantities
def eigen_outputs(rotor, reduction):
    """{name: array} of the differentiable eigen results of one call of each analysis."""
    out = {}
    for rpm in SPEEDS:
        m = rj.modes(rotor, rpm, count=COUNT, reduction=reduction)
        out[f"frequency_hz {rpm:g} rpm"] = m.frequency_hz
        out[f"damping_ratio {rpm:g} rpm"] = m.damping_ratio
    out["critical rpm"] = rj.critical_speeds(rotor, reduction=reduction).rpm[:COUNT]
    c = rj.campbell(rotor, jnp.asarray(CAMPBELL_RPM), count=COUNT, reduction=reduction)
    out["campbell frequency_hz"] = c.frequency_hz.ravel()
    out["campbell damping_ratio"] = c.damping_ratio.ravel()
    return out


@functools.cache
def derivatives(support, reduction):
    """(values, AD, FD of the same call or None) in one compiled program."""
    P = len(base_values(support))  # builds the model outside the trace
    f = lambda t: eigen_outputs(with_values(support, t), reduction)

    def run(t0):
        J = jax.jacfwd(f)(t0)
        if reduction == "full":
            return f(t0), J, None
        return f(t0), J, jax.vmap(f)(stencil(t0, REDUCED_STEP))

    v, J, vals = jax.jit(run)(jnp.zeros(P))
    fd = None if vals is None else {k: central(a, P, REDUCED_STEP) for k, a in vals.items()}
    return v, J, fd


def reference_modes(rotor, rpm):
    """(frequency Hz, damping ratio) of all modes, ascending in frequency, by scipy: the inverse
    state-space form mu = 1 / lambda (its largest eigenvalues are the lowest modes)."""
    s = assemble(rotor)
    M, C, G, K = (np.asarray(a) for a in (s.M, s.C, s.G, s.K))
    N = M.shape[0]
    A = np.block(
        [[np.zeros((N, N)), np.eye(N)], [-np.linalg.solve(K, M), -np.linalg.solve(K, C + rpm * np.pi / 30 * G)]]
    )
    lam = 1.0 / sl.eigvals(A)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(lam.imag)]
    zeta = -lam.real / np.abs(lam) if np.any(C) else np.zeros(lam.shape)  # undamped: exactly 0
    return lam.imag / (2 * np.pi), zeta


def reference_critical(rotor):
    """1X critical speeds (rpm, ascending) of the undamped, symmetric-stiffness model by scipy:
    K q = Omega^2 (M - i G) q (a Hermitian pencil; mu = 1 / Omega^2)."""
    s = assemble(rotor)
    M, G, K = (np.asarray(a) for a in (s.M, s.G, s.K))
    mu = sl.eigh(M - 1j * G, 0.5 * (K + K.T), eigvals_only=True)
    return np.sort(1.0 / np.sqrt(mu[mu > 0])) * 30 / np.pi


def reference_outputs(rotor, picks):
    """The reference values of `eigen_outputs` entries; `picks` maps each Campbell entry to the
    index of the reference mode at its speed (the branch is tracked; the reference sorted)."""
    out = {}
    for rpm in SPEEDS:
        f, z = reference_modes(rotor, rpm)
        out[f"frequency_hz {rpm:g} rpm"], out[f"damping_ratio {rpm:g} rpm"] = f[:COUNT], z[:COUNT]
    out["critical rpm"] = reference_critical(rotor)[:COUNT]
    per_speed = [reference_modes(rotor, rpm) for rpm in CAMPBELL_RPM]
    out["campbell frequency_hz"] = np.array([per_speed[s][0][k] for s, k in picks])
    out["campbell damping_ratio"] = np.array([per_speed[s][1][k] for s, k in picks])
    return out


@functools.cache
def reference_derivatives(support):
    """FD of the scipy reference at concrete models, and the reference values."""
    P = len(VALUES[support])
    v, _, _ = derivatives(support, "full")
    camp = np.asarray(v["campbell frequency_hz"]).reshape(len(CAMPBELL_RPM), COUNT)
    picks = []
    for s, rpm in enumerate(CAMPBELL_RPM):
        f, _ = reference_modes(model(support), rpm)
        picks += [(s, int(np.argmin(np.abs(f - x)))) for x in camp[s]]
    base = reference_outputs(model(support), picks)
    rows = [reference_outputs(with_values(support, t), picks) for t in np.asarray(stencil(jnp.zeros(P)))]
    fd = {k: central(np.stack([r[k] for r in rows]), P) for k in base}
    return base, fd


@pytest.mark.parametrize("support, reduction", CASES, ids=[f"{s}-{r}".replace(" ", "") for s, r in CASES])
def test_eigen_derivatives_match_finite_differences(support, reduction):
    """Frequencies, damping ratios, Campbell branches and critical speeds: AD of the call
    against central differences (reduced: of the same call; full: of the scipy reference,
    whose values the full model matches to 1e-8 here)."""
    v, J, fd = derivatives(support, reduction)
    if reduction == "full":
        ref, fd = reference_derivatives(support)
        for k in ref:
            np.testing.assert_allclose(v[k], ref[k], rtol=1e-8, atol=1e-10, err_msg=k)
    # a damping ratio is relative to |lambda|: its roundoff, and so its floor scale, is absolute
    scale = {k: (np.ones(np.shape(a)) if "damping_ratio" in k and support == "general" else a) for k, a in v.items()}
    check_all(J, fd, scale, f"{support} {reduction}")


# ============================================================================ response, peaks
RESPONSE_RPM = (300.0, 1100.0, 1500.0, 2500.0, 5000.0)  # off the criticals (515, 689, 1910 rpm)
UNBALANCE = ((1.2, 1e-3, 0.0), (0.0, 2e-4, 90.0))
#: 10 rpm steps, placed so that no peak is within 1.8 rpm of a midpoint between samples (where
#: the highest sample, and so the parabola, would change within the grid peaks' stencil)
RUNUP_RPM = np.linspace(296.5, 2996.5, 271)
#: steps of the grid peaks' difference in ln p. A grid peak's samples sit on a resonance
#: whose half-power width is ~4 rpm: a step that moves a peak by a sizeable part of that leaves
#: a truncation error (step 1e-4 in ln od moves the third peak 0.5 rpm: 7e-6 of error; it
#: scales as the 4th power of the move), a much smaller one the response's rounding over the
#: step (1e-4 for a damping: 1e-6). Steps that move no peak by more than 0.09 rpm:
GRID_STEP = {"shaft.0.od": 1e-5, "disk.separator.Id": 1e-4}
GRID_STEP_DEFAULT = 1e-3


def response_outputs(rotor):
    """{name: (array, scale of its floor)}: amplitudes, phase, orbit of the unbalance response."""
    r = rj.unbalance_response(rotor, [rj.Unbalance(*u) for u in UNBALANCE], jnp.asarray(RESPONSE_RPM))
    o = r.orbit(1.2)
    ph = r.phase_deg(1.2, "y")
    return {
        "amplitude x at 1.2 m": r.amplitude(1.2, "x"),
        "amplitude y at 0.45 m": r.amplitude(0.45, "y"),
        "velocity amplitude x at 0.75 m": r.amplitude(0.75, "x", kind="velocity"),
        "phase y at 1.2 m": ph,
        "orbit major at 1.2 m": o.major,
        "orbit minor at 1.2 m": o.minor,
    }


def same_call_derivatives(f, P, step=STEP, raw=False):
    """(values, AD, FD of the same call) of `f` (t -> dict of arrays) in one compiled program
    (with `raw`, also the values at the stencil points)."""

    def run(t0):
        return f(t0), jax.jacfwd(f)(t0), jax.vmap(f)(stencil(t0, step))

    v, J, vals = jax.jit(run)(jnp.zeros(P))
    fd = {k: central(a, P, step) for k, a in vals.items()}
    return (v, J, fd, vals) if raw else (v, J, fd)


@pytest.mark.parametrize("support", list(SUPPORTS))
def test_response_derivatives_match_finite_differences(support):
    """Unbalance response amplitudes (displacement, velocity), phase and orbit semi-axes on the
    three models (undamped ones away from resonance)."""
    P = len(base_values(support))
    v, J, fd = same_call_derivatives(lambda t: response_outputs(with_values(support, t)), P)
    v["phase y at 1.2 m"] = jnp.full(len(RESPONSE_RPM), 180.0)  # floor scale of a phase: 180 deg
    check_all(J, fd, v, f"{support} response")


def runup_peaks(rotor):
    r = rj.unbalance_response(rotor, [rj.Unbalance(*u) for u in UNBALANCE], jnp.asarray(RUNUP_RPM))
    pk = r.peaks(1.2, of="major", count=4)
    return pk


def test_peak_derivatives_match_finite_differences():
    """Peaks of the damped run-up curve (`UnbalanceResponse.peaks`, parabolic refinement on the
    grid) and run-up peaks as measurements (`rotorjax.identify.peak_speed`, Newton-refined):
    speed and amplitude of each, on the damped, cross-coupled model.

    A grid peak is the vertex of the parabola through the highest sample and its neighbours:
    piecewise smooth, with a jump where the highest sample changes. Its difference uses a
    step (`GRID_STEP`) and a grid (`RUNUP_RPM`) that keep the same samples over the stencil,
    which is asserted. Measured worst: grid peaks 7.8e-8, Newton-refined peaks 9.8e-8 (per
    entry, floor as in the module docstring; on 24 elements the response's rounding near a
    resonance, ~3e-10 of the peak, made the difference of the smallest entries 1e-5 off)."""
    support = "general"
    P = len(base_values(support))
    pk = runup_peaks(model(support))
    valid = np.asarray(pk.valid)
    assert valid.sum() >= 2, pk.listed()
    hz = [p[0] / 60.0 for p in pk.listed()][:3]
    ms = [
        rid.response_peak(h, 0.01, unbalance=UNBALANCE, probe=1.2, window_hz=(0.9 * h, 1.1 * h), name=f"peak {k}")
        for k, h in enumerate(hz)
    ]
    ms += [rid.peak_amplitude(m, 1e-4, 1e-6) for m in ms]
    lay = rid.layout(ms, model(support).n_dof)

    def grid(t):
        p = runup_peaks(with_values(support, t))
        return {
            "grid peak rpm": p.rpm[valid],
            "grid peak amplitude": p.amplitude[valid],
            "index": p.index[valid].astype(float),
        }

    def refined(t):
        pred, _ = rid.predict(with_values(support, t), lay, {})
        return {"peak_speed hz": pred[: len(hz)], "peak amplitude": pred[len(hz) :]}

    steps = np.array([GRID_STEP.get(g[0], GRID_STEP_DEFAULT) for g in VALUES[support]])
    v, J, fd, at = same_call_derivatives(grid, P, steps, raw=True)
    np.testing.assert_array_equal(np.asarray(at["index"]), np.broadcast_to(np.asarray(v["index"]), at["index"].shape))
    for d in (v, J, fd):
        d.pop("index")
    v2, J2, fd2 = same_call_derivatives(refined, P)
    # the grid peaks (RUNUP_RPM: 10 rpm steps), refined: within one grid step
    np.testing.assert_allclose(v2["peak_speed hz"], hz, rtol=0, atol=10.0 / 60.0)
    check_all({**J, **J2}, {**fd, **fd2}, {**v, **v2}, "general peaks")


# ============================================================================ identification
def test_loss_derivatives_match_finite_differences():
    """Residuals and loss of an identification problem (natural frequencies at rest and
    spinning, critical speeds, a run-up peak and its amplitude) in natural coordinates:
    `jax.jacfwd` of the residuals and `jax.grad` of the loss against central differences."""
    support = "general"
    rotor = model(support)
    pk = runup_peaks(rotor)
    h = pk.listed()[0][0] / 60.0
    peak = rid.response_peak(h, 0.01, unbalance=UNBALANCE, probe=1.2, window_hz=(0.9 * h, 1.1 * h), name="peak")
    meas = [
        rid.natural_frequency(9.0, 0.05, rpm=0.0, name="rest"),
        rid.natural_frequency(14.0, 0.05, rpm=1500.0, whirl="forward", name="spinning"),
        rid.critical_speed(11.0, 0.1, whirl="forward", name="critical"),
        peak,
        rid.peak_amplitude(peak, 1e-4, 1e-6),
    ]
    params = (
        rid.Parameter("bearing.lower.kxx", 1e6, 1e10, "log", 9e7),
        rid.Parameter("bearing.upper.kyy", 1e6, 1e10, "log", 8e7),
        rid.Parameter("bearing.lower.cxx", 1e2, 1e5, "log", 2.5e3),
        rid.Parameter("disk.separator.Id", 10.0, 30.0, "log", 21.0, prior_sigma=0.2),
    )
    param = rid.parameterise(params, rotor)
    prob = rid.make_problem(rotor, param, meas)
    pairing, _ = prob.pair_at(param.init())
    data = prob.data(pairing)
    z0 = jnp.asarray(param.natural_from_u(param.init()))
    P = z0.shape[0]

    def f(t):
        r = prob.residuals_z(z0 + t, data)
        return {"residuals": r, "loss": (r @ r)[None]}

    v, J, fd = same_call_derivatives(f, P)
    g = np.asarray(jax.jit(jax.grad(lambda t: f(t)["loss"][0]))(jnp.zeros(P)))
    np.testing.assert_allclose(g, np.asarray(J["loss"])[0], rtol=1e-10)
    # residuals are (predicted - measured) / sigma: the floor scale is the prediction's size
    # residuals (predicted - measured) / sigma: floor scale predicted / sigma (priors: 1)
    n_prior = len(v["residuals"]) - prob.n_data
    scale = {"residuals": np.r_[np.abs(prob.measured) / prob.sigma, np.ones(n_prior)], "loss": v["loss"]}
    check_all(J, fd, scale, "identification")
