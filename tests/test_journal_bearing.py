"""Fluid-film journal bearings from their geometry (`[[bearing]] type = "journal"`).

* the short bearing against Friswell et al. (2010) eq. 5.77-5.81, re-implemented here from the
  textbook's dimensionless expressions with the eccentricity from the quartic's roots (numpy),
  to 1e-10; and against a derivation of ours that shares nothing with either: the short-bearing
  pressure integrated by Gauss-Legendre quadrature over the film's positive half, the
  equilibrium from the force balance and K, C by jax.jacfwd of that force;
* ROSS 3.1.0's `CylindricalBearing` doctest numbers (its attitude angle formula is wrong);
* derivatives through the equilibrium against central differences (every geometry path);
* the bearing in every analysis, and the oil-whirl onset near twice the first critical speed;
* bad geometry: one line each;
* identification of clearance and viscosity from noise-free run-up curves.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_identify import model_toml

import rotorjax as rj
import rotorjax.identify as rid
from rotorjax import ModelError

PI = np.pi
PATHS = ("radial_clearance", "viscosity", "length", "diameter", "load")


# ---- the textbook, a second time (Friswell, Penny, Garvey & Lees 2010, section 5.5.2) -----
def friswell_eccentricity(Ss):
    """eps from the quartic in eps^2 (eq. 5.78):
    e^8 - 4 e^6 + (6 - Ss^2 (16 - pi^2)) e^4 - (4 + pi^2 Ss^2) e^2 + 1 = 0, the root in (0, 1)."""
    roots = np.roots([1.0, -4.0, 6.0 - Ss**2 * (16 - PI**2), -(4.0 + PI**2 * Ss**2), 1.0])
    real = roots[(np.abs(roots.imag) < 1e-12) & (roots.real > 0) & (roots.real < 1)].real
    assert real.size == 1
    return float(np.sqrt(real[0]))


def friswell_coefficients(e):
    """(a, b) dimensionless 2x2 in the textbook's frame (load along -v, spin u -> v), eq. 5.80-5.81."""
    h0 = 1.0 / (PI**2 * (1 - e**2) + 16 * e**2) ** 1.5
    r = np.sqrt(1 - e**2)
    a = h0 * np.array(
        [
            [4 * (PI**2 * (2 - e**2) + 16 * e**2), PI * (PI**2 * (1 - e**2) ** 2 - 16 * e**4) / (e * r)],
            [
                -PI * (PI**2 * (1 - e**2) * (1 + 2 * e**2) + 32 * e**2 * (1 + e**2)) / (e * r),
                4 * (PI**2 * (1 + 2 * e**2) + 32 * e**2 * (1 + e**2) / (1 - e**2)),
            ],
        ]
    )
    b = h0 * np.array(
        [
            [2 * PI * r * (PI**2 * (1 + 2 * e**2) - 16 * e**2) / e, -8 * (PI**2 * (1 + 2 * e**2) - 16 * e**2)],
            [-8 * (PI**2 * (1 + 2 * e**2) - 16 * e**2), 2 * PI * (PI**2 * (1 - e**2) ** 2 + 48 * e**2) / (e * r)],
        ]
    )
    return a, b


def rot(deg):
    t = np.radians(deg)
    return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])


GEOMETRY = dict(diameter=0.10, length=0.05, radial_clearance=80e-6, viscosity=0.035, load=1270.0)


def journal(**kw):
    g = {**GEOMETRY, **kw}
    direction = g.pop("load_direction", 0.0)
    return rj.model.JournalBearing(**g, node=0, load_direction=direction)


@pytest.mark.parametrize("rpm", [300.0, 1500.0, 3600.0, 12000.0])
@pytest.mark.parametrize("direction", [0.0, 270.0, 33.0])
def test_short_bearing_matches_the_textbook(rpm, direction):
    b = journal(load_direction=direction)
    om = rpm * PI / 30
    D, L, c, mu, W = (GEOMETRY[k] for k in ("diameter", "length", "radial_clearance", "viscosity", "load"))
    Ss = D * om * mu * L**3 / (8 * W * c**2)  # eq. 5.77
    e = friswell_eccentricity(Ss)
    a, bb = friswell_coefficients(e)
    R = rot(direction - 270.0)  # the textbook frame: load along -v
    K, C = R @ (W / c * a) @ R.T, R @ (W / (c * om) * bb) @ R.T
    eps, phi = (float(x) for x in b.equilibrium(rpm))
    assert eps == pytest.approx(e, rel=1e-12)
    assert phi == pytest.approx(np.arctan(PI * np.sqrt(1 - e**2) / (4 * e)), rel=1e-12)  # eq. 5.79
    np.testing.assert_allclose(np.asarray(b.K(rpm)), K, rtol=1e-10, atol=1e-10 * np.abs(K).max())
    np.testing.assert_allclose(np.asarray(b.C(rpm)), C, rtol=1e-10, atol=1e-10 * np.abs(C).max())


