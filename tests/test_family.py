"""The family of acceptable fits (`rotorjax.identify._family`): where one natural frequency is
fitted by two bearing stiffnesses, the exact fits form a curve; the reported ranges must agree
with a brute-force scan of the same model over a dense grid (an independent search), the
report must not depend on where the multi-start stopped, and a determined problem reports no
family."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax.identify as rid
from rotorjax.identify._config import ConfigError
from rotorjax.identify._family import FAMILY_GRID

jax.config.update("jax_enable_x64", True)

LOW, HIGH = 1e6, 1e10


def _study(**fit):
    return rid.study_from_dict(
        {
            "model": "acww1000",
            "fit": {"starts": 4, "candidates": 32, **fit},
            "measurement": [{"kind": "natural_frequency", "hz": 9.0, "sigma_hz": 0.05, "mode": 1}],
            "parameter": [
                {"path": "bearing.lower.kxx", "link": ["bearing.lower.kyy"], "lower": LOW, "upper": HIGH},
                {"path": "bearing.upper.kxx", "link": ["bearing.upper.kyy"], "lower": LOW, "upper": HIGH},
            ],
        }
    )


@pytest.fixture(scope="module")
def result():
    return rid.identify(_study(), quiet=True)


def test_one_frequency_two_stiffnesses_is_a_family(result):
    fam = result.family
    assert result.converged
    assert fam is not None
    assert fam.free_directions == 1  # 2 parameters, 1 datum
    assert "directions free" in result.message and "one member of a family" in result.message
    explored = [r for r in fam.readings if r.explored]
    assert len(explored) >= 1
    assert not fam.determined.any()


def test_ranges_agree_with_a_dense_scan(result):
    """The acceptable set on a 161 x 161 grid over the bounds (log scale), the same model and
    the same acceptance (chi-square <= threshold; accept_sigma), is the reference: each reported
    range lies inside the scan's projection (up to a scan cell) and reaches it to within one of
    the family's grid steps."""
    prob = result.problem
    param = prob.parameterisation
    data = prob.data(result.pairing)
    n = 161
    g = np.linspace(np.log(LOW), np.log(HIGH), n)
    Z = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    res = jax.jit(jax.vmap(lambda z: prob.full_model.residuals_u(param.u_from_natural(z), data)))
    R = np.asarray(res(jnp.asarray(Z)))
    ok = np.all(np.isfinite(R), axis=1) & (np.sum(R**2, axis=1) <= result.threshold)
    ok &= np.all(np.abs(R[:, : prob.n_data]) <= result.study.accept_sigma, axis=1)
    assert ok.sum() > 10  # a curve across the grid, not a point
    step = (np.log(HIGH) - np.log(LOW)) / FAMILY_GRID
    cell = g[1] - g[0]
    reading = next(r for r in result.family.readings if r.explored)
    for i in range(2):
        scan_lo, scan_hi = Z[ok, i].min(), Z[ok, i].max()
        lo, hi = np.log(reading.lower[i]), np.log(reading.upper[i])
        assert lo >= scan_lo - cell and hi <= scan_hi + cell, (i, lo, hi, scan_lo, scan_hi)
        assert lo <= scan_lo + step + cell and hi >= scan_hi - step - cell, (i, lo, hi, scan_lo, scan_hi)
        # and the walk went somewhere: at least two grid steps of range along each parameter
        assert hi - lo >= 2 * step


def test_report_does_not_depend_on_the_starts(result):
    other = rid.identify(_study(starts=3, candidates=16, seed=7), quiet=True)
    a, b = result.family, other.family
    assert b is not None
    ka = [r.key for r in a.readings if r.explored]
    kb = [r.key for r in b.readings if r.explored]
    assert ka == kb
    step = (np.log(HIGH) - np.log(LOW)) / FAMILY_GRID
    for ra, rb in zip([r for r in a.readings if r.explored], [r for r in b.readings if r.explored]):
        assert np.array_equal(ra.determined, rb.determined)
        assert np.all(np.abs(np.log(ra.lower) - np.log(rb.lower)) <= step + 1e-9)
        assert np.all(np.abs(np.log(ra.upper) - np.log(rb.upper)) <= step + 1e-9)


def test_report_and_json_say_family_not_count(result):
    from rotorjax.identify._report import text, to_json

    t = text(result)
    assert "What the data determine: 1 of 2 directions are free" in t
    assert "the data admit" not in t
    assert "NOT determined" in t
    doc = to_json(result)
    fam = doc["family"]
    assert fam["free_directions"] == 1
    assert set(fam["determined"]) == {"bearing.lower.kxx", "bearing.upper.kxx"}
    r = fam["readings"][0]
    lo, hi = r["range"]["bearing.lower.kxx"]
    assert LOW <= lo < hi <= HIGH


def test_determined_problem_has_no_family():
    study = rid.study_from_dict(
        {
            "model": "acww1000",
            "fit": {"starts": 1},
            "measurement": [{"kind": "natural_frequency", "hz": 9.805155, "sigma_hz": 0.01, "mode": 1}],
            "parameter": [
                {
                    "path": "bearing.lower.kxx",
                    "link": ["bearing.lower.kyy"],
                    "lower": 1e6,
                    "upper": 1e10,
                    "initial": 3e7,
                }
            ],
        }
    )
    out = rid.identify(study, quiet=True)
    assert out.converged and out.family is None
    assert "directions free" not in out.message


def test_family_switch_and_its_error():
    out = rid.identify(_study(family=False), quiet=True)
    assert out.family is None
    # free directions and the family off: never a count of "solutions" the data admit
    assert "the data admit" not in out.message
    if sum(s["acceptable"] for s in out.solutions) > 1:
        assert "family was not explored" in out.message
    with pytest.raises(ConfigError, match=r"fit\.family: expected true or false, got 'yes'"):
        _study(family="yes")
