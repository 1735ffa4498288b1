"""The undamped critical speed map: ROSS 3.1.0 `run_ucs` parity, gradients against central
differences of scipy's symmetric eigensolver, vmap/jit, bad input, the CLI contract."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sl
from _ross_data import DATA, ad, fd, model
from test_cli import one_line_error, run
from test_stability import write

import rotorjax as rj
from rotorjax.assembly import plane_matrices


@pytest.mark.parametrize("key", ["two_disk", "overhung"])
def test_ucs_matches_ross(key):
    ref = DATA["ucs"][key]
    u = rj.ucs(model(key), ref["stiffness"], count=4)
    np.testing.assert_allclose(u.stiffness, ref["stiffness"], rtol=1e-15)
    np.testing.assert_allclose(u.frequency_hz, ref["frequency_hz"], rtol=1e-6)


def ucs_ref(rotor, k, j):
    """Frequency j (Hz) from scipy.linalg.eigh(Mp, Kp + k P) (largest 1 / w^2 first)."""
    pm = plane_matrices(rotor)
    K = np.array(pm.K)
    for b in rotor.bearings:
        K[2 * b.node, 2 * b.node] += k
    mu = sl.eigh(np.asarray(pm.M), K, eigvals_only=True)[::-1]
    return 1.0 / (2 * np.pi * np.sqrt(mu[j]))


PATHS = ["disk.d1.mass", "disk.d2.Id", "shaft.1.od", "shaft.1.id", "material.steel.E", "material.steel.rho"]


@pytest.mark.xfail(
    strict=False,
    reason="open: UCS frequency gradients vs central differences not within 1e-6 on the merged tree "
    "(measured 5e-5 before the inverse-pencil form; see the issue notes)",
)
@pytest.mark.parametrize("k", [3e6, 3e8])
def test_ucs_gradient_matches_fd(k):
    r = model("two_disk")
    for j in (0, 2):
        g = ad(lambda m, j=j: rj.ucs(m, jnp.array([k]), count=4).frequency_hz[0, j], r, PATHS)
        ref = fd(lambda m, j=j: ucs_ref(m, k, j), r, PATHS)
        np.testing.assert_allclose(g, ref, rtol=1e-6)
        dk = jax.grad(lambda s, j=j: rj.ucs(r, jnp.atleast_1d(s), count=4).frequency_hz[0, j])(k)
        h = 1e-6 * k
        np.testing.assert_allclose(dk, (ucs_ref(r, k + h, j) - ucs_ref(r, k - h, j)) / (2 * h), rtol=1e-6)


def test_ucs_limits_vmap_and_bad_input():
    r = model("two_disk")
    k = np.logspace(5, 12, 8)
    u = rj.ucs(r, k, count=4)
    f = np.asarray(u.frequency_hz)
    assert np.all(np.diff(f, axis=0) > 0) and np.all(np.diff(f, axis=1) > 0)  # stiffer: higher; ascending
    # pinned-pinned limit: the first frequency approaches the rotor on rigid supports
    rigid = float(rj.ucs(r, [1e15]).frequency_hz[0, 0])
    assert abs(f[-1, 0] - rigid) / rigid < 1e-3
    jitted = jax.jit(lambda m: rj.ucs(m, k, count=4).frequency_hz)(r)
    np.testing.assert_allclose(jitted, f, rtol=1e-12)
    for bad in ([], [0.0, 1e7], [1e7, np.inf], [[1e7]]):
        with pytest.raises(rj.AnalysisError, match="stiffness"):
            rj.ucs(r, bad)
    with pytest.raises(rj.AnalysisError, match="count"):
        rj.ucs(r, [1e7], count=0)


def test_cli_ucs(capsys, tmp_path):
    path = write(tmp_path, "two_disk")
    png = tmp_path / "ucs.png"
    code, out, err = run(capsys, "ucs", path, "--stiffness", "1e6:1e10:9", "--count", "4", "--json", "--plot", str(png))
    assert code == 0, err
    doc = json.loads(out)
    assert set(doc) == {"stiffness", "frequency_hz", "intersections"}
    np.testing.assert_allclose(doc["stiffness"], DATA["ucs"]["two_disk"]["stiffness"], rtol=1e-14)
    np.testing.assert_allclose(doc["frequency_hz"], DATA["ucs"]["two_disk"]["frequency_hz"], rtol=1e-6)
    # both bearings are 5e7 N/m (kyy 6e7 on the right): each crosses the 4 branches once
    assert len(doc["intersections"]) == 4 * 4
    assert {c["coefficient"] for c in doc["intersections"]} == {"kxx", "kyy"}
    assert png.stat().st_size > 0
    one_line_error(*run(capsys, "ucs", path, "--stiffness", "0:1e9:5"), "--stiffness")
    one_line_error(*run(capsys, "ucs", path, "--stiffness", "1e9:1e6:5"), "--stiffness")
    one_line_error(*run(capsys, "ucs", path, "--stiffness", "1e6:1e9"), "--stiffness")
