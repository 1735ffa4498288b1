"""Machine features: speed-dependent bearing tables, bearing housings, tapered sections, the
support-element seam and its field table; parity with ROSS 3.1.0 (tests/data/ross_machines.json,
made by benchmarks/ross/make_machines_reference.py in ROSS's own environment)."""

from __future__ import annotations

import copy
import dataclasses
import json
import warnings
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator, interp1d

import rotorjax as rj
from rotorjax.assembly import assemble, plane_matrices
from rotorjax.elements import beam_element
from rotorjax.model import interpolate

DATA = json.loads((Path(__file__).parent / "data" / "ross_machines.json").read_text())
CASES = DATA["cases"]
#: agreement reached with ROSS's lateral matrices: 1.1e-10 relative (frequency), 1e-10 (damping ratio)
FREQ_RTOL = 1e-9
ZETA_ATOL = 1e-9


def model(name):
    return rj.rotor_from_dict(copy.deepcopy(CASES[name]["model"]))


# ---------------------------------------------------------------------------------------
# parity with ROSS
@pytest.mark.parametrize("name", list(CASES))
def test_modes_match_ross(name):
    rotor = model(name)
    for entry in CASES[name]["modal"]:
        ref = entry["modes"]
        n = len(ref["wd_hz"])
        m = rj.modes(rotor, entry["speed_rpm"], count=n)
        np.testing.assert_allclose(m.frequency_hz, ref["wd_hz"], rtol=FREQ_RTOL, atol=0)
        np.testing.assert_allclose(m.damping_ratio, ref["damping_ratio"], rtol=0, atol=ZETA_ATOL)


@pytest.mark.parametrize("name", ["table_isotropic_damped", "housing"])
def test_campbell_with_tables_matches_ross(name):
    """The reduced sweep (per-speed matrices, attachment modes at the tabulated bearings) against
    ROSS at the reference speeds: every lowest frequency there within the estimate's tolerance."""
    rotor = model(name)
    entries = CASES[name]["modal"]
    rpm = np.array([e["speed_rpm"] for e in entries])
    c = rj.campbell(rotor, rpm, count=6)
    assert c.method.startswith("reduced") and float(c.error_estimate) < 1e-6
    for i, e in enumerate(entries):
        got = np.sort(np.asarray(c.frequency_hz[i]))
        ref = np.asarray(e["modes"]["wd_hz"][:6])
        np.testing.assert_allclose(got[:4], ref[:4], rtol=1e-7)


# ---------------------------------------------------------------------------------------
# interpolation
def test_pchip_equals_scipy_and_holds_end_values():
    rng = np.random.default_rng(3)
    for trial in range(6):
        x = np.cumsum(rng.uniform(50, 800, size=5 + trial))
        y = rng.normal(3e7, 1e7, size=x.size)
        if trial == 2:
            y[2] = y[1]  # a flat secant: zero slope there
        at = np.linspace(x[0], x[-1], 401)
        np.testing.assert_allclose(interpolate(x, y, at), PchipInterpolator(x, y)(at), rtol=1e-13, atol=0)
        np.testing.assert_allclose(interpolate(x, y, at, "linear"), np.interp(at, x, y), rtol=1e-14)
        out = np.array([x[0] - 100.0, x[-1] + 500.0])
        np.testing.assert_array_equal(np.asarray(interpolate(x, y, out)), [y[0], y[-1]])


