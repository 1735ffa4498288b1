"""Run-up peaks of the vibration velocity (and acceleration): `quantity` on kind
"response_peak" against a dense numpy solve, its derivatives against central differences,
the band condition, the one-line errors, and the main job (identify/acww1000.toml) at its
calibrated values.

The small model is the damped 4-element ACWW rotor of tests/test_identify_response_peak.py
(two peaks of the displacement run-up at the separator, 8.37 and 11.38 Hz).
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_identify import assert_bad_config, model_toml
from test_identify_response_peak import (
    GOOD,
    KXX,
    UNBALANCE,
    WINDOWS,
    damped_dict,
    dense_curve,
    peak_derivatives,
)

import rotorjax as rj
import rotorjax.identify as rid

ROOT = Path(__file__).resolve().parents[1]
POWER = {"displacement": 0, "velocity": 1, "acceleration": 2}


@pytest.fixture(scope="module")
def rotor():
    return rj.rotor_from_dict(damped_dict())


def peaks_of(rotor, quantity, of="x", hz=(8.4, 11.4)):
    ms = [
        rid.response_peak(
            h, 0.01, unbalance=UNBALANCE, probe=1.2, of=of, window_hz=w, quantity=quantity, name=f"peak {k + 1}"
        )
        for k, (h, w) in enumerate(zip(hz, WINDOWS))
    ]
    ms += [rid.peak_amplitude(m, 1e-3, 1e-5) for m in ms]
    lay = rid.layout(ms, rotor.n_dof)
    hz, amp, _pos, _whirl = jax.jit(lambda r: rid.spectra(r, lay))(rotor)["peak"]
    return ms, lay, np.asarray(hz), np.asarray(amp)


@pytest.mark.parametrize("quantity", ["velocity", "acceleration"])
def test_velocity_peak_matches_dense_numpy_solve(rotor, quantity):
    """The peak of Omega^k |X| (k = 1 velocity, 2 acceleration) against the maximum of the
    numpy curve on a 1e-5 Hz grid over +-0.05 Hz: within 1e-8 Hz of the parabola through the
    dense maximum; the amplitude (m/s, m/s^2) to 1e-9 relative. The velocity peak lies above
    the displacement peak (Omega^k rises through the resonance)."""
    _, _, hz_d, _ = peaks_of(rotor, "displacement")
    ms, _, hz, amp = peaks_of(rotor, quantity)
    assert ms[2].unit == {"velocity": "m/s", "acceleration": "m/s^2"}[quantity]
    assert np.all(hz > hz_d) and np.all(hz - hz_d < 0.2), (hz, hz_d)
    step = 1e-5
    for h, a in zip(hz, amp):
        grid = h + step * np.arange(-5000, 5001)
        curve = dense_curve(rotor, grid, "x") * (2 * np.pi * grid) ** POWER[quantity]
        k = int(np.argmax(curve))
        assert 0 < k < len(grid) - 1
        y0, y1, y2 = curve[k - 1 : k + 2]
        vertex = grid[k] + 0.5 * step * (y0 - y2) / (y0 - 2 * y1 + y2)
        assert abs(h - vertex) <= 1e-8, (h, vertex)
        assert a == pytest.approx(curve[k], rel=1e-9)


@pytest.mark.parametrize("quantity", ["velocity", "acceleration"])
def test_velocity_peak_derivatives_match_central_differences(rotor, quantity):
    """d(peak hz)/d(ln value) and d(peak amplitude)/d(ln value) of the velocity (and
    acceleration) peaks for kxx, kyy (both bearings each), the damping and the separator Id:
    jax.grad and jax.jacfwd agree with 4-point central differences to 1e-6 relative, entry by
    entry (the displacement peaks reach 8.4e-8: tests/test_identify_response_peak.py)."""
    _ms, lay, hz0, amp0 = peaks_of(rotor, quantity)
    values, J, g1, fd = peak_derivatives(rotor, lay, 1)
    np.testing.assert_allclose(g1, J[1], rtol=1e-10, atol=0)
    np.testing.assert_allclose(values, np.concatenate([hz0, amp0]), rtol=1e-12)
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=0)
    assert np.all(J[:2, 2] != 0.0)  # the damping moves the peak speeds (no grid index survives)
    assert np.all(J[2:, 2] / amp0 < -0.5)  # a damping-controlled resonance: d ln a / d ln c ~ -1


def test_velocity_peak_vmaps_over_models(rotor):
    """vmap over three support stiffnesses gives the unbatched peaks."""
    _ms, lay, _, _ = peaks_of(rotor, "velocity")
    k = jnp.asarray([4e7, 5e7, 6e7])
    f = lambda kk: rid.predict(rj.replace_values(rotor, {"bearing.lower.kxx": kk}), lay, {})[0]
    batched = np.asarray(jax.jit(jax.vmap(f))(k))
    one = np.stack([np.asarray(jax.jit(f)(kk)) for kk in k])
    np.testing.assert_allclose(batched, one, rtol=1e-12)


def test_band_condition(rotor):
    """Both x-velocity peaks of the small model lie in 6-14 Hz. A measurement naming that band
    passes when the fitted peak is the band's largest and fails when it is the smaller one;
    two measurements naming it pass together."""
    _, _, hz, amp = peaks_of(rotor, "velocity")
    larger = int(np.argmax(amp[:2]))
    param = rid.parameterise([rid.Parameter("bearing.lower.kxx", 1e6, 1e10, "log", KXX)], rotor)

    def check(which):
        ms = [
            rid.response_peak(
                [8.4, 11.4][k], 0.01, unbalance=UNBALANCE, probe=1.2, of="x", window_hz=WINDOWS[k],
                quantity="velocity", band_hz=(6.0, 14.0), name=f"peak {k + 1}",
            )
            for k in which
        ]  # fmt: skip
        prob = rid.make_problem(rotor, param, ms)
        z = np.asarray(param.natural_from_u(param.init()))
        pred = np.asarray(prob.evaluate_z(jnp.asarray(z), prob.data(prob.pair_at(param.init())[0]))[0])
        return rid.band_check(prob, z, pred)

    (ok,) = check([larger])
    assert ok["ok"] and ok["band"] == (6.0, 14.0) and len(ok["peaks"]) == 2
    assert ok["peaks"][0][0] == pytest.approx(hz[larger], abs=1e-3)  # the dense band grid agrees
    (bad,) = check([1 - larger])
    assert not bad["ok"] and "NOT its 1 largest" in bad["text"]
    (both,) = check([0, 1])
    assert both["ok"] and both["measurements"] == ["peak 1", "peak 2"]


BAD = [
    ("probe = 1.2", 'probe = 1.2\nquantity = "speed"', "measurement[0].quantity", "speed"),
    ("probe = 1.2", "probe = 1.2\nquantity = 1", "measurement[0].quantity", "1"),
    ("probe = 1.2", "probe = 1.2\nband_hz = [9.0, 14.0]", "measurement[0].band_hz", "9"),
    ("probe = 1.2", "probe = 1.2\nband_hz = [-1.0, 14.0]", "measurement[0].band_hz", "-1"),
    ("probe = 1.2", "probe = 1.2\nband_hz = [14.0, 6.0]", "measurement[0].band_hz", "14"),
    ("probe = 1.2", 'probe = 1.2\nband_hz = "10-30"', "measurement[0].band_hz", "10-30"),
]


@pytest.mark.parametrize("old,new,field,value", BAD)
def test_bad_quantity_or_band_is_one_line(tmp_path, capsys, old, new, field, value):
    (tmp_path / "rotor.toml").write_text(model_toml(damped_dict()), encoding="utf-8")
    cfg = tmp_path / "bad.toml"
    cfg.write_text(GOOD.replace(old, new, 1), encoding="utf-8")
    assert_bad_config(cfg, capsys, field, value)


def test_python_api_errors():
    with pytest.raises(rj.RotorjaxError, match="quantity: must be one of displacement, velocity, acceleration"):
        rid.response_peak(8.4, 0.01, unbalance=UNBALANCE, probe=1.2, quantity="speed")
    with pytest.raises(ValueError, match=r"band_hz: must satisfy 0 < low <= hz \(8.4\)"):
        rid.response_peak(8.4, 0.01, unbalance=UNBALANCE, probe=1.2, band_hz=(9.0, 12.0))
    with pytest.raises(ValueError, match="band_hz: expected"):
        rid.response_peak(8.4, 0.01, unbalance=UNBALANCE, probe=1.2, band_hz="wide")


# ---------------------------------------------------------------------------------------
# the main job: identify/acww1000.toml at values `python3 identify/fit.py` calibrated (one of its
# exact solutions, copied from a report; which one is listed first depends on rounding)
CALIBRATED = {
    "bearing.upper.kxx": 326213.0,
    "bearing.upper.kyy": 100000.0,
    "bearing.lower.kxx": 1.32425e6,
    "bearing.lower.kyy": 5.49452e6,
    "disk.separator.Id": 21.6965,
    "disk.separator.Ip": 21.5097,
}


def test_main_job_config_loads():
    s = rid.load_study(ROOT / "identify" / "acww1000.toml")
    assert [(m.kind, m.hz, m.quantity, m.band_hz) for m in s.measurements] == [
        ("response_peak", 19.0, "velocity", (10.0, 30.0)),
        ("response_peak", 29.0, "velocity", (10.0, 30.0)),
    ]
    lower = {p.path: p.lower for p in s.parameters}
    assert [lower[f"bearing.{b}.{k}"] for b in ("upper", "lower") for k in ("kxx", "kyy")] == [1e5] * 4
    rigid = rid.load_study(ROOT / "identify" / "acww1000_rigid_supports.toml")
    assert [m.kind for m in rigid.measurements] == ["critical_speed"] * 2


def test_main_job_calibrated_values_reach_the_peaks():
    """At the calibrated values the model's velocity run-up at the upper bearing (x) peaks at
    19 and 29 Hz within 3 sigma (0.25 Hz), and they are the two largest peaks in 10-30 Hz."""
    s = rid.load_study(ROOT / "identify" / "acww1000.toml")
    param = rid.parameterise(s.parameters, s.rotor, s.unbalances)
    prob = rid.make_problem(s.rotor, param, s.measurements)
    x = np.array([CALIBRATED[p.path] for p in s.parameters])
    z = np.where([p.scale == "log" for p in s.parameters], np.log(x), x)
    data = prob.data(prob.pair_at(param.init())[0])  # response peaks pair nothing: any start's will do
    pred, _, r = (np.asarray(a) for a in prob.evaluate_z(jnp.asarray(z), data))
    # the 6 digits above leave the peaks within 0.01 sigma (the fit: 3e-12 sigma)
    assert np.all(np.abs(r[:2]) <= 0.01), (pred, r)
    (band,) = rid.band_check(prob, z, pred)
    assert band["ok"], band["text"]
    assert [round(h, 1) for h, _ in band["peaks"][:2]] in ([19.0, 29.0], [29.0, 19.0])


# an exact fit of both peak speeds whose "maxima" stand a few per cent above a nearly flat curve
# (19.00 Hz 3.51 mm/s, 29.00 Hz 3.57 mm/s: the largest in the band, but no resonance peaks)
FLAT = {
    "bearing.upper.kxx": 980457.0,
    "bearing.upper.kyy": 835315.0,
    "bearing.lower.kxx": 1.25635e7,
    "bearing.lower.kyy": 476655.0,
    "disk.separator.Id": 21.8965,
    "disk.separator.Ip": 20.124,
}


def test_prominence_ratio_closed_form():
    """Peaks on a baseline of 1: a Gaussian of height 3 (ratio 4) and one of 0.04 (ratio 1.04);
    a shoulder's base is the valley before the higher peak beside it."""
    from rotorjax.identify._peaks import prominence_ratio

    x = np.linspace(0.0, 10.0, 10001)
    y = 1.0 + 3.0 * np.exp(-((x - 3.0) ** 2) / 0.1) + 0.04 * np.exp(-((x - 7.0) ** 2) / 0.5)
    ratio = prominence_ratio(x, y, [3.0, 7.0], [y[3000], y[7000]])
    np.testing.assert_allclose(ratio, [4.0, 1.04], rtol=1e-6)


