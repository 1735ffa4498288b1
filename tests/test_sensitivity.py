"""`rotorjax.sensitivity` against central finite differences of the public analyses.

Every derivative (modes at 0 and 1800 rpm, and the 1X critical speeds below 10000 rpm) of the
ACWW model is compared with a 4-point central difference of `rotorjax.modes` /
`rotorjax.critical_speeds` on models rebuilt by `rotorjax.replace_values` with concrete values
(relative step 1e-3: truncation ~1e-12, eigensolver noise ~1e-10 of the output; measured
worst agreement 2e-7 relative).
"""

import numpy as np
import pytest

import rotorjax as rj

H = 1e-3  # relative step
PATHS = (
    "bearing.lower.kxx",
    "bearing.lower.kyy",
    "bearing.upper.kxx",
    "disk.separator.mass",
    "disk.separator.Id",
    "disk.separator.Ip",
    "disk.coupling.Id",
    "shaft.0.od",
    "shaft.0.id",  # 0: solid shaft
    "shaft.0.length",
    "material.steel.E",
    "material.steel.rho",
    "bearing.lower.cxx",  # 0: undamped
)
#: step for the values that are 0 in the model (no relative step exists)
ABSOLUTE_STEP = {"shaft.0.id": 1e-4, "bearing.lower.cxx": 1e3}  # f is even in both: no truncation
#: a realistic size of those values, to judge their derivatives (m, N s/m)
ZERO_SCALE = {"shaft.0.id": 0.035, "bearing.lower.cxx": 1e3}
MAX_RPM = 10000.0
SPEEDS = (0.0, 1800.0)


def outputs(rotor, values, rpm, n_crit):
    """Frequencies (Hz) of the 6 lowest modes at rpm and the n_crit lowest critical speeds
    (rpm) of the model with `values` replaced (full model: independent of any reduction)."""
    r = rj.replace_values(rotor, values)
    f = rj.modes(r, rpm, count=6, reduction="full").frequency_hz
    c = rj.critical_speeds(r, reduction="full").rpm[:n_crit]
    return np.concatenate([np.asarray(f), np.asarray(c)])


def central(rotor, paths, p0, rpm, n_crit, step):
    """4-point central difference of `outputs` when all `paths` take the value p0 + d."""
    g = lambda d: outputs(rotor, {p: p0 + d for p in paths}, rpm, n_crit)
    return (8 * (g(step) - g(-step)) - (g(2 * step) - g(-2 * step))) / (12 * step)


def check(D, F, out, scale, label):
    """Relative agreement per entry; entries below 1e-3 of the output per unit relative change
    of the value (|d ln f / d ln p| < 1e-3, i.e. ~0) are compared against that floor."""
    floor = np.maximum(np.abs(F), 1e-3 * np.abs(out) / scale)
    err = np.abs(D - F) / floor
    assert np.all(np.isfinite(D))
    assert err.max() < 1e-6, (label, err.max(), D, F)
    return err.max()


@pytest.fixture(scope="module")
def sens(acww):
    out = {}
    for rpm in SPEEDS:
        s = rj.sensitivity(acww, rpm, count=6, paths=PATHS, max_rpm=MAX_RPM)
        assert s.paths == PATHS and s.solver == "isotropic"
        out[rpm] = s
    return out


@pytest.fixture(scope="module")
def finite_differences(acww, sens):
    """{rpm: (outputs, {path: FD column}, {kxx/kyy path: FD column of the linked pair})}."""
    res = {}
    for rpm, s in sens.items():
        n_crit = int(np.sum(np.asarray(s.critical_valid)))
        out = outputs(acww, {}, rpm, n_crit)
        cols, linked = {}, {}
        for p in PATHS:
            p0 = float(rj.get_value(acww, p))
            step = H * p0 if p0 != 0 else ABSOLUTE_STEP[p]
            cols[p] = central(acww, [p], p0, rpm, n_crit, step)
            if p.endswith((".kxx", ".kyy")):
                b = p.rsplit(".", 1)[0]
                linked[p] = central(acww, [b + ".kxx", b + ".kyy"], p0, rpm, n_crit, step)
        res[rpm] = (out, cols, linked)
    return res


