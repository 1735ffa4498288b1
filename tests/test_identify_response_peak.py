"""Run-up peaks as measurements: kind = "response_peak" against a dense numpy
solve, its derivatives against central differences, a synthetic fit through the CLI, the
one-line errors, and one-to-one pairing on degenerate pairs.

The model is the 4-element ACWW rotor of tests/test_identify.py with anisotropic, damped
bearings (kxx 5e7, kyy 2e8 N/m, cxx = cyy 3e4 N s/m): its run-up at the separator (1.2 m)
under 1e-3 kg m there has two peaks, 8.37 Hz (backward orbit) and 11.38 Hz (forward).
"""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_identify import assert_bad_config, model_toml, small_model_dict

import rotorjax as rj
import rotorjax.identify as rid
from rotorjax.cli import main

KXX, KYY, DAMPING = 5.0e7, 2.0e8, 3.0e4
UNBALANCE = ((1.2, 1e-3, 0.0),)
WINDOWS = ((6.0, 10.0), (10.0, 14.0))


#: the model values the peak-derivative checks move, in groups moved together (ln units)
PEAK_PATHS = (
    ("bearing.lower.kxx", "bearing.upper.kxx"),
    ("bearing.lower.kyy", "bearing.upper.kyy"),
    ("bearing.lower.cxx", "bearing.upper.cxx", "bearing.lower.cyy", "bearing.upper.cyy"),
    ("disk.separator.Id",),
)


def peak_derivatives(rotor, lay, row, h=3e-3):
    """The predicted peak values of layout `lay` and their derivatives with respect to ln of each
    `PEAK_PATHS` group at the model's values: (values, jax.jacfwd, jax.grad of entry `row`,
    4-point central differences with step h in ln units)."""
    base = np.array([KXX, KYY, DAMPING, 19.95])

    def peaks(t):
        vals = {p: base[i] * jnp.exp(t[i]) for i, group in enumerate(PEAK_PATHS) for p in group}
        hz, _ = rid.predict(rj.replace_values(rotor, vals), lay, {})
        return hz

    t0 = jnp.zeros(len(PEAK_PATHS))
    J = np.asarray(jax.jit(jax.jacfwd(peaks))(t0))
    g = np.asarray(jax.jit(jax.grad(lambda t: peaks(t)[row]))(t0))
    f = jax.jit(peaks)

    def central(i):
        e = lambda d: np.asarray(f(t0.at[i].add(d)))
        return (-e(2 * h) + 8 * e(h) - 8 * e(-h) + e(-2 * h)) / (12 * h)

    fd = np.stack([central(i) for i in range(len(PEAK_PATHS))], axis=1)
    return np.asarray(f(t0)), J, g, fd


def damped_dict(kxx=KXX, kyy=KYY, c=DAMPING):
    d = small_model_dict(kxx=kxx, kyy=kyy)
    for b in d["bearing"]:
        b["cxx"] = c
        b["cyy"] = c
    return d


@pytest.fixture(scope="module")
def rotor():
    return rj.rotor_from_dict(damped_dict())


def peaks_of(rotor, of="major", hz=(8.4, 11.4), amplitudes=False):
    ms = [
        rid.response_peak(h, 0.01, unbalance=UNBALANCE, probe=1.2, of=of, window_hz=w, name=f"peak {k + 1}")
        for k, (h, w) in enumerate(zip(hz, WINDOWS))
    ]
    if amplitudes:
        ms += [rid.peak_amplitude(m, 1e-4, 1e-6) for m in ms]
    lay = rid.layout(ms, rotor.n_dof)
    hz, amp, _pos, whirl = jax.jit(lambda r: rid.spectra(r, lay))(rotor)["peak"]
    return ms, lay, np.asarray(hz), np.asarray(amp), np.asarray(whirl)


