"""Log decrements and the onset speed of instability: ROSS 3.1.0 parity on models with damping
and cross-coupled bearings (kxy = -kyx), gradients against central differences of an
independent numpy reference, jit/vmap, bad input."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _ross_data import DATA, ad, assert_derivatives, fd, fd4, log_decs, model, onset
from test_cli import one_line_error, run

import rotorjax as rj

GRID = np.linspace(0.0, 20000.0, 41)  # the grid the ROSS-side onset search used


@pytest.mark.parametrize("key", ["overhung", "overhung_timoshenko", "two_disk"])
def test_modes_match_ross(key):
    r = model(key)
    for ref in DATA["stability"][key]["modes"]:
        m = rj.modes(r, ref["rpm"], count=6)
        np.testing.assert_allclose(m.frequency_hz, ref["frequency_hz"], rtol=1e-6)
        np.testing.assert_allclose(m.damping_ratio, ref["damping_ratio"], atol=1e-6)
        np.testing.assert_allclose(m.log_decrement, ref["log_dec"], atol=1e-5)
        np.testing.assert_allclose(rj.log_decrement(m.damping_ratio), ref["log_dec"], atol=1e-5)


@pytest.mark.parametrize("key", ["overhung", "overhung_timoshenko"])
def test_onset_matches_ross(key):
    o = rj.stability_onset(model(key), GRID, count=4)
    assert bool(o.found) and not bool(o.unstable_at_start)
    # ROSS's run_modal log decrements + brentq on the same grid; agreement measured 5e-9
    np.testing.assert_allclose(float(o.rpm), DATA["stability"][key]["onset_rpm"], rtol=5e-8)
    assert int(o.whirl) == -1  # the cross-coupling kxy = -Q, kyx = +Q destabilises backward whirl
    lam = rj.modes(model(key), float(o.rpm), count=4)
    np.testing.assert_allclose(float(o.frequency_hz), float(lam.frequency_hz[int(o.mode)]), rtol=1e-8)
    assert abs(float(lam.log_decrement[int(o.mode)])) < 1e-8


PATHS = ["bearing.a.kyx", "bearing.b.cxx", "disk.wheel.Ip", "shaft.0.od"]


def test_onset_gradient_matches_fd():
    """The implicit-function derivative of the onset speed, per entry to 1e-6 against a
    4-point difference in ln p (step 1e-3) of the numpy onset (brentq to rounding). Measured
    worst 4e-9. (A 2-point difference with step 1e-6 turns the reference onset's rounding into
    errors of 4e-4..4e-3, the size this test once reported.)"""
    r = model("overhung")
    g = ad(lambda m: rj.stability_onset(m, GRID, count=4).rpm, r, PATHS)
    o = rj.stability_onset(r, GRID, count=4)
    ref = fd4(lambda m: onset(m, float(o.rpm), 4), r, PATHS)
    print(f"onset: worst {assert_derivatives(g, ref, r, PATHS, float(o.rpm)):.1e}")
    g2 = ad(lambda m: rj.refine_onset(m, o, count=4), r, PATHS)
    np.testing.assert_allclose(g2, g, rtol=1e-7)  # evaluated at the refined onset, not at the bracket


def test_log_dec_gradient_matches_fd():
    r = model("overhung")
    for k in (0, 1):
        g = ad(lambda m, k=k: rj.modes(m, 6000.0, count=4).log_decrement[k], r, PATHS)
        ref = fd(lambda m, k=k: log_decs(m, 6000.0, 4)[k], r, PATHS, rel=1e-5)
        np.testing.assert_allclose(g, ref, rtol=1e-6)


def test_onset_jit_and_vmap():
    r = model("overhung")
    base = float(rj.stability_onset(r, GRID, count=4).rpm)
    f = jax.jit(lambda m: rj.stability_onset(m, GRID, count=4).rpm)
    np.testing.assert_allclose(float(f(r)), base, rtol=1e-12)
    cs = jnp.array([400.0, 500.0, 600.0])
    batch = jax.vmap(lambda c: rj.stability_onset(rj.replace_values(r, {"bearing.b.cxx": c}), GRID, count=4).rpm)(cs)
    one = [float(rj.stability_onset(rj.replace_values(r, {"bearing.b.cxx": c}), GRID, count=4).rpm) for c in cs]
    np.testing.assert_allclose(batch, one, rtol=1e-10)
    assert np.all(np.diff(one) > 0)  # more damping: a higher onset


def test_no_onset_and_bad_input(acww):
    r = model("overhung")
    o = rj.stability_onset(r, np.linspace(0.0, 5000.0, 11), count=4)
    assert not bool(o.found) and np.isnan(float(o.rpm)) and int(o.mode) == -1
    with pytest.raises(rj.AnalysisError, match="no damping"):
        rj.stability_onset(acww, GRID)
    with pytest.raises(rj.AnalysisError, match="strictly increasing"):
        rj.stability_onset(r, [0.0, 100.0, 50.0])
    with pytest.raises(rj.AnalysisError, match="at least 2"):
        rj.stability_onset(r, [100.0])
    with pytest.raises(rj.AnalysisError, match="no onset"):
        rj.refine_onset(r, o)


def write(tmp_path, key):
    from rotorjax.ross_import import model_toml

    p = tmp_path / f"{key}.toml"
    p.write_text(model_toml(DATA["models"][key]))
    return str(p)


def test_cli_stability_and_modes_log_dec(capsys, tmp_path):
    path = write(tmp_path, "overhung")
    code, out, err = run(capsys, "stability", path, "--rpm", "0:20000:41", "--count", "4", "--top", "3", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert set(doc) == {"rpm", "log_dec", "frequency_hz", "unstable_at_start", "onset"}
    assert np.asarray(doc["log_dec"]).shape == (41, 4)
    on = doc["onset"]
    np.testing.assert_allclose(on["rpm"], DATA["stability"]["overhung"]["onset_rpm"], rtol=5e-8)
    assert on["whirl"] == "backward" and len(on["sensitivities"]) == 3
    for s in on["sensitivities"]:
        np.testing.assert_allclose(s["normalised"], s["derivative"] * s["value"] / on["rpm"], rtol=1e-12)
    code, out, err = run(capsys, "modes", path, "--rpm", "3000", "--json")
    assert code == 0, err
    ref = DATA["stability"]["overhung"]["modes"][1]
    np.testing.assert_allclose([m["log_dec"] for m in json.loads(out)["modes"]], ref["log_dec"], atol=1e-5)
    png = tmp_path / "c.png"
    code, out, err = run(capsys, "campbell", path, "--rpm", "0:12000:13", "--color", "log_dec", "--plot", str(png))
    assert code == 0 and png.stat().st_size > 0, err
    one_line_error(*run(capsys, "stability", "acww1000", "--rpm", "0:3000:7"), "no damping")
    one_line_error(*run(capsys, "campbell", path, "--rpm", "0:100:3", "--color", "zeta"), "--color")