def test_linear_extrapolation_equals_scipy_end_slopes():
    """extrapolation = "linear": outside the table the interpolant continues with its end slope,
    scipy's PchipInterpolator derivative at the ends (ROSS 3.x's `_AxisInterpolator`) and the end
    secant for "linear" (interp1d's fill_value="extrapolate"); inside, unchanged."""
    rng = np.random.default_rng(5)
    for trial in range(6):
        x = np.cumsum(rng.uniform(50, 800, size=3 + trial))
        y = rng.normal(3e7, 1e7, size=x.size)
        p = PchipInterpolator(x, y)
        dp = p.derivative()
        at = np.concatenate([np.linspace(x[0] - 900.0, x[0], 7), np.linspace(x[0], x[-1], 50), x[-1] + [1.0, 800.0]])
        above = np.where(at > x[-1], y[-1] + dp(x[-1]) * (at - x[-1]), p(at))
        ref = np.where(at < x[0], y[0] + dp(x[0]) * (at - x[0]), above)
        np.testing.assert_allclose(interpolate(x, y, at, "pchip", "linear"), ref, rtol=1e-12, atol=0)
        lin = interp1d(x, y, kind="linear", fill_value="extrapolate")(at)
        np.testing.assert_allclose(interpolate(x, y, at, "linear", "linear"), lin, rtol=1e-12, atol=0)
    # a linear table extrapolates to the line itself; holding it does not
    x, y = np.array([1000.0, 2000.0, 3000.0]), np.array([2e7, 3e7, 4e7])
    np.testing.assert_allclose(interpolate(x, y, np.array([0.0, 4000.0]), "pchip", "linear"), [1e7, 5e7], rtol=1e-14)