def short_film_force(q, v, omega, g, lo):
    """Film force on the journal (N) at centre q = (x, y) (m) and velocity v (m/s): the short
    bearing's pressure p = 3 mu (z^2 - L^2/4) (omega dh/dtheta + 2 dh/dt) / h^3 (Reynolds'
    equation without its circumferential flow), integrated over z in closed form and over the
    positive half theta in (lo, lo + pi) by 200-point Gauss-Legendre quadrature."""
    t, w = np.polynomial.legendre.leggauss(200)
    th = lo + 0.5 * PI * (t + 1)
    wt = 0.5 * PI * w
    cos, sin = jnp.cos(th), jnp.sin(th)
    h = g["radial_clearance"] - q[0] * cos - q[1] * sin
    G = 6 * g["viscosity"] * (omega * (q[0] * sin - q[1] * cos) + 2 * (-v[0] * cos - v[1] * sin))
    R, L = 0.5 * g["diameter"], g["length"]
    # F = -int p n R dtheta dz, int (z^2 - L^2/4) dz = -L^3/6
    return R * L**3 / 12 * jnp.stack([jnp.sum(wt * G / h**3 * cos), jnp.sum(wt * G / h**3 * sin)])


@pytest.mark.parametrize("rpm", [800.0, 4000.0])
def test_short_bearing_against_the_film_force_by_quadrature_and_jacfwd(rpm):
    """The journal sits where the film carries the load, and K, C are minus the derivatives of
    the film force (fixed positive half: the pressure is zero at both its ends, so moving them
    changes nothing to first order), in the frame and spin convention of rotorjax (load -y)."""
    b = journal(load_direction=270.0)
    om = rpm * PI / 30
    eps, phi = (float(x) for x in b.equilibrium(rpm))
    psi = np.radians(270.0) + phi  # the journal sits phi from the load toward the spin
    q0 = GEOMETRY["radial_clearance"] * eps * np.array([np.cos(psi), np.sin(psi)])
    lo = psi + PI  # p > 0 where dh/dtheta < 0
    F = short_film_force(jnp.asarray(q0), jnp.zeros(2), om, GEOMETRY, lo)
    np.testing.assert_allclose(np.asarray(F), [0.0, GEOMETRY["load"]], atol=1e-9 * GEOMETRY["load"])
    K = -jax.jacfwd(lambda q: short_film_force(q, jnp.zeros(2), om, GEOMETRY, lo))(jnp.asarray(q0))
    C = -jax.jacfwd(lambda v: short_film_force(jnp.asarray(q0), v, om, GEOMETRY, lo))(jnp.zeros(2))
    np.testing.assert_allclose(np.asarray(b.K(rpm)), np.asarray(K), rtol=1e-9, atol=1e-9 * float(jnp.abs(K).max()))
    np.testing.assert_allclose(np.asarray(b.C(rpm)), np.asarray(C), rtol=1e-9, atol=1e-9 * float(jnp.abs(C).max()))


# ROSS 3.1.0, ross/bearing_seal_element.py, CylindricalBearing's doctest (printed by ROSS, not
# computed here): n=0, speed 1500 rpm, weight=525 N, bearing_length=30 mm,
# journal_diameter=100 mm, radial_clearance=0.1 mm, oil_viscosity=0.1 Pa s ->
# K = [[12807959..., 16393593...], [-25060393..., 8815302...]] (N/m, truncated by the doctest's
# ellipsis). ROSS puts the textbook's (u, v) coefficients into x, y with the weight along -Y:
# rotorjax's load_direction = "-y".
ROSS_K_1500 = np.array([[12807959.0, 16393593.0], [-25060393.0, 8815302.0]])