def stacked(s):
    n_crit = int(np.sum(np.asarray(s.critical_valid)))
    return np.concatenate([np.asarray(s.derivative), np.asarray(s.critical_derivative)[:n_crit]], axis=0)


def test_values_frequencies_and_critical_speeds(acww, sens):
    for rpm, s in sens.items():
        np.testing.assert_array_equal(s.values, [float(rj.get_value(acww, p)) for p in PATHS])
        m = rj.modes(acww, rpm, count=6, reduction="full")
        np.testing.assert_allclose(s.frequency_hz, m.frequency_hz, rtol=1e-12)
        np.testing.assert_array_equal(s.whirl, m.whirl)
        c = rj.critical_speeds(acww, max_rpm=MAX_RPM, reduction="full")
        np.testing.assert_array_equal(s.critical_valid, c.valid)
        v = np.asarray(c.valid)
        assert v.sum() == 4  # 515, 689, 1910, 8556 rpm
        np.testing.assert_allclose(np.asarray(s.critical_rpm)[v], np.asarray(c.rpm)[v], rtol=1e-12)
        np.testing.assert_array_equal(np.asarray(s.critical_whirl)[v], np.asarray(c.whirl)[v])
        # invalid critical speeds carry no derivative; nothing is NaN
        assert np.all(np.asarray(s.critical_derivative)[~v] == 0)
        assert np.all(np.isfinite(np.asarray(s.critical_derivative))) and np.all(np.isfinite(np.asarray(s.derivative)))
        assert s.derivative.shape == s.normalised.shape == (6, len(PATHS))


@pytest.mark.parametrize("rpm", SPEEDS)
def test_derivatives_match_finite_differences(acww, sens, finite_differences, rpm):
    s = sens[rpm]
    D = stacked(s)
    out, cols, linked = finite_differences[rpm]
    worst = {}
    for j, p in enumerate(PATHS):
        p0 = float(rj.get_value(acww, p))
        scale = abs(p0) if p0 != 0 else ZERO_SCALE[p]
        if p in linked:
            # isotropic model: d/dkxx alone is that of the circular whirl modes, exactly half
            # the derivative along kxx = kyy (both planes stiffen)
            worst[p] = check(D[:, j], 0.5 * linked[p], out, scale, p)
            if rpm > 0:  # spinning: the modes are simple and kxx alone is differentiable as is
                worst[p + " alone"] = check(D[:, j], cols[p], out, scale, p + " alone")
            else:  # at rest the pair splits under kxx alone: only the critical speeds are simple
                worst[p + " alone"] = check(D[6:, j], cols[p][6:], out[6:], scale, p + " alone")
        else:
            worst[p] = check(D[:, j], cols[p], out, scale, p)
    print(rpm, {k: f"{v:.1e}" for k, v in worst.items()})
    # the comparison is not vacuous: every non-zero value moves some output by > 1e-3 per
    # unit relative change
    norm = np.abs(np.concatenate([np.asarray(s.normalised), np.asarray(s.critical_normalised)[: D.shape[0] - 6]]))
    for j, p in enumerate(PATHS):
        if float(rj.get_value(acww, p)) != 0:
            assert norm[:, j].max() > 1e-2, p


