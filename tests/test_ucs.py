"""The undamped critical speed map: ROSS 3.1.0 `run_ucs` parity, gradients against central
differences of scipy's symmetric eigensolver, vmap/jit, bad input, the CLI contract."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sl
from _ross_data import DATA, assert_derivatives, fd4, model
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


def ucs_ref(rotor, k, modes=(0, 2)):
    """Frequencies `modes` (Hz) from scipy.linalg.eigh(Mp, Kp + k P) (largest 1 / w^2 first)."""
    pm = plane_matrices(rotor)
    K = np.array(pm.K)
    for b in rotor.bearings:
        K[2 * b.node, 2 * b.node] += k
    mu = sl.eigh(np.asarray(pm.M), K, eigvals_only=True)[::-1]
    return 1.0 / (2 * np.pi * np.sqrt(mu[list(modes)]))


PATHS = ["disk.d1.mass", "disk.d2.Id", "shaft.1.od", "shaft.1.id", "material.steel.E", "material.steel.rho"]


@pytest.mark.parametrize("k", [3e6, 3e8])
def test_ucs_gradient_matches_fd(k):
    """Frequencies 0 and 2, per entry to 1e-6 against a 4-point difference in ln p of scipy's
    eigh (step 1e-3; a 2-point one with step 1e-6 has roundoff 1e-10 of the value per unit
    ln p, which is 3e-5 of the smallest sensitivities here). Worst measured 8.4e-8 (the entry
    d f2 / d ln m1 at 3e8 N/m, the disk near a node of that mode: d ln f / d ln m = -9e-7,
    is under the floor of `assert_derivatives`)."""
    r = model("two_disk")
    vals = jnp.asarray([float(rj.get_value(r, p)) for p in PATHS])
    f = lambda v: rj.ucs(rj.replace_values(r, dict(zip(PATHS, v)), structure=r.structure), jnp.array([k])).frequency_hz
    g = np.asarray(jax.jacfwd(lambda v: f(v)[0, jnp.array([0, 2])])(vals))  # (modes, paths)
    ref = fd4(lambda m: ucs_ref(m, k), r, PATHS)  # (paths, modes)
    for j in range(2):
        worst = assert_derivatives(g[j], ref[:, j], r, PATHS, ucs_ref(r, k)[j])
        print(f"ucs k={k:g} mode {2 * j}: worst {worst:.1e}")
    dk = jax.jacfwd(lambda s: rj.ucs(r, jnp.atleast_1d(s), count=4).frequency_hz[0, jnp.array([0, 2])])(k)
    h = 1e-3
    at = lambda e: ucs_ref(r, k * np.exp(e * h))
    np.testing.assert_allclose(dk, (8 * (at(1) - at(-1)) - (at(2) - at(-2))) / (12 * h * k), rtol=1e-6)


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