def test_ross_cylindrical_bearing_doctest_and_its_attitude_angle():
    b = rj.model.JournalBearing(
        diameter=0.1, length=0.03, radial_clearance=1e-4, viscosity=0.1, load=525.0, node=0, load_direction=270.0
    )
    K = np.asarray(b.K(1500.0))
    np.testing.assert_allclose(K, ROSS_K_1500, rtol=1e-7, atol=1.0)
    # ROSS's attitude angle is np.arctan(np.pi * np.sqrt(1 - e**2) / 4 * e), which Python reads
    # as arctan(pi sqrt(1 - e^2) e / 4): not eq. 5.79's arctan(pi sqrt(1 - e^2) / (4 e)). The
    # force balance by quadrature (the test above) holds at ours; at ROSS's it does not.
    eps, phi = (float(x) for x in b.equilibrium(1500.0))
    ross_phi = np.arctan(np.pi * np.sqrt(1 - eps**2) / 4 * eps)
    g = dict(diameter=0.1, length=0.03, radial_clearance=1e-4, viscosity=0.1, load=525.0)
    om = 1500 * PI / 30

    def residual(angle):
        psi = 1.5 * PI + angle
        q = 1e-4 * eps * np.array([np.cos(psi), np.sin(psi)])
        return float(
            jnp.linalg.norm(short_film_force(jnp.asarray(q), jnp.zeros(2), om, g, psi + PI) - jnp.array([0.0, 525.0]))
        )

    assert residual(phi) < 1e-9 * 525.0
    assert residual(ross_phi) > 0.3 * 525.0
    assert abs(np.degrees(phi - ross_phi)) > 20.0


@pytest.mark.parametrize("path", PATHS)
def test_derivatives_through_the_equilibrium_match_central_differences(path):
    """d(coefficients at 2000 rpm)/d(geometry) by the implicit function theorem (custom_jvp)
    against central differences with a relative step of 1e-5."""
    b = journal(load_direction=270.0)

    def coeffs(x):
        bb = b.__class__(**{**{k: getattr(b, k) for k in PATHS}, path: x}, node=0, load_direction=270.0)
        return jnp.concatenate([bb.K(2000.0).ravel() / 1e8, bb.C(2000.0).ravel() / 1e5])

    x0 = GEOMETRY[path]
    d = np.asarray(jax.jacfwd(coeffs)(x0))
    g = np.asarray(jax.grad(lambda x: coeffs(x)[1])(x0))
    h = 1e-5 * x0
    fd = (np.asarray(coeffs(x0 + h)) - np.asarray(coeffs(x0 - h))) / (2 * h)
    np.testing.assert_allclose(d, fd, rtol=1e-6, atol=1e-7 * np.abs(fd).max())
    assert g == pytest.approx(d[1], rel=1e-12)


def test_coefficients_vectorised_over_speed_and_held_at_rest():
    b = journal()
    rpm = np.array([0.0, 30.0, 60.0, 1000.0, 5000.0])
    K = np.asarray(b.K(rpm))
    assert K.shape == (5, 2, 2) and np.all(np.isfinite(K)) and np.all(np.isfinite(np.asarray(b.C(rpm))))
    np.testing.assert_array_equal(K[0], K[2])  # below min_rpm (60): the coefficients at 60 rpm
    np.testing.assert_allclose(K[3], np.asarray(b.K(1000.0)), rtol=1e-14)


# ---- a Jeffcott-like rotor on two short journal bearings ----------------------------------
def jeffcott(**kw):
    b = dict(type="journal", diameter=0.05, length=0.02, radial_clearance=50e-6, viscosity=0.02)
    b.update(load=478.0, load_direction="-y")  # half the weight of 82 kg + 15.4 kg of shaft
    b.update(kw)
    return {
        "name": "jeffcott",
        "beam": "rayleigh",
        "material": {"steel": {"E": 2.1e11, "rho": 7850.0, "nu": 0.3}},
        "shaft": [{"length": 1.0, "od": 0.05, "id": 0.0, "material": "steel", "elements": 8}],
        "disk": [{"name": "d", "at": 0.5, "mass": 82.0, "Id": 0.5, "Ip": 1.0}],
        "bearing": [{"name": "a", "at": 0.0, **b}, {"name": "b", "at": 1.0, **b}],
    }


@pytest.fixture(scope="module")
def rotor():
    return rj.rotor_from_dict(jeffcott())


def test_model_file_value_paths_and_facts(rotor):
    assert type(rotor.bearings[0]).__name__ == "JournalBearing"
    assert rotor.structure == "general" and rotor.speed_dependent
    paths = [p for p in rj.value_paths(rotor) if p.startswith("bearing.a.")]
    assert paths == [f"bearing.a.{f}" for f in ("diameter", "length", "radial_clearance", "viscosity", "load")]
    r2 = rj.replace_values(rotor, {"bearing.a.viscosity": 0.03})
    assert float(rj.get_value(r2, "bearing.a.viscosity")) == 0.03
    with pytest.raises(ModelError, match=r"bearing 'a' \(journal\) has no field 'kxx'"):
        rj.get_value(rotor, "bearing.a.kxx")
    assert rj.model.field_of_path("bearing.a.radial_clearance").unit == "m"


