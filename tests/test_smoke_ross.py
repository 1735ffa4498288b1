"""ROSS 3.1.0 agreement on the ACWW trial geometry (numbers obtained with
ROSS's run_modal / run_critical_speed on the same model: 24 elements, bearings 1e8 N/m at
0.15 m and 0.45 m, E 2.1e11, rho 7850, nu 0.3), printed to 7 significant digits: measured agreement
9.7e-9 at rest, 7.6e-8 at 1800 rpm (the printed digits), 3.3e-8 Timoshenko, critical speeds 0.0023
rpm (printed to 0.01 rpm). tests/test_ross_reference.py compares the full-precision ROSS data."""

import numpy as np
import pytest

import rotorjax as rj

REST = [9.805155, 9.805155, 41.608815, 41.608815, 160.974340, 160.974340]
AT_1800 = [
    (6.071847, "backward"),
    (13.909516, "forward"),
    (32.171083, "backward"),
    (61.252881, "forward"),
    (157.1835, "backward"),
    (164.7010, "forward"),
]


@pytest.mark.parametrize("solver", ["isotropic", "hermitian", "general"])
def test_rayleigh_matches_ross(acww, solver):
    m0 = rj.modes(acww, 0.0, solver=solver)
    np.testing.assert_allclose(m0.frequency_hz, REST, rtol=1e-7)
    m = rj.modes(acww, 1800.0, solver=solver)
    # ROSS printed 7 significant digits for the higher modes: compare at that resolution
    np.testing.assert_allclose(m.frequency_hz, [f for f, _ in AT_1800], rtol=8e-7)
    assert m.whirl_labels() == [w for _, w in AT_1800]


def test_critical_speeds_match_ross(acww):
    c = rj.critical_speeds(acww, max_rpm=2000.0)
    got = c.listed()
    np.testing.assert_allclose([r for r, _ in got], [514.93, 689.31, 1909.58], atol=0.005)
    assert [w for _, w in got] == ["backward", "forward", "backward"]


def test_timoshenko_matches_ross(acww):
    t = acww.replace(beam="timoshenko")
    m = rj.modes(t, 1800.0, count=4)
    np.testing.assert_allclose(m.frequency_hz, [6.051339, 13.836817, 31.942795, 61.079698], rtol=4e-7)