def dense_curve(rotor, hz, of):
    """The run-up curve at the probe from numpy complex solves, one per speed in `hz`."""
    s = rj.assemble(rotor)
    M, C, G, K = (np.asarray(x) for x in (s.M, s.C, s.G, s.K))
    n1 = 2 * rotor.n_nodes
    node = int(np.argmin(np.abs(np.asarray(rotor.node_positions()) - 1.2)))
    U = np.zeros(rotor.n_dof, complex)
    U[2 * node] += 1e-3
    U[n1 + 2 * node] += -1j * 1e-3
    w = 2 * np.pi * np.asarray(hz)
    D = K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * (C[None] + w[:, None, None] * G[None])
    Q = np.linalg.solve(D, (w[:, None] ** 2 * U[None, :])[..., None])[..., 0]
    X, Y = Q[:, 2 * node], Q[:, n1 + 2 * node]
    if of == "x":
        return np.abs(X)
    if of == "y":
        return np.abs(Y)
    return np.abs(0.5 * (X + 1j * Y)) + np.abs(0.5 * np.conj(X - 1j * Y))


@pytest.mark.parametrize("of", ["major", "x"])
def test_peak_matches_dense_numpy_solve(rotor, of):
    """Each predicted peak against the maximum of the numpy response on a 1e-5 Hz grid over
    +-0.05 Hz around it (10001 speeds): within one grid step, and within 1e-8 Hz of the
    parabola through the dense maximum and its neighbours; the amplitude to 1e-9 relative.
    The locating grid alone is 0.0167 Hz coarse: the Newton refinement makes the difference."""
    _, _, hz, amp, whirl = peaks_of(rotor, of)
    assert np.all(np.isfinite(hz)) and 8.0 < hz[0] < 8.8 and 11.0 < hz[1] < 11.8, hz
    step = 1e-5
    for h, a in zip(hz, amp):
        grid = h + step * np.arange(-5000, 5001)
        curve = dense_curve(rotor, grid, of)
        k = int(np.argmax(curve))
        assert 0 < k < len(grid) - 1  # an interior maximum
        assert abs(h - grid[k]) <= step
        y0, y1, y2 = curve[k - 1 : k + 2]
        vertex = grid[k] + 0.5 * step * (y0 - y2) / (y0 - 2 * y1 + y2)
        assert abs(h - vertex) <= 1e-8, (h, vertex)
        assert a == pytest.approx(curve[k], rel=1e-9)
    if of == "major":
        assert whirl.tolist() == [-1, 1]  # the lower peak's orbit whirls backward


def test_peak_derivatives_match_central_differences(rotor):
    """d(peak hz)/d(ln value) and d(peak amplitude)/d(ln value) for kxx, kyy (both bearings
    each), the damping and the separator Id: jax.grad and jax.jacfwd agree with central
    differences to 1e-6 relative, entry by entry."""
    _ms, lay, hz0, amp0, _ = peaks_of(rotor, amplitudes=True)
    assert len(lay.peak_specs) == 2 and lay.peak_group == (0, 1, 0, 1)  # one solve per peak
    values, J, g0, fd = peak_derivatives(rotor, lay, 0)
    np.testing.assert_allclose(g0, J[0], rtol=1e-10, atol=0)
    np.testing.assert_allclose(values, np.concatenate([hz0, amp0]), rtol=1e-12)
    # 4-point central differences, h = 3e-3 ln units: truncation ~1e-11 relative; the round-off
    # of the refined peak (~1e-12 Hz) over h leaves the smallest entry, d(peak 1)/d ln c =
    # 4.2e-5 Hz, at 8.4e-8 relative (at h = 1e-4 with 2 points it was 2.9e-6). Every entry is
    # checked on its own: measured <= 8.4e-8 relative.
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=0)
    assert np.all(np.abs(J[:2, :2]) > 1e-3)  # both stiffnesses move the peaks
    assert np.all(J[:2, 2] != 0.0)  # damping moves them too (not a piecewise-constant grid index)
    # the amplitudes: d ln a / d ln c is about -1 (a damping-controlled resonance)
    assert np.all(J[2:, 2] / amp0 < -0.5), J[2:, 2] / amp0