def test_every_analysis_takes_it(rotor):
    """Campbell and response over a speed grid equal those of the rotor whose bearings are
    speed tables of the journal's coefficients at the grid's speeds (plain `Bearing`s, linear
    interpolation: exact at the knots), and modes and FRF at a speed those of the rotor with the
    coefficients frozen there (`at_speed`): the film is evaluated per speed, vectorised."""
    rpm = np.array([1200.0, 2000.0, 3000.0])
    tables = tuple(
        rj.Bearing(
            **{k: np.asarray(v) for k, v in b.coefficients(rpm).items()},
            node=b.node,
            name=b.name,
            rpm=tuple(rpm),
            interpolation="linear",
        )
        for b in rotor.bearings
    )
    tabulated = rotor.replace(bearings=tables)
    cb, cbt = rj.campbell(rotor, rpm, count=4), rj.campbell(tabulated, rpm, count=4)
    np.testing.assert_allclose(np.asarray(cb.frequency_hz), np.asarray(cbt.frequency_hz), rtol=1e-9)
    r_journal = rj.unbalance_response(rotor, [(0.5, 1e-4, 0.0)], rpm)
    r_table = rj.unbalance_response(tabulated, [(0.5, 1e-4, 0.0)], rpm)
    for d in "xy":
        np.testing.assert_allclose(
            np.asarray(r_journal.amplitude(0.5, d)), np.asarray(r_table.amplitude(0.5, d)), rtol=1e-9
        )
    frozen = rotor.at_speed(3000.0).replace(structure="general")
    m, mf = rj.modes(rotor, 3000.0, count=4), rj.modes(frozen, 3000.0, count=4)
    np.testing.assert_allclose(np.asarray(m.frequency_hz), np.asarray(mf.frequency_hz), rtol=1e-9)
    np.testing.assert_allclose(np.asarray(m.damping_ratio), np.asarray(mf.damping_ratio), rtol=1e-9, atol=1e-12)
    hz = np.array([10.0, 30.0])
    H = rj.frf(rotor, 3000.0, hz, inputs=[(0.5, "x")], outputs=[(0.5, "y")]).receptance
    Hf = rj.frf(frozen, 3000.0, hz, inputs=[(0.5, "x")], outputs=[(0.5, "y")])
    np.testing.assert_allclose(np.asarray(H), np.asarray(Hf.receptance), rtol=1e-9)


def test_oil_whirl_onset_near_twice_the_first_critical_speed(rotor):
    """The classic: a flexible rotor on plain journal bearings goes unstable in forward whirl at
    about half the running speed, so the onset lies near twice its first (forward) critical
    speed. Band [1.7, 2.3] x the critical: the whirl frequency ratio of a short bearing tends to
    0.5 at light load (the flexible shaft's first mode, whirling at ~the critical, is what the
    film drives), and a whirl ratio of the mode at the onset within [0.43, 0.55]."""
    cs = rj.critical_speeds(rotor, max_rpm=6000.0)
    first = min(r for r, w in cs.listed() if w == "forward")
    on = rj.stability_onset(rotor, np.linspace(600.0, 6000.0, 13), count=8)
    assert bool(on.found) and not bool(on.unstable_at_start)
    ratio = float(on.rpm) / first
    whirl_ratio = float(on.frequency_hz) * 60.0 / float(on.rpm)
    print(
        f"first forward critical {first:.1f} rpm, onset {float(on.rpm):.1f} rpm, "
        f"ratio {ratio:.3f}, whirl {whirl_ratio:.3f}"
    )
    assert 1.7 < ratio < 2.3
    assert 0.43 < whirl_ratio < 0.55 and int(on.whirl) == 1


def test_gradient_of_a_critical_speed_through_the_film(rotor):
    f = lambda c: rj.critical_speeds(rj.replace_values(rotor, {"bearing.a.radial_clearance": c}), max_rpm=6000.0).rpm[0]
    g = float(jax.grad(f)(50e-6))
    h = 50e-6 * 1e-5
    fd = (float(f(50e-6 + h)) - float(f(50e-6 - h))) / (2 * h)
    assert g == pytest.approx(fd, rel=1e-5)