def test_linear_extrapolation_in_a_model_file_is_silent_and_differentiable():
    """A table with extrapolation = "linear" at 4000 rpm (its table ends at 3000 rpm): the modes
    of a constant bearing with scipy's extrapolated coefficients, no warning, and a derivative in
    the last table entry that matches central differences."""
    rotor = rj.rotor_from_dict(_bad(lambda d: d["bearing"][0].update(extrapolation="linear")), source="model")
    b = rotor.bearings[0]
    assert b.extrapolation == "linear"
    at = 4000.0
    coefficients = {}
    for f in ("kxx", "kyy", "kxy", "kyx", "cxx", "cyy", "cxy", "cyx"):
        v = np.asarray(getattr(b, f), dtype=float)
        if v.ndim:
            p = PchipInterpolator(b.rpm, v)
            v = v[-1] + p.derivative()(b.rpm[-1]) * (at - b.rpm[-1])
        coefficients[f] = float(v)
    const = rotor.replace(bearings=(dataclasses.replace(b, rpm=(), **coefficients), rotor.bearings[1]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "end values held" warning: the file asked for this
        m = rj.modes(rotor, at, count=4)
        _check_grad(rotor, "bearing.upper.kxx.4", lambda r: rj.modes(r, at, count=2).frequency_hz)
    np.testing.assert_allclose(m.frequency_hz, rj.modes(const, at, count=4).frequency_hz, rtol=1e-12)


def test_bearing_coefficients_public_evaluation():
    b = model("table_cross_coupled").bearings[0]
    rpm = np.array([0.0, 750.0, 1000.0, 3000.0])
    c = b.coefficients(rpm)
    np.testing.assert_allclose(c["kxy"], PchipInterpolator([0, 750, 1500, 2250, 3000], [0, 2e6, 5e6, 8e6, 1e7])(rpm))
    K = b.K(rpm)
    assert K.shape == (4, 2, 2)
    np.testing.assert_allclose(K[:, 0, 1], c["kxy"])
    np.testing.assert_allclose(K[:, 1, 0], c["kyx"])


def test_outside_the_table_warns_and_holds():
    rotor = model("table_isotropic_damped")
    with pytest.warns(UserWarning, match="above its table \\(3000 rpm\\)"):
        m = rj.modes(rotor, 4000.0, count=4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = rj.modes(rotor.replace(bearings=(rotor.bearings[0].at_speed(3000.0), rotor.bearings[1])), 4000.0, count=4)
    np.testing.assert_array_equal(m.frequency_hz, ref.frequency_hz)


# ---------------------------------------------------------------------------------------
# gradients against central finite differences
def _check_grad(rotor, path, fn, rel_step=1e-2, rtol=1e-6):
    """Forward-mode derivative of fn(rotor with path = v) against central differences with one
    Richardson step (error O(h^4)): at a relative step of 1e-2 the eigenvalues' rounding
    divided by the step stays small (the general path's inverse form keeps the lowest modes to
    ~1e-13 relative; its direct form carried ~1e-11, which limited small derivatives such as
    damping ratios' to 1e-5)."""
    x0 = float(rj.get_value(rotor, path))
    g = lambda v: np.asarray(fn(rj.replace_values(rotor, {path: v})))
    exact = np.asarray(jax.jacfwd(lambda v: fn(rj.replace_values(rotor, {path: v})))(jnp.asarray(x0)))
    d = lambda h: (g(jnp.asarray(x0 + h)) - g(jnp.asarray(x0 - h))) / (2 * h)
    h = rel_step * abs(x0)
    fd = (4 * d(h / 2) - d(h)) / 3
    scale = np.abs(exact)
    assert np.all(scale > 0), (path, exact)
    err = np.abs(exact - fd) / scale
    assert np.all(err <= rtol), (path, err)
    return float(err.max())


def test_gradients_of_modes_with_respect_to_table_entries_and_housing_values():
    rotor = model("housing")  # general path: damped, cross-coupled table, housing
    fn = lambda r: rj.modes(r, 1100.0, count=6).frequency_hz
    _check_grad(rotor, "bearing.upper.kxx.2", fn)  # measured: 4.7e-8
    # the housing mass barely moves the lowest two modes (df/dmx * h ~ 1e-5 Hz): the general
    # path's inverse form keeps their eigenvalues to ~1e-13, so the differences still resolve it
    # (measured 2.7e-7; 4.3e-5 in the direct form M^-1 K, whose lowest eigenvalues carried 1e-11)
    _check_grad(rotor, "housing.lower_housing.mx", fn)
    # cross-coupling and housing springs move the damping ratios; their derivatives are small
    # (d zeta ~ 4e-5 over the step): measured 2.0e-9 and 6.6e-9 (3.9e-6 and 2.2e-5 in the direct form)
    zeta = lambda r: rj.modes(r, 1100.0, count=6).damping_ratio[:4]
    for path in ("bearing.upper.kxy.2", "housing.lower_housing.kyy"):
        _check_grad(rotor, path, zeta)


def test_gradients_on_the_isotropic_path_with_a_table():
    data = copy.deepcopy(CASES["table_isotropic_damped"]["model"])
    for b in data["bearing"]:
        b.pop("cxx"), b.pop("cyy")
    rotor = rj.rotor_from_dict(data)
    assert rotor.structure == "isotropic"
    fn = lambda r: rj.modes(r, 1700.0, count=6).frequency_hz
    # the lowest four modes barely feel these entries (|d ln f / d ln k| ~ 1e-3): at a relative
    # step of 1e-4 the differences carry eigenvalue rounding of up to 1.3e-6 (it grows as the step
    # shrinks); at 1e-3, worst 1.2e-7, and 4.4e-7 at 1e-2 (truncation)
    for path in ("bearing.upper.kxx.2", "bearing.upper.kyy.3"):
        _check_grad(rotor, path, fn, rel_step=1e-3)


def test_gradients_of_fixed_point_critical_speeds():
    rotor = model("table_isotropic_damped")
    fn = lambda r: rj.critical_speeds(r, max_rpm=3000.0).rpm[:3]
    # the table's first entry does not reach the third critical speed (1877 rpm: pchip there
    # depends on the entries at 750-3000 rpm only), its derivative is exactly 0
    _check_grad(rotor, "bearing.upper.kxx.0", lambda r: fn(r)[:2])  # measured: 1.1e-8
    for path in ("bearing.upper.kxx.1", "disk.separator.Id"):
        _check_grad(rotor, path, fn)


def test_gradient_of_response_with_a_table():
    rotor = model("table_cross_coupled")
    amplitude = lambda rpm: lambda r: rj.unbalance_response(r, (1.2, 1e-3), jnp.array(rpm)).amplitude(1.2, "x")
    # near each entry's table speed (far from it an entry's weight, and so its derivative, is small)
    _check_grad(rotor, "bearing.upper.cxx.2", amplitude([1300.0, 1500.0, 1700.0]))
    _check_grad(rotor, "bearing.lower.kxx.1", amplitude([900.0, 1000.0, 1100.0]))


def test_sensitivity_lists_table_entries():
    rotor = model("table_isotropic_damped")
    paths = ["bearing.upper.kxx.1", "bearing.upper.kxx.2"]
    s = rj.sensitivity(rotor, 1200.0, count=4, paths=paths, max_rpm=3000.0)
    fn = lambda r: rj.modes(r, 1200.0, count=4).frequency_hz
    exact = np.asarray(jax.jacfwd(lambda v: fn(rj.replace_values(rotor, {paths[1]: v})))(jnp.asarray(3.4e7)))
    np.testing.assert_allclose(s.derivative[:, 1], exact, rtol=1e-9)  # reached 8.6e-11
    _check_grad(rotor, paths[1], fn)


# ---------------------------------------------------------------------------------------
def test_critical_speed_is_a_fixed_point():
    """At a reported critical speed, a whirl frequency equals the speed, with the coefficients
    taken at that speed (not at rest)."""
    rotor = model("table_isotropic_damped")
    c = rj.critical_speeds(rotor, max_rpm=3000.0)
    listed = c.listed()
    assert len(listed) >= 2
    frozen = rotor.replace(bearings=(rotor.bearings[0].at_speed(0.0), rotor.bearings[1]))
    at_rest = rj.critical_speeds(frozen, max_rpm=3000.0).listed()
    undamp = {f: 0.0 for f in ("cxx", "cyy", "cxy", "cyx")}
    for (rpm, _), (rpm0, _) in zip(listed, at_rest):
        undamped = rotor.replace(
            bearings=tuple(dataclasses.replace(b.at_speed(rpm), **undamp) for b in rotor.bearings),
            structure="isotropic",
        )
        m = rj.modes(undamped, rpm, count=10)
        assert np.min(np.abs(np.asarray(m.frequency_hz) * 60.0 - rpm)) / rpm < 1e-9
        assert abs(rpm - rpm0) > 1e-6 * rpm  # the table matters


# ---------------------------------------------------------------------------------------
# housings
def test_housing_dofs_mass_and_gyroscopic_matrices():
    rotor = model("housing")
    assert rotor.n_dof == 4 * rotor.n_nodes + 2
    s = assemble(rotor, 1500.0)
    M, G = np.asarray(s.M), np.asarray(s.G)
    assert np.linalg.eigvalsh(M).min() > 0
    hx, hy = rotor.housing_dofs("lower_housing")
    assert M[hx, hx] == 80.0 and M[hy, hy] == 90.0
    assert not np.any(G[[hx, hy], :]) and not np.any(G[:, [hx, hy]])
    assert rj.value_paths(rotor).count("housing.lower_housing.mx") == 1  # mx != my: no 'mass' path


def test_isotropic_housing_keeps_the_isotropic_path():
    data = copy.deepcopy(CASES["tapered"]["model"])
    data["bearing"] = [
        dict(name="upper", at=0.15, kxx=1e8, kyy=1e8),
        dict(name="lower", at=0.45, kxx=2e8, kyy=2e8, housing="h"),
    ]
    data["housing"] = [dict(name="h", mass=60.0, kxx=5e7, kyy=5e7)]
    rotor = rj.rotor_from_dict(data)
    assert rotor.structure == "isotropic"
    for rpm in (0.0, 2500.0):
        a = rj.modes(rotor, rpm, count=10)
        b = rj.modes(rotor, rpm, count=10, solver="general")
        np.testing.assert_allclose(a.frequency_hz, b.frequency_hz, rtol=1e-9)  # general path noise: 1.2e-10
    c = rj.campbell(rotor, np.linspace(0, 3000, 40), count=6)
    f = rj.campbell(rotor, np.linspace(0, 3000, 40), count=6, reduction="full")
    assert c.method.startswith("reduced")
    np.testing.assert_allclose(c.frequency_hz, f.frequency_hz, rtol=1e-6)


# ---------------------------------------------------------------------------------------
# tapered elements: the quadrature is exact
@pytest.mark.parametrize("timoshenko", [False, True])
def test_tapered_element_quadrature_is_exact(timoshenko, monkeypatch):
    import rotorjax.elements as el

    args = (jnp.asarray(0.2), 0.09, 0.03, 2.1e11, 7850.0, 0.3)
    kw = dict(timoshenko=timoshenko, od_end=0.06, id_end=0.01)
    five = [np.asarray(x) for x in beam_element(*args, **kw)]
    x, w = np.polynomial.legendre.leggauss(20)
    monkeypatch.setattr(el, "GAUSS_XI", jnp.asarray((x + 1) / 2))
    monkeypatch.setattr(el, "GAUSS_W", jnp.asarray(w / 2))
    ref = [np.asarray(x) for x in beam_element(*args, **kw)]
    for a, b in zip(five, ref):
        assert np.max(np.abs(a - b)) <= 1e-14 * np.max(np.abs(b))
    x, w = np.polynomial.legendre.leggauss(4)  # one point fewer is not exact for degree 8
    monkeypatch.setattr(el, "GAUSS_XI", jnp.asarray((x + 1) / 2))
    monkeypatch.setattr(el, "GAUSS_W", jnp.asarray(w / 2))
    four = [np.asarray(x) for x in beam_element(*args, **kw)]
    assert np.max(np.abs(four[0] - ref[0])) > 1e-10 * np.max(np.abs(ref[0]))


def test_tapered_path_and_gradient():
    rotor = model("tapered")
    assert "shaft.0.od_end" in rj.value_paths(rotor) and "shaft.1.od_end" not in rj.value_paths(rotor)
    _check_grad(rotor, "shaft.0.od_end", lambda r: rj.modes(r, 3000.0, count=4).frequency_hz)


# ---------------------------------------------------------------------------------------
# layered sections: concentric layers add their own beams (ROSS's layered shaft elements)
def _acww(**section0):
    import tomllib

    data = tomllib.loads(Path(rj.examples.EXAMPLES["acww1000"]).read_text())
    data["shaft"][0].update(section0)
    return data


def test_a_layer_over_a_tube_equals_the_solid_section():
    """Rayleigh beams are linear in the area and the second moment, so a 70 mm shaft with a
    100/70 mm layer is the 100 mm solid shaft: matrices to rounding, frequencies to 1e-10 (the
    eigensolver turns 1e-14 in the matrices into 3.0e-11 on jax 0.12.1's LAPACK, 1e-12 on 0.8.3)."""
    solid = rj.rotor_from_dict(_acww(od=0.1))
    layered = rj.rotor_from_dict(_acww(layers=[{"od": 0.1, "id": 0.07}]))
    assert layered.sections[0].layers == (rj.Layer(od=0.1, id=0.07, material="steel"),)
    a, b = assemble(solid), assemble(layered)
    for k in ("M", "K", "G"):
        x, y = np.asarray(getattr(a, k)), np.asarray(getattr(b, k))
        assert np.max(np.abs(x - y)) <= 1e-14 * np.max(np.abs(x))
    fa = rj.modes(solid, 1500.0, count=8, reduction="full").frequency_hz
    fb = rj.modes(layered, 1500.0, count=8, reduction="full").frequency_hz
    np.testing.assert_allclose(fb, fa, rtol=1e-10)
    # a layer of another material on a Timoshenko shaft: two beams of their own (each with its
    # own Cowper coefficient); node 0's rows of the shaft stiffness come from element 0 alone
    data = _acww(layers=[{"od": 0.1, "id": 0.07, "material": "alloy"}])
    data["material"]["alloy"] = {"E": 7e10, "rho": 2700.0, "nu": 0.33}
    data["beam"] = "timoshenko"
    Kp = np.asarray(plane_matrices(rj.rotor_from_dict(data)).K)
    L = jnp.asarray(1.2 / 24)
    main = beam_element(L, 0.07, 0.0, 2.1e11, 7850.0, 0.3, timoshenko=True)[1]
    layer = beam_element(L, 0.1, 0.07, 7e10, 2700.0, 0.33, timoshenko=True)[1]
    np.testing.assert_allclose(Kp[:2, :4], np.asarray(main + layer)[:2, :4], rtol=1e-13)


def test_layer_paths_and_gradient():
    """A layer's diameters are value paths (shaft.<section>.layer.<j>.od / .id), read, replaced and
    differentiated like any other value (Richardson central differences, 1e-6)."""
    data = _acww(layers=[{"od": 0.1, "id": 0.07}])
    data["beam"] = "timoshenko"
    rotor = rj.rotor_from_dict(data)
    paths = [p for p in rj.value_paths(rotor) if ".layer." in p]
    assert paths == ["shaft.0.layer.0.od", "shaft.0.layer.0.id"]
    assert rj.get_value(rotor, "shaft.0.layer.0.od") == 0.1
    thicker = rj.replace_values(rotor, {"shaft.0.layer.0.od": 0.12})
    assert thicker.sections[0].layers[0].od == 0.12 and rotor.sections[0].layers[0].od == 0.1
    assert rj.model.field_of_path("shaft.0.layer.0.id").unit == "m"
    fn = lambda r: rj.modes(r, 3000.0, count=4).frequency_hz
    for path in paths:
        _check_grad(rotor, path, fn)
    for bad, expected in [
        ("shaft.0.layer.1.od", "layer index must be 0 to 0"),
        ("shaft.0.layer.0.material", "unknown layer field 'material'"),
        ("shaft.3.layer.0.od", "no shaft section '3'"),
    ]:
        with pytest.raises(rj.ModelError, match=expected):
            rj.get_value(rotor, bad)
    with pytest.raises(rj.ModelError, match="has no layers"):
        rj.get_value(rj.examples.acww1000(), "shaft.0.layer.0.od")


BAD_LAYERS = [
    ({"layers": [{"od": 0.05, "id": 0.07}]}, "shaft[0].layers[0].id: inner diameter 0.07 must be smaller than od 0.05"),
    ({"layers": [{"od": 0.1, "id": 0.07, "material": "brass"}]}, "shaft[0].layers[0].material: unknown material"),
    ({"layers": [{"od": 0.1, "idd": 0.07}]}, "shaft[0].layers[0]"),
    ({"layers": [{"od": -0.1}]}, "shaft[0].layers[0].od: must be > 0"),
    ({"layers": {"od": 0.1}}, "shaft[0].layers: expected an array of tables"),
    ({"od_end": 0.06, "layers": [{"od": 0.1, "id": 0.07}]}, "shaft[0].layers: layers over a tapered section"),
]


@pytest.mark.parametrize("change, expected", BAD_LAYERS)
def test_bad_layers_one_line(change, expected):
    with pytest.raises(rj.ModelError) as info:
        rj.rotor_from_dict(_acww(**change), source="model")
    msg = str(info.value)
    assert "\n" not in msg and expected in msg, msg


# ---------------------------------------------------------------------------------------
# bad input: one line naming the field and the value
def _bad(mutate):
    data = copy.deepcopy(CASES["housing"]["model"])
    mutate(data)
    return data


BAD = [
    (
        "unequal lengths",
        lambda d: d["bearing"][0].update(kxx=[1e7, 2e7]),
        "bearing[0].kxx: 2 values, but the table has 5",
    ),
    (
        "speeds not increasing",
        lambda d: d["bearing"][0].update(rpm=[0.0, 750.0, 700.0, 2250.0, 3000.0]),
        "bearing[0].rpm[2]: table speeds must be strictly increasing, got 700 after 750",
    ),
    (
        "negative direct stiffness",
        lambda d: d["bearing"][0].update(kyy=[2e7, -2.6e7, 3.4e7, 4e7, 4.4e7]),
        "bearing[0].kyy[1]: must be >= 0 (direct stiffness in y, N/m), got -26000000.0",
    ),
    (
        "unknown housing",
        lambda d: d["bearing"][1].update(housing="pedestal"),
        "bearing[1].housing: unknown housing 'pedestal'",
    ),
    (
        "unused housing",
        lambda d: d["housing"].append(dict(name="spare", mass=10.0, kxx=1e6, kyy=1e6)),
        "housing[1].name: housing 'spare' is not used by any bearing",
    ),
    ("list without speeds", lambda d: d["bearing"][1].update(kxx=[1e8, 2e8]), "bearing[1].kxx: a list of values needs"),
    (
        "bad extrapolation",
        lambda d: d["bearing"][0].update(extrapolation="cubic"),
        "bearing[0].extrapolation: must be one of hold, linear, got 'cubic'",
    ),
    (
        "extrapolation without a table",
        lambda d: d["bearing"][1].update(extrapolation="linear"),
        "bearing[1].extrapolation: only for a speed table",
    ),
    (
        "bad interpolation",
        lambda d: d["bearing"][0].update(interpolation="cubic"),
        "bearing[0].interpolation: must be one of",
    ),
    ("negative housing mass", lambda d: d["housing"][0].update(mx=-1.0), "housing[0].mx: must be > 0"),
]


@pytest.mark.parametrize("case", BAD, ids=[b[0] for b in BAD])
def test_bad_tables_one_line(case):
    _, mutate, expected = case
    with pytest.raises(rj.ModelError) as info:
        rj.rotor_from_dict(_bad(mutate), source="model")
    msg = str(info.value)
    assert "\n" not in msg and expected in msg, msg


def test_cli_bad_table_exit_2(tmp_path, capsys):
    from rotorjax.cli import main

    path = tmp_path / "bad.toml"
    path.write_text(
        (Path(rj.examples.EXAMPLES["acww1000"]).read_text()).replace(
            'name = "upper"\nat = 0.15\nkxx = 1.0e8\nkyy = 1.0e8',
            'name = "upper"\nat = 0.15\nrpm = [0.0, 1000.0, 500.0]\nkxx = [1e8, 1e8, 1e8]\nkyy = 1.0e8',
        )
    )
    assert main(["modes", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "rpm[2]: table speeds must be strictly increasing" in err, err


def test_table_paths():
    rotor = model("table_isotropic_damped")
    with pytest.raises(rj.ModelError, match="is a table of 5 values; address an entry"):
        rj.get_value(rotor, "bearing.upper.kxx")
    with pytest.raises(rj.ModelError, match="table index must be 0 to 4"):
        rj.get_value(rotor, "bearing.upper.kxx.5")
    assert float(rj.get_value(rotor, "bearing.upper.kxx.2")) == 3.4e7
    # linked entries keep an isotropic table isotropic, also under tracing
    data = copy.deepcopy(CASES["table_isotropic_damped"]["model"])
    for b in data["bearing"]:
        b.pop("cxx"), b.pop("cyy")
    iso = rj.rotor_from_dict(data)
    assert iso.structure == "isotropic"
    linked = lambda v: rj.replace_values(iso, {"bearing.upper.kxx.2": v, "bearing.upper.kyy.2": v})
    alone = lambda v: rj.replace_values(iso, {"bearing.upper.kxx.2": v})
    v = jnp.asarray(3.0e7)
    assert linked(v).structure == "isotropic" and alone(v).structure == "hermitian"
    assert jax.eval_shape(linked, v).structure == "isotropic"
    assert jax.eval_shape(alone, v).structure == "hermitian"
