"""Unbalance response: Jeffcott closed form, an independent dense solve and the equations of
motion in the time domain, run-up peaks at the 1X forward critical speeds, orbits, gradients,
jit/vmap, bad input, the CLI and the plots."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
from rotorjax.analyses._response import orbit_of
from rotorjax.cli import main

# ---------------------------------------------------------------------------------------
# Jeffcott rotor: a point mass on a massless Euler-Bernoulli shaft between damped isotropic
# bearings. The shaft's density is 1e-9 kg/m^3 (shaft mass 7e-13 kg against 10 kg: below
# 1e-13 relative), the disk has Id = Ip = 0, so the discrete model is exactly a mass on the
# complex receptance of the massless structure. Cubic (Hermite) elements are exact for
# static nodal loads, so with the disk at a node, load P at z = a on span L (b = L - a):
#   shaft bending:       a^2 b^2 / (3 E I L)
#   bearing 1 (z = 0):   reaction P b / L, displacement at a = (b/L)^2 P / (k1 + i W c1)
#   bearing 2 (z = L):   reaction P a / L, displacement at a = (a/L)^2 P / (k2 + i W c2)
#   H(W) = sum of the three per unit load;  (1/H - m W^2) X = kg_m W^2 e^{i phase},  Y = -i X.
E, D, L, A = 2.1e11, 0.03, 1.0, 0.4
MASS, K1, K2, C1, C2 = 10.0, 3e5, 5e5, 3000.0, 1500.0
KG_M, PHASE = 2e-4, 30.0
JEFF_RPM = np.linspace(0.0, 4000.0, 81)  # through the resonance near 1800 rpm


def jeffcott_dict():
    return {
        "name": "jeffcott",
        "material": {"s": {"E": E, "rho": 1e-9, "nu": 0.3}},
        "shaft": [{"length": L, "od": D, "material": "s", "elements": 5}],
        "disk": [{"name": "disk", "at": A, "mass": MASS, "Id": 0.0, "Ip": 0.0}],
        "bearing": [
            {"name": "b1", "at": 0.0, "kxx": K1, "kyy": K1, "cxx": C1, "cyy": C1},
            {"name": "b2", "at": L, "kxx": K2, "kyy": K2, "cxx": C2, "cyy": C2},
        ],
    }


def jeffcott_closed_form(rpm, c1=C1):
    w = np.asarray(rpm) * np.pi / 30.0
    b, I = L - A, np.pi * D**4 / 64.0
    z1, z2 = K1 + 1j * w * c1, K2 + 1j * w * C2
    H = A**2 * b**2 / (3 * E * I * L) + (b / L) ** 2 / z1 + (A / L) ** 2 / z2
    X = KG_M * w**2 * np.exp(1j * np.radians(PHASE)) / (1.0 / H - MASS * w**2)
    P = X / H  # load carried by the massless structure
    return X, (b / L) * P / z1  # disk, bearing 1


@pytest.fixture(scope="module")
def jeff():
    return rj.rotor_from_dict(jeffcott_dict())


@pytest.fixture(scope="module")
def jeff_response(jeff):
    return rj.unbalance_response(jeff, rj.Unbalance(A, KG_M, PHASE), JEFF_RPM)


def test_jeffcott_matches_closed_form(jeff_response):
    X, Xb = jeffcott_closed_form(JEFF_RPM)
    s = slice(1, None)  # at rest the response is exactly zero
    amp = np.abs(X[s])
    # the sweep really goes through a damped resonance
    assert 2.5 < amp.max() / amp[-1] and 1000 < JEFF_RPM[s][np.argmax(amp)] < 3000
    for d, ref in (("x", X), ("y", -1j * X)):
        got_a = np.asarray(jeff_response.amplitude(A, d))[s]
        got_p = np.asarray(jeff_response.phase_deg(A, d))[s]
        np.testing.assert_allclose(got_a, np.abs(ref[s]), rtol=1e-9, atol=0)
        dphi = np.angle(np.exp(1j * np.radians(got_p - np.degrees(np.angle(ref[s])))))
        assert np.max(np.abs(dphi)) < 1e-9  # radians: relative to a full turn, far below
    # the bearing node moves as the closed form says too
    ub, _ = jeff_response.displacement(0.0)
    np.testing.assert_allclose(np.asarray(ub)[s], Xb[s], rtol=1e-9)
    assert np.all(np.asarray(jeff_response.amplitude(A))[0] == 0.0)
    # phase lag: in phase at low speed, ~90 deg behind near resonance, towards 180 above
    lag = PHASE - np.asarray(jeff_response.phase_deg(A, "x"))
    assert 0 < lag[1] < 3.0 and 60 < lag[np.argmax(np.abs(X))] < 120 and lag[-1] > 120


def test_jeffcott_orbit_is_a_forward_circle(jeff_response):
    X, _ = jeffcott_closed_form(JEFF_RPM)
    o = jeff_response.orbit(A)
    s = slice(1, None)
    np.testing.assert_allclose(np.asarray(o.major)[s], np.abs(X[s]), rtol=1e-9)
    np.testing.assert_allclose(np.asarray(o.minor)[s], np.abs(X[s]), rtol=1e-9)
    np.testing.assert_allclose(np.asarray(o.backward)[s] / np.abs(X[s]), 0.0, atol=1e-12)
    assert np.all(np.asarray(o.whirl)[s] == 1) and int(o.whirl[0]) == 0
    # velocity = i Omega x displacement
    vx, _ = jeff_response.velocity(A)
    w = JEFF_RPM * np.pi / 30
    np.testing.assert_allclose(np.asarray(vx)[s], 1j * w[s] * X[s], rtol=1e-9)


def test_orbit_ellipse_geometry():
    # x = 3 cos t, y = 1 sin t turned by 30 deg: a forward ellipse with semi-axes 3 and 1
    t = np.radians(30.0)
    R = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    X = R[0, 0] * 3.0 + R[0, 1] * (-1j)  # column (3, -i) rotated
    Y = R[1, 0] * 3.0 + R[1, 1] * (-1j)
    o = orbit_of(jnp.array([X, np.conj(X)]), jnp.array([Y, np.conj(Y)]))
    np.testing.assert_allclose(o.major, [3.0, 3.0], rtol=1e-13)
    np.testing.assert_allclose(o.minor, [1.0, 1.0], rtol=1e-13)
    np.testing.assert_allclose(o.inclination_deg, [30.0, 30.0], rtol=1e-12)
    assert list(np.asarray(o.whirl)) == [1, -1]  # conj: the same ellipse run backwards
    # sampled points lie on it: max radius = major
    e = np.exp(1j * np.linspace(0, 2 * np.pi, 2001))
    r = np.abs(np.real(X * e) + 1j * np.real(Y * e))
    np.testing.assert_allclose([r.max(), r.min()], [3.0, 1.0], rtol=1e-6)
    planar = orbit_of(jnp.array([1.0 + 0j]), jnp.array([0.0 + 0j]))
    assert int(planar.whirl[0]) == 0 and float(planar.minor[0]) == 0.0


# ---------------------------------------------------------------------------------------
# general supports: an independent dense solve and the equations of motion in time
GENERAL = {"kxx": 1.2e8, "kyy": 0.7e8, "kxy": 2e7, "kyx": -1.5e7, "cxx": 800.0, "cyy": 400.0, "cxy": 50.0, "cyx": -30.0}
UNB = [rj.Unbalance(1.2, 1e-3, 40.0), rj.Unbalance(0.0, 3e-4, -120.0), rj.Unbalance(0.6, 2e-4)]
GEN_RPM = np.array([0.0, 300.0, 640.0, 700.0, 1500.0, 4000.0])


@pytest.fixture(scope="module")
def general_acww(acww):
    return rj.replace_values(acww, {f"bearing.upper.{f}": v for f, v in GENERAL.items()})


def test_dense_solve_and_time_domain(general_acww):
    rotor = general_acww
    assert rotor.structure == "general"
    r = rj.unbalance_response(rotor, UNB, GEN_RPM)
    s = rj.assemble(rotor)
    M, C, G, K = (np.asarray(x) for x in (s.M, s.C, s.G, s.K))
    z = np.asarray(rotor.node_positions())
    n1 = 2 * len(z)
    q = np.asarray(r.q)
    for j, rpm in enumerate(GEN_RPM):
        w = rpm * np.pi / 30

        # the physical force: each unbalance's centrifugal force along angle w t + phase
        def force(t, w=w):
            f = np.zeros(4 * len(z))
            for u in UNB:
                i = int(np.argmin(np.abs(z - u.at)))
                ang = w * t + np.radians(u.phase_deg)
                f[2 * i] += u.kg_m * w**2 * np.cos(ang)  # ux
                f[n1 + 2 * i] += u.kg_m * w**2 * np.sin(ang)  # uy
            return f

        # dense complex solve of the same equations, the force amplitude from its samples
        ts = np.linspace(0, 2 * np.pi, 8, endpoint=False)
        Fc = sum(force(t / w if w else 0.0) * np.exp(-1j * t) for t in ts) * 2 / len(ts)
        Dm = K - w**2 * M + 1j * w * (C + w * G)
        ref = np.linalg.solve(Dm, Fc)
        scale = np.max(np.abs(ref)) if w else 1.0
        # measured at most 4.3e-11 of the largest entry (at 640 rpm, cond(Dm) 2.3e7)
        assert np.max(np.abs(q[j] - ref)) <= 5e-10 * scale
        if w:
            # q(t) = Re(Q e^{i w t}) satisfies M q'' + (C + w G) q' + K q = F(t) at any t
            for t in (0.0, 0.37 / w, 2.1 / w):
                e = np.exp(1j * w * t)
                qt, vt, at = np.real(q[j] * e), np.real(1j * w * q[j] * e), np.real(-(w**2) * q[j] * e)
                res = M @ at + (C + w * G) @ vt + K @ qt - force(t)
                assert np.max(np.abs(res)) <= 2e-10 * np.max(np.abs(K @ qt))  # measured <= 1.9e-11
        else:
            assert np.all(q[j] == 0)


def test_response_is_linear_in_the_unbalances(general_acww):
    rpm = GEN_RPM[1:4]
    total = rj.unbalance_response(general_acww, UNB, rpm).q
    parts = sum(rj.unbalance_response(general_acww, u, rpm).q for u in UNB)
    np.testing.assert_allclose(total, parts, rtol=1e-10, atol=1e-10 * float(jnp.max(jnp.abs(total))))
    # a phase of 90 deg is the same unbalance a quarter turn ahead: Q times e^{i pi/2}
    a = rj.unbalance_response(general_acww, (1.2, 1e-3, 0.0), rpm).q
    b = rj.unbalance_response(general_acww, (1.2, 1e-3, 90.0), rpm).q
    np.testing.assert_allclose(b, 1j * a, rtol=1e-10, atol=1e-10 * float(jnp.max(jnp.abs(a))))


# ---------------------------------------------------------------------------------------
# ACWW run-up: peaks at the 1X forward critical speeds
RUNUP_RPM = np.linspace(0.0, 12000.0, 241)  # 50 rpm step


@pytest.fixture(scope="module")
def damped_acww(acww):
    return rj.replace_values(acww, {f"bearing.{b}.{f}": 500.0 for b in ("upper", "lower") for f in ("cxx", "cyy")})


@pytest.fixture(scope="module")
def runup(damped_acww):
    return rj.unbalance_response(damped_acww, [(1.2, 1e-3), (0.0, 2e-4, 90.0)], RUNUP_RPM)


def test_runup_peaks_at_forward_critical_speeds(acww, runup):
    crit = rj.critical_speeds(acww, max_rpm=RUNUP_RPM[-1]).listed()
    forward = [r for r, w in crit if w == "forward"]
    assert len(forward) == 2 and len(crit) == 5  # 689 and 10893 rpm; 3 backward ones
    step = RUNUP_RPM[1] - RUNUP_RPM[0]
    for at in (1.2, 0.0, 0.9):
        peaks = runup.peaks(at).listed()
        # isotropic supports: a forward rotating force excites only the forward modes
        assert len(peaks) == 2, (at, peaks)
        for (pr, _), fr in zip(peaks, forward):
            assert abs(pr - fr) < step, (at, pr, fr)
        # the x and y run-up curves have the same peaks
        for d in ("x", "y"):
            np.testing.assert_allclose([p for p, _ in runup.peaks(at, of=d).listed()], [p for p, _ in peaks], rtol=1e-9)
    o = runup.orbit(1.2)
    assert np.all(np.asarray(o.whirl)[1:] == 1)


def test_anisotropic_supports_excite_backward_whirl(damped_acww):
    soft_y = rj.replace_values(damped_acww, {"bearing.upper.kyy": 3e7, "bearing.lower.kyy": 3e7})
    crit = rj.critical_speeds(soft_y, max_rpm=900.0).listed()
    assert [w for _, w in crit] == ["backward", "forward"]  # about 470.5 and 638.7 rpm
    rpm = np.linspace(300.0, 900.0, 121)  # 5 rpm step
    r = rj.unbalance_response(soft_y, (1.2, 1e-3), rpm)
    # anisotropic supports: the unbalance excites the backward critical speed too
    peaks = r.peaks(1.2).listed()
    assert len(peaks) == 2 and all(abs(p - c) < 5.0 for (p, _), (c, _) in zip(peaks, crit))
    wh = np.asarray(r.orbit(1.2).whirl)
    near = int(np.argmin(np.abs(rpm - crit[0][0])))
    assert wh[near] == -1  # at the backward critical speed the orbit whirls backward
    assert np.all(wh[rpm < 420] == 1) and np.all(wh[rpm > 530] == 1)


def test_peak_finder():
    x = np.linspace(0.0, 10.0, 41)
    y = -((x - 3.1234) ** 2) + 5.0  # a parabola: the refinement is exact
    p = rj.find_peaks(x, y)
    assert p.listed()[0] == pytest.approx((3.1234, 5.0), rel=1e-12)
    assert int(np.sum(np.asarray(p.valid))) == 1 and p.rpm.shape == (20,)
    xn = np.array([0.0, 1.0, 1.7, 3.0, 3.5, 5.0])  # non-uniform grid
    p = rj.find_peaks(xn, -((xn - 2.2) ** 2))
    assert p.listed()[0][0] == pytest.approx(2.2, rel=1e-12)
    two = np.exp(-((x - 2) ** 2)) + 0.5 * np.exp(-((x - 7) ** 2))
    got = rj.find_peaks(x, two).listed()
    assert [round(r, 1) for r, _ in got] == [2.0, 7.0]
    assert rj.find_peaks(x, two, min_relative=0.6).listed()[0][0] == pytest.approx(2.0, abs=0.02)
    assert rj.find_peaks(x, x).listed() == []  # monotonic: no peak
    # differentiable and jit-able: d(peak)/d(centre) = 1 for a parabola
    g = jax.grad(lambda c: rj.find_peaks(x, -((x - c) ** 2)).rpm[0])(3.1234)
    assert float(g) == pytest.approx(1.0, rel=1e-12)
    jp = jax.jit(lambda y: rj.find_peaks(x, y, count=3).rpm)(y)
    assert float(jp[0]) == pytest.approx(3.1234, rel=1e-12) and np.isinf(jp[1])


# ---------------------------------------------------------------------------------------
# differentiability, jit and vmap
def _fd(f, x0, rel):
    """Fourth-order central difference (truncation ~ h^4, far below the 1e-6 asserted)."""
    h = rel * x0
    return (8 * (f(x0 + h) - f(x0 - h)) - (f(x0 + 2 * h) - f(x0 - 2 * h))) / (12 * h)


def _check_gradient(f, x0: dict, tol=1e-6, rel=1e-4):
    """jax.jacfwd of f (dict of model values -> vector) against finite differences per value."""
    jac = jax.jacfwd(f)({k: jnp.asarray(v, dtype=float) for k, v in x0.items()})
    worst = 0.0
    for k, v in x0.items():
        fd = np.asarray(_fd(lambda x, k=k: np.asarray(f({**x0, k: x})), v, rel))
        g = np.asarray(jac[k])
        nz = np.abs(fd) > 0
        err = np.where(nz, np.abs(g - fd) / np.where(nz, np.abs(fd), 1.0), np.abs(g))  # exact zeros stay zero
        assert np.all(err <= tol), (k, g, fd)
        worst = max(worst, float(err.max()))
    print(f"gradient check {', '.join(x0)}: worst relative error {worst:.1e}")
    return worst


def test_gradients_match_finite_differences(jeff, damped_acww):
    rpm = np.array([1700.0])  # near the Jeffcott resonance

    def jeff_out(values):
        r = rj.unbalance_response(rj.replace_values(jeff, values), (A, KG_M, PHASE), rpm)
        return jnp.stack([r.amplitude(A)[0], r.phase_deg(A, "x")[0]])

    # (x and y decouple here: x depends on kxx and cxx only)
    worst = _check_gradient(jeff_out, {"bearing.b1.cxx": C1, "bearing.b2.kxx": K2, "material.s.E": E, "shaft.0.od": D})

    # ACWW within the resonance of its first forward critical speed (689.31 rpm), bearings
    # damped 1e5 N s/m, one slightly anisotropic (an elliptic orbit): amplitude, phase and
    # orbit size against bearing damping and stiffness
    heavy = {f"bearing.{b}.{f}": 1e5 for b in ("upper", "lower") for f in ("cxx", "cyy")}
    heavy = rj.replace_values(damped_acww, heavy | {"bearing.upper.kyy": 0.8e8})

    def acww_out(values):
        r = rj.unbalance_response(rj.replace_values(heavy, values), (1.2, 1e-3), np.array([689.0]))
        o = r.orbit(1.2)
        return jnp.stack([r.amplitude(1.2, "x")[0], r.phase_deg(1.2, "x")[0], o.major[0], o.minor[0]])

    worst = max(worst, _check_gradient(acww_out, {"bearing.lower.cxx": 1e5, "bearing.upper.kyy": 0.8e8}, rel=3e-3))

    # with 500 N s/m (damping ratio 2e-5) the amplitude 0.3 rpm below the critical speed is
    # too ill-conditioned for finite differences (cond ~ 3e9): check against the adjoint
    # derivative of a numpy solve instead, d|X|/dc = Re(conj(X) dX) / |X|, dQ = -D^-1 dD Q
    f = lambda c: rj.unbalance_response(
        rj.replace_values(damped_acww, {"bearing.lower.cxx": c}), (1.2, 1e-3), [689.0]
    ).amplitude(1.2)[0]
    g = float(jax.grad(f)(500.0))
    s = rj.assemble(damped_acww)
    M, C, G, K = (np.asarray(x) for x in (s.M, s.C, s.G, s.K))
    w, i, j = 689.0 * np.pi / 30, 24, 2 * damped_acww.bearings[1].node
    U = np.zeros(100, complex)
    U[2 * i], U[50 + 2 * i] = 1e-3, -1e-3j
    Dm = K - w**2 * M + 1j * w * (C + w * G)
    q = np.linalg.solve(Dm, w**2 * U)
    dq = -np.linalg.solve(Dm, 1j * w * q[j] * np.eye(100)[j])
    ref = np.real(np.conj(q[2 * i]) * dq[2 * i]) / abs(q[2 * i])
    assert abs(g - ref) <= 1e-6 * abs(ref)
    worst = max(worst, abs(g - ref) / abs(ref))

    # the refined speed of the first run-up peak against bearing stiffness: of the x amplitude
    # against kxx alone, of the orbit's major semi-axis against kxx = kyy (at a circular
    # orbit the major axis has a kink for perturbations that make it elliptic)
    def peak_out(values):
        k = values["k"]
        r = rj.unbalance_response(
            rj.replace_values(damped_acww, {"bearing.upper.kxx": k, "bearing.upper.kyy": k}),
            (1.2, 1e-3),
            RUNUP_RPM[11:18],
        )
        rx = rj.unbalance_response(
            rj.replace_values(damped_acww, {"bearing.upper.kxx": values["kxx"]}), (1.2, 1e-3), RUNUP_RPM[11:18]
        )
        return jnp.stack([r.peaks(1.2, count=2).rpm[0], rx.peaks(1.2, of="x", count=2).rpm[0]])

    worst = max(worst, _check_gradient(peak_out, {"k": 1e8, "kxx": 1e8}, rel=1e-3))
    print(f"worst gradient relative error against finite differences: {worst:.2e}")


def test_jit_and_vmap(jeff, jeff_response):
    rpm = JEFF_RPM[::10]
    f = jax.jit(lambda rotor, kg_m: rj.unbalance_response(rotor, (A, kg_m, PHASE), rpm).orbit(A).major)
    np.testing.assert_allclose(f(jeff, KG_M), jeff_response.orbit(A).major[::10], rtol=1e-12)

    cs = jnp.array([1000.0, 3000.0, 6000.0])
    amp = lambda c: rj.unbalance_response(
        rj.replace_values(jeff, {"bearing.b1.cxx": c, "bearing.b1.cyy": c}), (A, KG_M, PHASE), rpm
    ).amplitude(A)
    batched = np.asarray(jax.vmap(amp)(cs))
    for i, c in enumerate(cs):
        np.testing.assert_allclose(batched[i, 1:], np.abs(jeffcott_closed_form(rpm, c1=float(c))[0][1:]), rtol=1e-9)


# ---------------------------------------------------------------------------------------
# bad input
@pytest.mark.parametrize(
    "unb, match",
    [
        ((0.41, 1e-3), r"unbalance\[0\]\.at: 0\.41 m is not on a node; nearest nodes are 2 at 0\.4 m and 3 at 0\.6 m"),
        ((1.5, 1e-3), r"unbalance\[0\]\.at: 1\.5 m is off the shaft"),
        ((0.4, -1e-3), r"unbalance\[0\]\.kg_m: must be a finite number > 0"),
        ((0.4, 0.0), r"unbalance\[0\]\.kg_m"),
        ((0.4, 1e-3, float("nan")), r"unbalance\[0\]\.phase_deg: must be a finite"),
        ([], r"unbalance: at least one"),
        ([(0.4,)], r"unbalance\[0\]: expected"),
    ],
)
def test_bad_unbalance(jeff, unb, match):
    with pytest.raises(rj.RotorjaxError, match=match):
        rj.unbalance_response(jeff, unb, [100.0])


def test_bad_probe_and_options(jeff, jeff_response):
    with pytest.raises(rj.RotorjaxError, match=r"at: 0\.5 m is not on a node"):
        jeff_response.amplitude(0.5)
    with pytest.raises(rj.RotorjaxError, match="direction: must be one of x, y, got 'z'"):
        jeff_response.amplitude(A, "z")
    with pytest.raises(rj.RotorjaxError, match="kind: must be one of"):
        jeff_response.orbit(A, kind="jerk")
    with pytest.raises(rj.RotorjaxError, match="rpm: speeds must be finite"):
        rj.unbalance_response(jeff, (A, KG_M), [100.0, float("inf")])
    with pytest.raises(rj.RotorjaxError, match="rpm: the speed grid must be strictly increasing"):
        rj.find_peaks([0.0, 2.0, 1.0], [0.0, 1.0, 0.0])


# ---------------------------------------------------------------------------------------
# CLI and plots
def test_cli_response_json(capsys, acww):
    rc = main(
        [
            "response",
            "acww1000",
            "--unbalance",
            "1.2:1e-3",
            "--unbalance",
            "0:2e-4:90",
            "--rpm",
            "0:12000:241",
            "--probe",
            "1.2",
            "--json",
        ]
    )
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert data["rpm"] == pytest.approx(list(RUNUP_RPM)) and data["probe"] == 1.2 and data["probe_node"] == 24
    for key in ("amplitude_m", "phase_deg", "velocity_m_s"):
        assert set(data[key]) == {"x", "y"} and len(data[key]["x"]) == len(RUNUP_RPM)
    assert len(data["orbit"]["major_m"]) == len(RUNUP_RPM) and data["orbit"]["whirl"][1] == "forward"
    # undamped ACWW: the peaks sit at the forward critical speeds (within the 50 rpm step)
    forward = [r for r, w in rj.critical_speeds(acww, max_rpm=12000.0).listed() if w == "forward"]
    got = [p["rpm"] for p in data["peaks"]]
    assert len(got) == 2 and np.all(np.abs(np.array(got) - forward) < 50.0)
    np.testing.assert_allclose(data["amplitude_m"]["x"], data["orbit"]["major_m"], rtol=1e-9)


def test_cli_response_table_and_plot(capsys, tmp_path):
    png = tmp_path / "r.png"
    rc = main(
        [
            "response",
            "acww1000",
            "--unbalance",
            "1.2:1e-3:45",
            "--rpm",
            "0:2000:81",
            "--probe",
            "0.9",
            "--plot",
            str(png),
        ]
    )
    assert rc == 0 and png.stat().st_size > 20000
    text = capsys.readouterr().out
    line = next(t for t in text.splitlines() if t.startswith("peaks of the orbit major semi-axis: "))
    first = float(line.split(": ")[1].split(" rpm")[0])
    assert abs(first - 689.31) < 25.0  # the first forward critical speed, within the step
    rc = main(
        ["response", "acww1000", "--unbalance", "1.2:1e-3", "--rpm", "0:2000:5", "--probe", "0.9", "--plot", str(png)]
    )
    assert rc == 2 and "--force" in capsys.readouterr().err


@pytest.mark.parametrize(
    "args, match",
    [
        (["--unbalance", "1.21:1e-3"], "--unbalance 1.21:0.001:0: 1.21 m is off the shaft"),
        (
            ["--unbalance", "1.19:1e-3"],
            "--unbalance 1.19:0.001:0: 1.19 m is not on a node; nearest nodes are 23 at 1.15 m and 24 at 1.2 m",
        ),
        (["--unbalance", "1.2:-1e-3"], "KG_M (mass x eccentricity) must be > 0"),
        (["--unbalance", "1.2"], "expected AT:KG_M[:DEG]"),
        (["--unbalance", "1.2:abc"], "expected AT:KG_M[:DEG]"),
        (["--unbalance", "1.2:1e-3:nan"], "must be finite"),
        (["--unbalance", "1.2:1e-3", "--probe", "0.33"], "--probe: 0.33 m is not on a node"),
        (["--unbalance", "1.2:1e-3", "--rpm", "10:5:3"], "argument --rpm: expected 0 <= START < STOP"),
    ],
)
def test_cli_response_bad_input(capsys, args, match):
    base = {"--rpm": "0:1000:3", "--probe": "1.2"}
    for k in list(base):
        if k in args:
            del base[k]
    argv = ["response", "acww1000"] + args + [x for kv in base.items() for x in kv]
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse errors exit 2 with one line
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2 and match in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_mode_shape_plot(acww, tmp_path):
    from rotorjax.plots import _orbit_shape, plot_mode_shapes

    m = rj.modes(acww, 1800.0)
    png = tmp_path / "m.png"
    fig = plot_mode_shapes(acww, m, png, max_modes=4)
    assert len(fig.axes) == 3 * 4 and png.stat().st_size > 50000
    # the drawn orbits whirl as the eigen-solver classified the modes (two implementations)
    for i in range(6):
        X, Y = _orbit_shape(acww, m.shape[i])
        k = int(np.argmax(np.abs(X) ** 2 + np.abs(Y) ** 2))
        assert int(orbit_of(jnp.asarray(X[k]), jnp.asarray(Y[k])).whirl) == int(m.whirl[i])
        assert float(jnp.max(orbit_of(jnp.asarray(X), jnp.asarray(Y)).major)) == pytest.approx(1.0, rel=1e-12)


def test_cli_modes_plot_and_orbit_plot(runup, tmp_path, capsys):
    png = tmp_path / "modes.png"
    assert main(["modes", "acww1000", "--rpm", "1800", "--plot", str(png)]) == 0
    assert png.stat().st_size > 50000
    from rotorjax.plots import plot_orbit

    fig = plot_orbit(runup, 1.2, [300.0, 700.0, 1500.0])
    x, y = (np.asarray(a) for a in runup.orbit_points(1.2, 145))
    k = int(np.argmin(np.abs(RUNUP_RPM - 700.0)))
    line = fig.axes[0].lines[2]  # third artist: the 700 rpm orbit (after 300 rpm orbit + dot)
    np.testing.assert_allclose(line.get_xdata(), x[k] * 1e6, rtol=1e-12)
    np.testing.assert_allclose(line.get_ydata(), y[k] * 1e6, rtol=1e-12)