# ---- bad geometry: one line each ------------------------------------------------------------
@pytest.mark.parametrize(
    "change, message",
    [
        ({"radial_clearance": 0.0}, r"bearing\[0\]\.radial_clearance: must be > 0"),
        ({"radial_clearance": -1e-5}, r"bearing\[0\]\.radial_clearance: must be > 0 .*got -1e-05"),
        ({"diameter": 0.0}, r"bearing\[0\]\.diameter: must be > 0"),
        ({"length": -0.02}, r"bearing\[0\]\.length: must be > 0"),
        ({"viscosity": 0.0}, r"bearing\[0\]\.viscosity: must be > 0"),
        ({"load": None}, r"bearing\[0\]\.load: missing required key"),
        ({"load": 1e9}, r"bearing\[0\]\.load: 1e\+09 N is more than the film carries .*eccentricity ratio"),
        ({"model": "long"}, r"bearing\[0\]\.model: must be one of short, finite"),
        ({"load_direction": "z"}, r"bearing\[0\]\.load_direction: must be one of x, -x, y, -y"),
        ({"type": "foil"}, r"bearing\[0\]\.type: must be one of journal, got 'foil'"),
        ({"kxx": 1e8}, r"bearing\[0\]: unknown key"),
        ({"min_rpm": 0.0}, r"bearing\[0\]\.min_rpm: must be > 0"),
        ({"grooves": "three"}, r"bearing\[0\]\.grooves: must be one of none, two-axial"),
        ({"cavitation": "jfo"}, r"bearing\[0\]\.cavitation: must be one of gumbel, swift-stieber"),
        ({"cavitation": "swift-stieber"}, r"bearing\[0\]: grooves, groove_arc and cavitation are options of model"),
        ({"model": "finite", "cavitation": "swift-stieber"}, r"bearing\[0\]\.cavitation: swift-stieber needs grooves"),
        (
            {"model": "finite", "grooves": "two-axial", "groove_arc": 25.0},
            r"bearing\[0\]\.groove_arc: half the arc must be a positive whole number of theta cells",
        ),
    ],
)
def test_bad_geometry_one_line(change, message):
    d = jeffcott()
    for k, v in change.items():
        if v is None:
            d["bearing"][0].pop(k)
        else:
            d["bearing"][0][k] = v
    with pytest.raises(ModelError, match=message) as e:
        rj.rotor_from_dict(d)
    assert "\n" not in str(e.value)


# ---- identification ---------------------------------------------------------------------------
def test_identify_recovers_clearance_and_viscosity_from_runup_curves(tmp_path):
    """A seeded truth (clearance 62 um, viscosity 0.027 Pa s) and noise-free x and y run-up
    curves at the disk; the fit starts from the design values (50 um, 0.02 Pa s) with the
    default settings and recovers both to 1e-4 relative."""
    truth = {"radial_clearance": 62e-6, "viscosity": 0.027}
    true_model = jeffcott(**truth)
    rotor = rj.rotor_from_dict(true_model)
    rpm = np.linspace(800.0, 2600.0, 19)
    r = rj.unbalance_response(rotor, [(0.5, 2e-4, 30.0)], rpm)
    for d in "xy":
        amp, ph = np.asarray(r.amplitude(0.5, d)), np.asarray(r.phase_deg(0.5, d))
        np.savetxt(
            tmp_path / f"{d}.csv",
            np.column_stack([rpm, amp, ph]),
            delimiter=",",
            header="rpm,amplitude,phase_deg",
            comments="",
            fmt="%.17g",
        )
    (tmp_path / "rotor.toml").write_text(model_toml(jeffcott()), encoding="utf-8")
    curve = 'kind = "response_curve"\nprobe = 0.5\n'
    (tmp_path / "s.toml").write_text(
        'model = "rotor.toml"\n[[unbalance]]\nname = "u"\nat = 0.5\nkg_m = 2e-4\nphase_deg = 30.0\n'
        f'[[measurement]]\nname = "x"\n{curve}file = "x.csv"\ndirection = "x"\n'
        f'[[measurement]]\nname = "y"\n{curve}file = "y.csv"\ndirection = "y"\n'
        '[[parameter]]\npath = "bearing.a.radial_clearance"\nlower = 2e-5\nupper = 2e-4\nscale = "log"\n'
        'link = ["bearing.b.radial_clearance"]\n'
        '[[parameter]]\npath = "bearing.a.viscosity"\nlower = 0.005\nupper = 0.1\nscale = "log"\n'
        'link = ["bearing.b.viscosity"]\n',
        encoding="utf-8",
    )
    res = rid.identify(rid.load_study(tmp_path / "s.toml"), quiet=True)
    found = dict(zip(res.problem.parameterisation.paths, res.values))
    err = {k: abs(found[f"bearing.a.{k}"] / v - 1) for k, v in truth.items()}
    print("relative recovery error", err)
    assert res.converged, res.message
    assert max(err.values()) < 1e-4, err