def test_a_peak_on_a_flat_curve_is_not_clearly_marked():
    """At FLAT both peaks are reached and are the band's two largest, but they rise only a few
    per cent above their valleys (under the half-power level sqrt(2)): the band check fails and
    says why; the calibrated solution's peaks stand far above theirs."""
    from rotorjax.identify._peaks import band_peaks
    from rotorjax.identify.kinds.response_peak import peak_spec

    s = rid.load_study(ROOT / "identify" / "acww1000.toml")
    param = rid.parameterise(s.parameters, s.rotor, s.unbalances)
    prob = rid.make_problem(s.rotor, param, s.measurements)
    data = prob.data(prob.pair_at(param.init())[0])
    for values, ok in ((FLAT, False), (CALIBRATED, True)):
        x = np.array([values[p.path] for p in s.parameters])
        z = np.where([p.scale == "log" for p in s.parameters], np.log(x), x)
        pred, _, r = (np.asarray(a) for a in prob.evaluate_z(jnp.asarray(z), data))
        assert np.all(np.abs(r[:2]) <= 0.05), (pred, r)
        (band,) = rid.band_check(prob, z, pred)
        assert band["ok"] is ok, band["text"]
        sp = peak_spec(s.measurements[0])
        _, _, prom = band_peaks(prob.rotor_at(jnp.asarray(z)), sp, (10.0, 30.0), prominence=True)
        if ok:
            assert np.min(prom[:2]) > 5.0, prom
        else:
            assert "half-power" in band["text"] and np.min(prom[:2]) < 1.1, (band["text"], prom)
