"""API 684 amplification factors (half-power method) and separation margins of unbalance
response peaks: ROSS 3.1.0 parity (its run_unbalance_response on refined grids, AF as ROSS's
report module computed it), the required-margin rule, gradients, the CLI."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _ross_data import DATA, model
from test_cli import one_line_error, run
from test_stability import write

import rotorjax as rj
from rotorjax.analyses._margins import required_margin_pct

REF = DATA["api684"]["two_disk_soft"]
UNB = [(REF["unbalance"]["at"], REF["unbalance"]["kg_m"], REF["unbalance"]["phase_deg"])]
GRID = np.linspace(300.0, 12000.0, 235)


def margins(rotor, operating=(3000.0, 4000.0), grid=GRID):
    return rj.separation_margins(rotor, UNB, grid, probe=REF["probe"], operating=operating, of="x")


def test_af_matches_ross():
    got = margins(model("two_disk_soft")).listed()
    assert len(got) == len(REF["peaks"]) == 2
    for g, p in zip(got, REF["peaks"]):
        np.testing.assert_allclose(g["rpm"], p["peak_rpm"], rtol=1e-8)
        np.testing.assert_allclose(g["amplitude_m"], p["peak_m"], rtol=1e-8)
        np.testing.assert_allclose([g["n1_rpm"], g["n2_rpm"]], [p["n1_rpm"], p["n2_rpm"]], rtol=1e-8)
        np.testing.assert_allclose(g["amplification_factor"], p["af"], rtol=1e-7)


def test_margins_do_not_depend_on_the_grid():
    a = margins(model("two_disk_soft"))
    b = margins(model("two_disk_soft"), grid=np.linspace(300.0, 12000.0, 1171))
    np.testing.assert_allclose(a.amplification_factor[:2], b.amplification_factor[:2], rtol=1e-9)


def test_required_margin_rule():
    # API 684 SP6.8.2.10 as ROSS's report: none below AF 2.5; min(16, 17 (1 - 1/(AF - 1.5))) below
    # the operating range; min(26, 10 + 17 (1 - 1/(AF - 1.5))) above it
    af = jnp.array([2.0, 3.0, 3.0, 10.0, 10.0, 100.0, 100.0])
    pos = jnp.array([-1, -1, 1, -1, 1, -1, 1])
    want = [0.0, 17 * (1 - 1 / 1.5), 10 + 17 * (1 - 1 / 1.5), 17 * (1 - 1 / 8.5), 10 + 17 * (1 - 1 / 8.5), 16.0, 26.0]
    np.testing.assert_allclose(required_margin_pct(af, pos), want, rtol=1e-14)


def test_positions_and_verdicts():
    r = model("two_disk_soft")
    m = {p["position"]: p for p in margins(r, operating=(1700.0, 4000.0)).listed()}
    assert set(m) == {"inside", "above"}
    inside = m["inside"]
    assert inside["actual_margin_pct"] < 0 and not inside["passes"]
    above = m["above"]
    np.testing.assert_allclose(above["actual_margin_pct"], 100 * (above["rpm"] - 4000.0) / 4000.0, rtol=1e-12)
    below = margins(r, operating=(1800.0, 2000.0)).listed()[0]
    assert below["position"] == "below"
    np.testing.assert_allclose(below["actual_margin_pct"], 100 * (1800.0 - below["rpm"]) / below["rpm"], rtol=1e-12)
    assert below["passes"] == (below["actual_margin_pct"] >= below["required_margin_pct"])


PATHS = ["bearing.left.cxx", "bearing.right.kyy", "disk.d1.mass", "shaft.1.od"]


def test_margin_gradients_match_fd():
    """AF, peak speed, half-power speeds and peak amplitude of both peaks: jax.jacfwd against
    a 4-point central difference of the same call in ln p (step 1e-3), per entry to 1e-6
    relative (no entry here has |d ln y / d ln p| below 1e-3). Measured worst 2.4e-7
    (d AF / d ln cxx of the first peak, whose relative sensitivity is only 0.037; the
    difference there is limited by the refined speeds' rounding, ~1e-13, which AF's
    N2 - N1 = Nc / AF amplifies by AF = 36). A 2-point difference with step 1e-6 has 1e3 x
    that roundoff: the 3e-4 disagreement this test once reported."""
    r = model("two_disk_soft")
    vals = jnp.asarray([float(rj.get_value(r, p)) for p in PATHS])
    step, P = 1e-3, len(PATHS)

    def f(t):
        m = margins(rj.replace_values(r, dict(zip(PATHS, vals * jnp.exp(t))), structure=r.structure))
        return jnp.stack([m.amplification_factor, m.rpm, m.n1_rpm, m.n2_rpm, m.amplitude])[:, :2]

    def run(t0):
        st = jnp.concatenate([t0[None, :] + k * step * jnp.eye(P) for k in (1, -1, 2, -2)])
        v = jax.vmap(f)(st).reshape(4, P, 5, 2)
        return f(t0), jax.jacfwd(f)(t0), jnp.moveaxis((8 * (v[0] - v[1]) - (v[2] - v[3])) / (12 * step), 0, -1)

    v, J, d = (np.asarray(x) for x in jax.jit(run)(jnp.zeros(P)))
    assert np.all(np.isfinite(v)) and np.all(np.abs(d) >= 1e-3 * np.abs(v)[..., None])
    err = np.abs(J - d) / np.abs(d)
    print(f"margins: worst {err.max():.1e} at {np.unravel_index(np.argmax(err), err.shape)}")
    assert err.max() <= 1e-6, err


def test_bad_input():
    r = model("two_disk_soft")
    for op in ((0.0, 100.0), (4000.0, 3000.0), (1.0,), "fast"):
        with pytest.raises(rj.AnalysisError, match="operating"):
            margins(r, operating=op)
    with pytest.raises(rj.AnalysisError, match="probe"):
        rj.separation_margins(r, UNB, GRID, probe=0.47, operating=(1, 2))
    with pytest.raises(rj.AnalysisError, match="of"):
        rj.separation_margins(r, UNB, GRID, probe=0.46, operating=(1, 2), of="z")


def test_cli_response_operating(capsys, tmp_path):
    path = write(tmp_path, "two_disk_soft")
    png = tmp_path / "r.png"
    argv = ["response", path, "--unbalance", "0.46:1e-4", "--rpm", "300:12000:235", "--probe", "0.46"]
    code, out, err = run(capsys, *argv, "--operating", "3000:4000", "--json", "--plot", str(png))
    assert code == 0, err
    doc = json.loads(out)["api684"]
    assert doc["operating_rpm"] == [3000.0, 4000.0] and doc["of"] == "orbit major semi-axis"
    assert [p["position"] for p in doc["peaks"]] == ["below", "above"]
    for p in doc["peaks"]:
        assert set(p) == {
            "rpm",
            "amplitude_m",
            "n1_rpm",
            "n2_rpm",
            "amplification_factor",
            "position",
            "required_margin_pct",
            "actual_margin_pct",
            "passes",
        }
    assert png.stat().st_size > 0
    one_line_error(*run(capsys, *argv, "--operating", "4000:3000"), "--operating")
    one_line_error(*run(capsys, *argv, "--operating", "3000"), "--operating")
