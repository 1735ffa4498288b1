"""Non-synchronous receptances: ROSS 3.1.0 `run_freq_response(..., speed=...)` parity (lateral
DOFs of its 6-DOF model), gradients against central differences of a dense numpy solve,
jit/vmap, bad input and the CLI contract."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _ross_data import DATA, ad, dof, fd, model, receptance
from test_cli import one_line_error, run
from test_stability import write

import rotorjax as rj


def wrapped(a, b):
    return np.abs((np.asarray(a) - np.asarray(b) + 180.0) % 360.0 - 180.0)


@pytest.mark.parametrize("key", ["overhung", "two_disk"])
def test_frf_matches_ross(key):
    ref = DATA["frf"][key]
    r = model(key)
    inp = ref["responses"][0]["input"]
    outs = [(s["output"]["at"], s["output"]["direction"]) for s in ref["responses"]]
    h = rj.frf(r, ref["rpm"], ref["hz"], inputs=[(inp["at"], inp["direction"])], outputs=outs)
    assert h.receptance.shape == (len(ref["hz"]), len(outs), 1)
    for o, s in enumerate(ref["responses"]):
        np.testing.assert_allclose(h.magnitude[:, o, 0], s["magnitude"], rtol=1e-5)
        assert np.max(wrapped(h.phase_deg[:, o, 0], s["phase_deg"])) < 1e-3


# values with a normalised influence d ln|H| / d ln p of 0.02 or more at both frequencies: the dense
# solve's rounding (~1e-12 of |H|) divided by the step limits what central differences resolve
PATHS = ["bearing.a.kxx", "disk.wheel.Ip", "shaft.0.od", "material.steel.E"]


@pytest.mark.parametrize("hz", [20.0, 100.0])
def test_frf_gradient_matches_fd(hz):
    r = model("overhung")
    i, o = dof(r, 0.6, "x"), dof(r, 0.0, "y")
    g = ad(
        lambda m: rj.frf(m, 6000.0, jnp.array([hz]), inputs=(0.6, "x"), outputs=(0.0, "y")).magnitude[0, 0, 0], r, PATHS
    )
    ref = fd(lambda m: abs(receptance(m, 6000.0, hz, i, o)), r, PATHS, rel=1e-4)
    # central differences with a 1e-4 relative step: 1.07e-6 seen on jax 0.12.1 (1e-7 on 0.8.3)
    np.testing.assert_allclose(g, ref, rtol=3e-6)


def test_frf_jit_vmap_and_consistency():
    r = model("overhung")
    hz = np.linspace(5.0, 400.0, 9)
    h = rj.frf(r, 6000.0, hz, inputs=[(0.6, "x"), (0.3, "y")], outputs=[(0.6, "x")])
    jitted = jax.jit(lambda m: rj.frf(m, 6000.0, hz, inputs=[(0.6, "x"), (0.3, "y")], outputs=[(0.6, "x")]))(r)
    np.testing.assert_allclose(jitted.receptance, h.receptance, rtol=1e-12)
    speeds = jnp.array([0.0, 3000.0, 6000.0])
    batch = jax.vmap(lambda s: rj.frf(r, s, hz, inputs=(0.6, "x"), outputs=(0.6, "x")).receptance)(speeds)
    np.testing.assert_allclose(batch[2][:, 0, 0], h.receptance[:, 0, 0], rtol=1e-12)
    # reciprocity at rest (symmetric K, C, M once the cross-coupling is removed)
    sym = rj.replace_values(r, {"bearing.a.kxy": 0.0, "bearing.a.kyx": 0.0, "bearing.b.cxy": 0.0, "bearing.b.cyx": 0.0})
    a = rj.frf(sym, 0.0, hz, inputs=(0.6, "x"), outputs=(0.0, "y")).receptance
    b = rj.frf(sym, 0.0, hz, inputs=(0.0, "y"), outputs=(0.6, "x")).receptance
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-25)


def test_frf_bad_input():
    r = model("overhung")
    hz = [10.0, 20.0]
    for kw, match in [
        (dict(inputs=(0.6, "z"), outputs=(0.6, "x")), r"inputs\[0\].direction"),
        (dict(inputs=(0.7, "x"), outputs=(0.6, "x")), r"inputs\[0\].at: 0.7 m is off the shaft"),
        (dict(inputs=(0.6, "x"), outputs=[(0.51, "x")]), r"outputs\[0\].at: 0.51 m is not on a node"),
        (dict(inputs=[], outputs=(0.6, "x")), "at least one"),
    ]:
        with pytest.raises(rj.AnalysisError, match=match):
            rj.frf(r, 6000.0, hz, **kw)
    with pytest.raises(rj.AnalysisError, match="hz"):
        rj.frf(r, 6000.0, [], inputs=(0.6, "x"), outputs=(0.6, "x"))
    with pytest.raises(rj.AnalysisError, match="hz"):
        rj.frf(r, 6000.0, [-1.0, 2.0], inputs=(0.6, "x"), outputs=(0.6, "x"))
    with pytest.raises(rj.AnalysisError, match="rpm"):
        rj.frf(r, float("nan"), hz, inputs=(0.6, "x"), outputs=(0.6, "x"))


def test_cli_frf(capsys, tmp_path):
    path = write(tmp_path, "overhung")
    ref = DATA["frf"]["overhung"]
    png = tmp_path / "frf.png"
    argv = ["frf", path, "--rpm", "6000", "--input", "0.6:x", "--output", "0.6:x", "--output", "0.0:y"]
    code, out, err = run(capsys, *argv, "--hz", "5:400:80", "--json", "--plot", str(png))
    assert code == 0, err
    doc = json.loads(out)
    assert set(doc) == {"rpm", "hz", "responses"} and doc["rpm"] == 6000.0 and len(doc["hz"]) == 80
    assert [set(s) for s in doc["responses"]] == [{"input", "output", "magnitude", "phase_deg"}] * 2
    assert doc["responses"][0]["input"] == {"at": 0.6, "direction": "x"}
    assert doc["responses"][1]["output"] == {"at": 0.0, "direction": "y"}
    np.testing.assert_allclose(doc["responses"][0]["magnitude"], ref["responses"][0]["magnitude"], rtol=1e-5)
    np.testing.assert_allclose(doc["responses"][1]["magnitude"], ref["responses"][2]["magnitude"], rtol=1e-5)
    assert png.stat().st_size > 0
    one_line_error(*run(capsys, *argv, "--hz", "5:400:80", "--plot", str(png)), "exists")
    one_line_error(*run(capsys, *argv[:5], "0.6:z", *argv[6:], "--hz", "5:400:80"), "--input", "DIR must be x or y")
    one_line_error(*run(capsys, *argv[:5], "0.6", *argv[6:], "--hz", "5:400:80"), "--input", "AT:DIR")
    one_line_error(*run(capsys, *argv[:5], "0.9:x", *argv[6:], "--hz", "5:400:80"), "off the shaft")
    one_line_error(*run(capsys, *argv, "--hz", "400:5:80"), "--hz")
    one_line_error(*run(capsys, *argv, "--hz", "5:400:0"), "--hz")