def config_text(hz, windows, *, initial=(KXX * 1.3, KYY / 1.3), model="rotor.toml", extra=""):
    lines = [f'model = "{model}"', "[fit]", "starts = 1"]
    for k, (h, w) in enumerate(zip(hz, windows)):
        lines += [
            "[[measurement]]",
            f'name = "run-up peak {k + 1}"',
            'kind = "response_peak"',
            f"hz = {h!r}",
            "sigma_hz = 0.01",
            "probe = 1.2",
            f"window_hz = [{w[0]!r}, {w[1]!r}]",
            "unbalance = [{at = 1.2, kg_m = 1e-3, phase_deg = 0.0}]",
        ]
    lines.append(extra)
    for path, other, x0 in (
        ("bearing.lower.kxx", "bearing.upper.kxx", initial[0]),
        ("bearing.lower.kyy", "bearing.upper.kyy", initial[1]),
    ):
        lines += [
            "[[parameter]]",
            f'path = "{path}"',
            "lower = 1e6",
            "upper = 1e10",
            f"initial = {x0!r}",
            f'link = ["{other}"]',
        ]
    return "\n".join(lines) + "\n"


def test_synthetic_fit_recovers_stiffness(tmp_path, rotor):
    """Two run-up peaks of the true model (kxx 5e7, kyy 2e8 N/m), a fit started 30 % off in
    each stiffness through `rotorjax identify` and its TOML: both recovered to 1e-4
    relative (noiseless data: in practice ~1e-12)."""
    _, _, hz, _, _ = peaks_of(rotor)
    (tmp_path / "rotor.toml").write_text(model_toml(damped_dict(kxx=1e8, kyy=1e8)), encoding="utf-8")
    cfg = tmp_path / "peaks.toml"
    cfg.write_text(config_text([float(h) for h in hz], WINDOWS), encoding="utf-8")
    out = tmp_path / "fit.json"
    assert main(["identify", str(cfg), "--json", str(out), "--quiet"]) == 0
    doc = json.loads(out.read_text())
    assert doc["converged"] is True, doc["message"]
    assert doc["parameters"]["bearing.lower.kxx"]["value"] == pytest.approx(KXX, rel=1e-4)
    assert doc["parameters"]["bearing.lower.kyy"]["value"] == pytest.approx(KYY, rel=1e-4)
    for e, h in zip(doc["measurements"], hz):
        assert e["predicted_hz"] == pytest.approx(float(h), abs=1e-6)
        assert e["paired_mode"] == 1  # the only peak in each window
    assert doc["identifiability"]["poorly_determined"] == []


def test_synthetic_fit_with_amplitudes_recovers_damping(rotor):
    """Peak speeds and amplitudes (4 values) of the true model, three parameters: kxx, kyy
    and the bearing damping (all four c's linked), started 30 % off in stiffness and 2x off
    in damping: all recovered to 1e-4 relative."""
    _, _, hz, amp, _ = peaks_of(rotor)
    peaks = [
        rid.response_peak(float(h), 0.01, unbalance=UNBALANCE, probe=1.2, window_hz=w, name=f"peak {k + 1}")
        for k, (h, w) in enumerate(zip(hz, WINDOWS))
    ]
    ms = peaks + [rid.peak_amplitude(p, float(a), 0.01 * float(a)) for p, a in zip(peaks, amp)]
    params = (
        rid.Parameter("bearing.lower.kxx", 1e6, 1e10, "log", KXX * 1.3, link=("bearing.upper.kxx",)),
        rid.Parameter("bearing.lower.kyy", 1e6, 1e10, "log", KYY / 1.3, link=("bearing.upper.kyy",)),
        rid.Parameter(
            "bearing.lower.cxx",
            1e2,
            1e6,
            "log",
            DAMPING * 2.0,
            link=("bearing.upper.cxx", "bearing.lower.cyy", "bearing.upper.cyy"),
        ),
    )
    st = rid.Study(
        source="test",
        rotor=rotor,
        model="damped",
        measurements=tuple(ms),
        parameters=params,
        options=rid.FitOptions(),
        starts=1,
    )
    res = rid.identify(st, quiet=True)
    assert res.converged, res.message
    np.testing.assert_allclose(res.values, [KXX, KYY, DAMPING], rtol=1e-4)
    np.testing.assert_allclose(res.predicted, [m.hz for m in ms], rtol=1e-8)
    doc = rid.to_json(res)
    assert [e.get("unit") for e in doc["measurements"]] == [None, None, "m", "m"]
    assert [e["name"] for e in doc["measurements"]][2:] == ["peak 1 amplitude", "peak 2 amplitude"]
    assert "um" in rid.text(res)