# ---- the finite (Reynolds) model ---------------------------------------------------------------
def short_dimensionless_force(state):
    """The finite model's dimensionless film force f = -3 int int pb (cos, sin) in the limit
    L/D -> 0, over (L/D)^2: (D/L)^2 hb^3 d2pb/dzeta2 = G(theta) = A sin(theta) + B cos(theta)
    (A = X - 2 Y', B = -Y - 2 X'), pb = (L/D)^2 G (zeta^2 - 1) / (2 hb^3), int (1 - zeta^2) / 2 =
    2/3, Gumbel: the film where G < 0, the half circle (pi - beta, 2 pi - beta), beta = atan2(B, A);
    400-point Gauss-Legendre quadrature (the pressure vanishes at both ends of the half circle, so
    its motion changes nothing to first order and jacfwd through the fixed ends is exact)."""
    X, Y, Xd, Yd = state
    A, B = X - 2 * Yd, -Y - 2 * Xd
    t, w = np.polynomial.legendre.leggauss(400)
    th = jax.lax.stop_gradient(PI - jnp.arctan2(B, A)) + 0.5 * PI * (t + 1)
    G = A * jnp.sin(th) + B * jnp.cos(th)
    h3 = (1 - X * jnp.cos(th) - Y * jnp.sin(th)) ** 3
    return PI * jnp.stack([jnp.sum(w * G / h3 * jnp.cos(th)), jnp.sum(w * G / h3 * jnp.sin(th))])


def test_finite_film_force_converges_at_second_order_in_theta():
    """The finite model's film force and its derivatives (the coefficients) at L/D = 1e-3, where
    the model error O((L/D)^2) is ~1e-6, against the short-bearing limit: each of the 2 x 4
    Jacobian entries converges at second order in the theta spacing (the cavitation boundary
    located within its cell, `positive_part_weights`; clipping the nodal pressures makes the
    derivatives first order and erratic). Measured: the worst entry's relative error 1.1e-2,
    2.7e-3, 7.2e-4 at 64, 128, 256 points (orders 1.96, 1.91)."""
    from rotorjax.model._reynolds import film_force

    ld, state = 1e-3, jnp.array([0.05, -0.13, 0.01, -0.02])
    exact = np.asarray(jax.jit(jax.jacfwd(short_dimensionless_force))(state))
    err = []
    for n in (64, 128, 256):
        J = np.asarray(jax.jit(jax.jacfwd(lambda s, n=n: film_force(s, ld, (n, 2))))(state)) / ld**2
        err.append(np.abs(J / exact - 1).max())
    order = np.log2(np.array(err[:-1]) / np.array(err[1:]))
    print("relative errors", err, "orders", order)
    assert np.all((order > 1.85) & (order < 2.15)), order
    assert err[-1] < 1e-3


def test_finite_model_tends_to_the_short_bearing_as_l_over_d_goes_to_zero():
    """L/D = 0.005 at eps = 0.14 on a 128 x 4 grid: eps, phi and each of the eight coefficients
    to 1e-3 relative (measured: eps 4e-4, phi 3e-5, the coefficients 3.5e-4 to 6.9e-4; the grid
    error is second order, 3.1e-4 at 192 points; the circumferential flow the short model drops
    is O((L/D)^2) = 2.5e-5)."""
    kw = dict(diameter=0.1, length=0.0005, radial_clearance=80e-6, viscosity=0.035, node=0)
    kw["load"] = 1.2358e-3  # N: eps = 0.14 at 3000 rpm
    s = rj.model.JournalBearing(**kw)
    f = rj.model.JournalBearing(**kw, model="finite", grid=(128, 4))
    rpm = np.array([3000.0])
    (es, ps), (ef, pf) = s.equilibrium(rpm), f.equilibrium(rpm)
    print("eps", float(es[0]))
    assert 0.13 < float(es[0]) < 0.15
    assert float(ef[0]) == pytest.approx(float(es[0]), rel=1e-3)
    assert float(pf[0]) == pytest.approx(float(ps[0]), rel=1e-3)
    cs, cf = s.coefficients(rpm), f.coefficients(rpm)
    rel = {k: abs(float(cf[k][0]) / float(cs[k][0]) - 1) for k in cs}
    print(rel)
    assert max(rel.values()) < 1e-3, rel