def test_zero_and_exactly_zero_derivatives(sens, finite_differences):
    j_id, j_c, j_ip = PATHS.index("shaft.0.id"), PATHS.index("bearing.lower.cxx"), PATHS.index("disk.separator.Ip")
    for rpm, s in sens.items():
        D = stacked(s)
        out, cols, _ = finite_differences[rpm]
        # f is even in id (A, I depend on id^2, id^4) and in c (undamped frequencies): d/dp = 0
        assert np.all(D[:, j_id] == 0) and np.all(D[:, j_c] == 0)
        assert np.max(np.abs(cols["shaft.0.id"]) * ZERO_SCALE["shaft.0.id"] / out) < 1e-9
        assert np.max(np.abs(cols["bearing.lower.cxx"]) * ZERO_SCALE["bearing.lower.cxx"] / out) < 1e-9
        # value 0: normalised is 0 by definition (only the derivative is meaningful)
        n, cn = np.asarray(s.normalised), np.asarray(s.critical_normalised)
        assert np.all(n[:, j_id] == 0) and np.all(cn[:, j_c] == 0)
    # Ip does nothing at rest, and moves every mode when spinning
    assert np.all(np.asarray(sens[0.0].derivative)[:, j_ip] == 0)
    assert np.all(np.abs(np.asarray(sens[1800.0].normalised)[:, j_ip]) > 1e-5)


def test_normalised_is_relative_derivative(sens):
    for s in sens.values():
        p, f, d = np.asarray(s.values), np.asarray(s.frequency_hz), np.asarray(s.derivative)
        expect = np.where(p != 0, d * p[None, :] / f[:, None], 0.0)
        np.testing.assert_allclose(s.normalised, expect, rtol=1e-13, atol=0)
        v = np.asarray(s.critical_valid)
        c, dc = np.asarray(s.critical_rpm)[v], np.asarray(s.critical_derivative)[v]
        np.testing.assert_allclose(
            np.asarray(s.critical_normalised)[v], np.where(p != 0, dc * p[None, :] / c[:, None], 0.0), rtol=1e-13
        )


def test_ranked(sens):
    s = sens[1800.0]
    n, d = np.asarray(s.normalised), np.asarray(s.derivative)
    for mode in range(6):
        rows = s.ranked(mode)
        assert [r[0] for r in rows[:11]] == [PATHS[j] for j in np.argsort(-np.abs(n[mode]), kind="stable")[:11]]
        mags = [abs(r[1]) for r in rows if r[1] is not None]
        assert mags == sorted(mags, reverse=True) and len(mags) == 11
        # the two zero-valued paths come last, without a normalised value
        assert {r[0] for r in rows[11:]} == {"shaft.0.id", "bearing.lower.cxx"} and all(r[1] is None for r in rows[11:])
        for path, norm, der in rows:
            j = PATHS.index(path)
            assert der == d[mode, j] and (norm is None or norm == n[mode, j])
        assert s.ranked(mode, top=3) == rows[:3]
    # the separator's Id dominates the first (backward, conical) mode's frequency
    assert s.ranked(0)[0][0] in ("disk.separator.Id", "disk.separator.Ip", "shaft.0.od")
    crit = s.ranked(0, critical_speed=True)
    cn = np.asarray(s.critical_normalised)[0]
    assert [abs(r[1]) for r in crit if r[1] is not None] == sorted(np.abs(cn[np.asarray(s.values) != 0]), reverse=True)


def test_default_paths_cover_every_value(acww, sens):
    s = rj.sensitivity(acww, 1800.0, count=2)
    assert s.paths == tuple(rj.value_paths(acww))
    assert s.derivative.shape == (2, len(s.paths)) and np.all(np.isfinite(np.asarray(s.derivative)))
    # the same derivatives as the subset run on the shared paths
    sub = sens[1800.0]
    for k, p in enumerate(sub.paths):
        np.testing.assert_allclose(s.derivative[:, s.paths.index(p)], sub.derivative[:2, k], rtol=1e-12, atol=1e-300)
    # Rayleigh beam: Poisson's ratio does not enter
    assert np.all(np.asarray(s.derivative)[:, s.paths.index("material.steel.nu")] == 0)


def test_bad_input(acww):
    with pytest.raises(rj.ModelError, match=r"path: 'disk\.nothing\.mass': no disk 'nothing'"):
        rj.sensitivity(acww, 0.0, paths=["disk.nothing.mass"])
    with pytest.raises(rj.AnalysisError, match="rpm: speeds must be finite"):
        rj.sensitivity(acww, float("nan"))
    with pytest.raises(rj.AnalysisError, match="count: must be an integer"):
        rj.sensitivity(acww, 0.0, count=0)