GOOD = config_text([8.4, 11.4], WINDOWS)
BAD = [
    ("unbalance = [{at = 1.2, kg_m = 1e-3, phase_deg = 0.0}]\n", "", "measurement[0].unbalance", "missing"),
    ("unbalance = [{at = 1.2, kg_m = 1e-3, phase_deg = 0.0}]", "unbalance = []", "measurement[0].unbalance", "[]"),
    ("probe = 1.2", "probe = 2.5", "measurement[0].probe", "2.5 m is off the shaft"),
    ("probe = 1.2", "probe = 0.3", "measurement[0].probe", "0.3 m is not on a node"),
    ("probe = 1.2\n", "", "measurement[0].probe", "missing"),
    ("{at = 1.2, kg_m", "{at = 1.3, kg_m", "measurement[0].unbalance[0].at", "1.3"),
    ("kg_m = 1e-3", "kg_m = 0.0", "measurement[0].unbalance[0].kg_m", "0"),
    ("phase_deg = 0.0}", "phase = 0.0}", "measurement[0].unbalance[0]", "phase"),
    ("window_hz = [6.0, 10.0]", "window_hz = [9.0, 10.0]", "measurement[0].window_hz", "9"),
    ("window_hz = [6.0, 10.0]", "window_hz = [6.0]", "measurement[0].window_hz", "[6.0]"),
    ("probe = 1.2", 'probe = 1.2\nof = "z"', "measurement[0].of", "'z'"),
    ("probe = 1.2", "probe = 1.2\norder = 2.0", "measurement[0].order", "2.0"),
    ("probe = 1.2", 'probe = 1.2\nwhirl = "forward"', "measurement[0].whirl", "forward"),
    ("probe = 1.2", "probe = 1.2\nrpm = 100.0", "measurement[0].rpm", "100.0"),
    ("probe = 1.2", "probe = 1.2\namplitude = 1e-4", "measurement[0].sigma_amplitude", "missing"),
    ("probe = 1.2", "probe = 1.2\namplitude = -1e-4\nsigma_amplitude = 1e-6", "measurement[0].amplitude", "-0.0001"),
    (
        'kind = "response_peak"',
        'kind = "natural_frequency"',
        "measurement[0].probe",  # the first key of another kind (the kinds check keys in table order)
        'only for kind = "response_peak"',
    ),
]


@pytest.mark.parametrize("old,new,field,value", BAD)
def test_bad_response_peak_config_one_line(tmp_path, capsys, old, new, field, value):
    (tmp_path / "rotor.toml").write_text(model_toml(damped_dict()), encoding="utf-8")
    assert old in GOOD
    cfg = tmp_path / "bad.toml"
    cfg.write_text(GOOD.replace(old, new, 1), encoding="utf-8")
    assert_bad_config(cfg, capsys, field, value)


def test_good_response_peak_config_loads(tmp_path):
    (tmp_path / "rotor.toml").write_text(model_toml(damped_dict()), encoding="utf-8")
    cfg = tmp_path / "good.toml"
    cfg.write_text(GOOD, encoding="utf-8")
    s = rid.load_study(cfg)
    m = s.measurements[0]
    assert (m.kind, m.hz, m.probe, m.of, m.window_hz, m.unbalance) == (
        "response_peak",
        8.4,
        1.2,
        "major",
        (6.0, 10.0),
        ((1.2, 1e-3, 0.0),),
    )
    # the default window is hz x (1 -+ 0.25)
    s2 = rid.study_from_dict(
        __import__("tomllib").loads(GOOD.replace("window_hz = [6.0, 10.0]\n", "", 1)), source="g", base=tmp_path
    )
    assert s2.measurements[0].window_hz == pytest.approx((6.3, 10.5))
    # with an amplitude: two measurements, the speed and the amplitude
    s3 = rid.study_from_dict(
        __import__("tomllib").loads(
            GOOD.replace("probe = 1.2", "probe = 1.2\namplitude = 1e-4\nsigma_amplitude = 1e-6", 1)
        ),
        source="g",
        base=tmp_path,
    )
    assert [(m.kind, m.name, m.hz) for m in s3.measurements[:2]] == [
        ("response_peak", "run-up peak 1", 8.4),
        ("response_amplitude", "run-up peak 1 amplitude", 1e-4),
    ]
    assert s3.measurements[1].peak_hz == 8.4 and s3.measurements[1].sigma_hz == 1e-6 and len(s3.measurements) == 3