def test_finite_model_derivatives_through_custom_root_match_central_differences():
    """d(the eight coefficients at 2000 rpm)/d(clearance, viscosity, length, diameter, load) of
    the finite model (L/D = 0.5, 48 x 4 grid): forward mode through jax.lax.custom_root (the
    implicit function theorem at the equilibrium) and jax.jacfwd of the film force, against
    central differences with a relative step of 1e-5 (the film force is continuously
    differentiable in the state, `positive_part_weights`)."""
    g0 = np.array([GEOMETRY[k] for k in PATHS])

    def coeffs(x):
        b = rj.model.JournalBearing(**dict(zip(PATHS, x)), node=0, model="finite", grid=(48, 4))
        K, C = b.textbook_frame(2000.0)
        return jnp.concatenate([K.ravel() / 1e8, C.ravel() / 1e5])

    # one compiled function: the values and the five tangents (its values serve the differences)
    f = jax.jit(lambda x: jax.vmap(lambda v: jax.jvp(coeffs, (x,), (v,)))(jnp.diag(jnp.asarray(g0))))
    d = np.asarray(f(g0)[1]).T
    fd = np.empty_like(d)
    for i in range(len(PATHS)):
        h = np.zeros_like(g0)
        h[i] = 1e-5 * g0[i]
        fd[:, i] = (np.asarray(f(g0 + h)[0][0]) - np.asarray(f(g0 - h)[0][0])) / 2e-5
    print("largest difference / largest derivative", np.abs(d - fd).max() / np.abs(fd).max())
    np.testing.assert_allclose(d, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


# Lund, J. W., & Thomsen, K. K. (1978). A calculation method and data for the dynamic
# coefficients of oil-lubricated journal bearings. In Topics in Fluid Film Bearing and Rotor
# Bearing System Design and Optimization (pp. 1-28). ASME. Two-axial-groove bearing: 160-degree
# pads centred at the bottom and the top, 20-degree axial grooves at the horizontal split,
# isoviscous, Swift-Stieber (Reynolds) cavitation. Rows (S, eps, phi deg, Kxx, Kxy, Kyx, Kyy, Bxx,
# Bxy, Byy), S = mu N L D (R/c)^2 / W (N in rev/s), K = k c / W, B = c_ij c omega / W, in their
# frame: x along the (downward) load, y horizontal, spin from x toward y. The rows as ROSS 3.1.0
# copies them into its tests (ross/tests/test_fluid_film_literature.py, LT_TWO_AXIAL_GROOVE),
# the only copy of the tables available here; ROSS asserts them at eps +- 0.01, phi +- 0.5 deg and
# rtol = atol = 0.06 on the coefficients.
LUND_THOMSEN_TWO_AXIAL_GROOVE = {
    0.5: [
        (1.656, 0.244, 65.85, 1.69, 5.06, -2.20, 1.95, 9.93, 2.15, 4.80),
        (0.917, 0.372, 57.45, 2.12, 4.01, -1.30, 1.85, 7.70, 2.06, 3.23),
        (0.580, 0.477, 51.01, 2.67, 3.70, -0.78, 1.75, 6.96, 1.94, 2.40),
        (0.379, 0.570, 45.43, 3.33, 3.64, -0.43, 1.68, 6.76, 1.87, 1.89),
        (0.244, 0.655, 40.25, 4.21, 3.74, -0.13, 1.64, 6.87, 1.82, 1.54),
    ],
    1.0: [
        (0.991, 0.150, 70.58, 1.56, 7.29, -2.16, 1.52, 14.66, 1.58, 4.49),
        (0.635, 0.224, 63.54, 1.62, 5.33, -1.57, 1.56, 10.80, 1.70, 3.41),
        (0.235, 0.460, 49.27, 2.19, 3.57, -0.80, 1.55, 7.36, 1.89, 2.19),
        (0.159, 0.559, 44.33, 2.73, 3.36, -0.48, 1.48, 6.94, 1.78, 1.74),
        (0.108, 0.650, 39.72, 3.45, 3.34, -0.23, 1.44, 6.89, 1.72, 1.43),
    ],
}


def lund_thomsen_frame(b, rpm):
    """(eps, phi deg, Kxx, Kxy, Kyx, Kyy, Bxx, Bxy, Byy) of the bearing b (load along -y: the
    textbook frame u, v = x, y) in Lund & Thomsen's frame: their x = -v, y = u (x along the load,
    the spin from x toward y), so Kxx = a_vv, Kxy = -a_vu, Kyx = -a_uv, Kyy = a_uu."""
    eps, phi = (np.asarray(v) for v in b.equilibrium(rpm))
    K, C = (np.asarray(v) for v in b.textbook_frame(rpm))
    omega = rpm * PI / 30
    a = K * b.radial_clearance / b.load
    bb = C * (b.radial_clearance * omega / b.load)[:, None, None]
    return np.column_stack(
        [eps, np.degrees(phi), a[:, 1, 1], -a[:, 1, 0], -a[:, 0, 1], a[:, 0, 0], bb[:, 1, 1], -bb[:, 1, 0], bb[:, 0, 0]]
    )


def test_finite_swift_stieber_two_axial_groove_against_lund_thomsen():
    """The finite model with grooves = "two-axial" and cavitation = "swift-stieber" on a 288 x 8
    grid (1.25-degree cells) against the ten rows of Lund & Thomsen's L/D = 0.5 and 1 tables, at
    speeds that give their Sommerfeld numbers: eps within 0.0015 and phi within 0.12 degree of
    the printed values, and every coefficient within 6 % (ROSS's rtol, without its atol = 0.06).
    Measured: eps to 0.001, phi to 0.09 deg; Kxx, Kxy, Kyy, Bxx to 1.5 %, Bxy and Byy to 3 %, Kyx
    (the smallest) to 5.3 %, ours larger in magnitude in Kyx, Bxy and Byy in every row. Not the tables'
    printed precision: the coefficients, derivatives with the cavitated nodes fixed, converge at
    first order in the theta spacing (72 x 6: to 7 %, and 15 % of Kyx = -0.23)."""
    names = ("eps", "phi", "Kxx", "Kxy", "Kyx", "Kyy", "Bxx", "Bxy", "Byy")
    for ld, rows in LUND_THOMSEN_TWO_AXIAL_GROOVE.items():
        rows = np.array(rows)
        g = dict(diameter=0.1, length=0.1 * ld, radial_clearance=100e-6, viscosity=0.02, load=5000.0)
        b = rj.model.JournalBearing(
            **g,
            node=0,
            load_direction=270.0,
            model="finite",
            grid=(288, 8),
            grooves="two-axial",
            cavitation="swift-stieber",
        )
        # S = mu N L D (R / c)^2 / W: the speed (rpm) of each row's S
        rpm = 60 * rows[:, 0] * g["load"] / (g["viscosity"] * g["length"] * g["diameter"] * (0.05 / 100e-6) ** 2)
        mine = lund_thomsen_frame(b, rpm)
        for r, m in zip(rows, mine):
            print(f"L/D {ld} S {r[0]}", " ".join(f"{n} {x - y:+.3f}" for n, x, y in zip(names, m, r[1:])))
        np.testing.assert_allclose(mine[:, 0], rows[:, 1], atol=1.5e-3)
        np.testing.assert_allclose(mine[:, 1], rows[:, 2], atol=0.12)
        np.testing.assert_allclose(mine[:, 2:], rows[:, 3:], rtol=0.06)


def test_swift_stieber_film_force_derivative_with_the_cavitated_set_fixed():
    """The Swift-Stieber film's K and C are jax.jacfwd of the force with the cavitated nodes of
    the solution fixed: that is the derivative of the force (central differences over the
    state, relative step 1e-6, the set unchanged within it). Through the equilibrium
    (custom_root, the geometry paths) it agrees with central differences to 2e-10 (measured at
    eps = 0.65, L/D = 0.5, 72 x 6; the machinery is the Gumbel film's, tested above)."""
    from rotorjax.model._reynolds import film_force

    film = ("swift-stieber", 20.0)
    f = jax.jit(lambda s: film_force(s, 0.5, (72, 6), film))
    s0 = jnp.array([0.4, -0.5, 0.02, -0.03])
    J = np.asarray(jax.jit(jax.jacfwd(lambda s: film_force(s, 0.5, (72, 6), film)))(s0))
    fd = np.column_stack([(np.asarray(f(s0 + 1e-6 * e)) - np.asarray(f(s0 - 1e-6 * e))) / 2e-6 for e in np.eye(4)])
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-7 * np.abs(fd).max())