def test_no_peak_in_window_is_one_line(tmp_path, capsys):
    """A window with no peak of the starting model (15-30 Hz: the run-up is monotone
    there): exit 2 with one line naming the measurement and the window."""
    (tmp_path / "rotor.toml").write_text(model_toml(damped_dict()), encoding="utf-8")
    cfg = tmp_path / "nopeak.toml"
    cfg.write_text(config_text([20.0], [(15.0, 30.0)]), encoding="utf-8")
    assert main(["identify", str(cfg), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "run-up peak 1" in err and "no peak" in err and "15..30 Hz" in err and "window_hz" in err, err


def test_undamped_model_is_one_line(tmp_path, capsys):
    """No bearing damping: the run-up peaks are infinite; exit 2 naming the measurement."""
    (tmp_path / "rotor.toml").write_text(model_toml(small_model_dict()), encoding="utf-8")
    cfg = tmp_path / "undamped.toml"
    cfg.write_text(GOOD, encoding="utf-8")
    assert main(["identify", str(cfg), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "run-up peak 1" in err and "no damping" in err and "critical_speed" in err, err


def test_python_api_errors(rotor):
    with pytest.raises(rj.RotorjaxError, match="unbalance: at least one"):
        rid.response_peak(8.4, 0.01, unbalance=[], probe=1.2)
    with pytest.raises(ValueError, match=r"unbalance\[0\]\.kg_m: .*-1"):
        rid.response_peak(8.4, 0.01, unbalance=[(1.2, -1.0)], probe=1.2)
    with pytest.raises(ValueError, match="window_hz: must satisfy"):
        rid.response_peak(8.4, 0.01, unbalance=UNBALANCE, probe=1.2, window_hz=(9.0, 12.0))
    with pytest.raises(ValueError, match="of: must be one of"):
        rid.response_peak(8.4, 0.01, unbalance=UNBALANCE, probe=1.2, of="z")
    off = rid.response_peak(8.4, 0.01, unbalance=UNBALANCE, probe=5.0, name="far")
    param = rid.parameterise([rid.Parameter("bearing.lower.kxx", 1e6, 1e10)], rotor)
    with pytest.raises(rj.RotorjaxError, match=r"'far': probe: 5\.0 m is off the shaft"):
        rid.make_problem(rotor, param, [off])


# ---------------------------------------------------------------------------------------
def test_degenerate_pair_is_paired_one_to_one():
    """Isotropic rotor at rest: every frequency is an x/y pair. Two measurements near the
    first pair, no `mode`: one pairs with the first pair, the other with the next one (not
    both with the same pair); naming modes 1 and 2 still puts both on the first pair; a
    named mode 1 takes the whole first pair from the automatic pairing."""
    rotor = rj.rotor_from_dict(small_model_dict(kxx=1e8, kyy=1e8))
    f = np.asarray(rj.modes(rotor, 0.0, count=4).frequency_hz)
    assert f[0] == pytest.approx(f[1], rel=1e-9) and f[2] > 1.5 * f[0]

    def positions(ms):
        lay = rid.layout(ms, rotor.n_dof)
        _, start = rid.pair(rid.spectra(rotor, lay), ms, lay)
        return start

    a = rid.natural_frequency(f[0] * 0.99, 0.01, name="a")
    b = rid.natural_frequency(f[0] * 1.02, 0.01, name="b")
    pa, pb = positions([a, b])
    assert {pa // 2, pb // 2} == {0, 1}, (pa, pb)  # pair 1 and pair 2, one each
    assert pa // 2 == 0  # the nearer measurement keeps the first pair
    named = [
        rid.natural_frequency(f[0] * 0.99, 0.01, mode=1, name="a"),
        rid.natural_frequency(f[0] * 1.02, 0.01, mode=2, name="b"),
    ]
    assert positions(named) == (0, 1)
    mixed = [rid.natural_frequency(f[0] * 0.99, 0.01, mode=1, name="a"), b]
    assert positions(mixed)[1] // 2 == 1
    with pytest.raises(rid.PairingError, match="mode 1 is already named"):
        positions(
            [rid.natural_frequency(f[0], 0.01, mode=1, name="a"), rid.natural_frequency(f[0], 0.01, mode=1, name="b")]
        )
