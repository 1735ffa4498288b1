"""Global search of the identification: the space-filling screen, clustering of optima into
solutions, the x/y mirror twin, the chi-square acceptance, and recovery from seeded synthetic
problems with the default settings (a sample of benchmarks/identify_suite.py)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.stats

import rotorjax.identify as rid
from rotorjax.cli import main
from rotorjax.identify._solutions import mirror_permutation

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import identify_suite as suite  # noqa: E402

SIX = ROOT / "identify" / "six_parameter_anisotropic.toml"
SIX_TRUTH = {
    "bearing.upper.kxx": 5e7,
    "bearing.upper.kyy": 2e7,
    "bearing.lower.kxx": 2e8,
    "bearing.lower.kyy": 8e7,
    "disk.separator.Id": 18.5,
    "disk.separator.Ip": 26.0,
}
MIRROR = {"kxx": "kyy", "kyy": "kxx"}


def test_latin_hypercube_strata_and_bounds():
    n, dim = 97, 5
    x = rid.latin_hypercube(n, dim, seed=3)
    assert x.shape == (n, dim) and np.all((x > 0) & (x < 1))
    for j in range(dim):  # each coordinate hits each of the n strata exactly once
        assert sorted(np.floor(x[:, j] * n).astype(int)) == list(range(n))
    u = rid.design_u(n, dim, seed=3)
    q = 1 / (1 + np.exp(-u))
    assert np.all((q >= rid.EDGE - 1e-12) & (q <= 1 - rid.EDGE + 1e-12))


@pytest.mark.parametrize("dof", [1, 2, 6, 30, 500, 2000])
@pytest.mark.parametrize("p", [0.5, 0.95, 0.99])
def test_chi2_quantile_matches_scipy(p, dof):
    assert rid.chi2_quantile(p, dof) == pytest.approx(scipy.stats.chi2.ppf(p, dof), rel=1e-9)


def test_cluster_merges_a_flat_valley_and_separates_twins():
    # residuals see only z0 - z1: points along z0 = z1 are one solution, (1, -1) is another
    J = np.array([[10.0, -10.0]])
    z = np.array([[0.0, 0.0], [3.0, 3.0], [1.0, -1.0], [1.0 + 1e-9, -1.0]])
    groups = rid.cluster(z, np.array([0.0, 0.0, 1.0, 1.0]), [J] * 4, scales=np.ones(2))
    assert groups == [[0, 1], [2, 3]]
    # failed starts (infinite loss) are never a solution
    assert rid.cluster(z[:2], np.array([np.inf, 0.0]), [J] * 2, scales=np.ones(2)) == [[1]]


def test_mirror_permutation():
    study = rid.load_study(SIX)
    param = rid.parameterise(study.parameters, study.rotor)
    assert list(mirror_permutation(param)) == [1, 0, 3, 2, 4, 5]
    # kxx linked to kyy (isotropic): the mirror moves nothing
    iso = (rid.Parameter("bearing.upper.kxx", 1e6, 1e10, link=("bearing.upper.kyy",)),)
    assert mirror_permutation(rid.parameterise(iso, study.rotor)) is None
    # a fitted kxx without its kyy has no image
    half = (rid.Parameter("bearing.upper.kxx", 1e6, 1e10),)
    assert mirror_permutation(rid.parameterise(half, study.rotor)) is None


def test_six_parameter_study_recovers_truth_and_lists_its_mirror(tmp_path, capsys):
    """The shipped study with default [fit]: a local fit from the model's values ends at a
    false minimum; the global search recovers the truth or its x/y mirror to 1e-4 and lists
    the other twin, naming the mirror."""
    out = tmp_path / "six.json"
    assert main(["identify", str(SIX), "--json", str(out), "--quiet"]) == 0
    report = capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert doc["converged"] is True
    best = {p: v["value"] for p, v in doc["parameters"].items()}
    mirror = {
        p.rsplit(".", 1)[0] + "." + MIRROR.get(p.rsplit(".", 1)[1], p.rsplit(".", 1)[1]): v for p, v in best.items()
    }
    err = lambda x: max(abs(x[p] / SIX_TRUTH[p] - 1) for p in SIX_TRUTH)
    assert min(err(best), err(mirror)) < 1e-4, best
    sols = doc["solutions"]
    assert len(sols) == 2 and sols[0]["parameters"] == best
    assert err({p: sols[1]["parameters"][p] for p in SIX_TRUTH}) < 1e-4 or err(best) < 1e-4
    assert "x/y mirror" in sols[1]["note"] and sols[1]["converged"]
    assert abs(sols[1]["loss"] - sols[0]["loss"]) < 1e-6
    # never "determined" while another acceptable solution exists
    assert "NOT determined" in report and "admit 2" in report
    assert "every parameter is determined" not in report


@pytest.mark.parametrize("seed", [1, 3, 6])
def test_suite_sample_recovered_by_default_settings(seed):
    """Seeded problems of benchmarks/identify_suite.py (critical speeds with rest
    frequencies, isotropic; automatic pairing while spinning; anisotropic six parameters):
    the default global search recovers the truth or its listed mirror to 1e-4."""
    family, study, truth = suite.make(seed)
    res = rid.identify(study, quiet=True)
    ok, err = suite.recovered(res, truth)
    assert ok, (family, err, res.message)
    assert res.converged


def test_creeping_starts_are_abandoned_only_in_a_global_search():
    """Rosenbrock's valley, r(u) = (100 (u1 - u0^2), 1 - u0, 1): Levenberg-Marquardt creeps
    along it for 90 iterations to the minimum loss 1. Beside a reference loss of 0 from an
    earlier round, and with a finite acceptable loss (a global search), both starts give up once
    their pace would need more than `ABANDON_PACE` iterations to reach it (reason 8, not
    converged, after at least `ABANDON_AFTER` iterations). With no reference the batch's best
    start is never abandoned; with no acceptable loss (a plain multi-start `fit`) nothing is,
    and both starts reach the minimum."""
    import dataclasses

    import jax.numpy as jnp

    def residuals(u, a):
        return jnp.stack([a * (u[1] - u[0] ** 2), 1.0 - u[0], jnp.asarray(1.0)])

    u0 = jnp.asarray([[-1.2, 1.0], [-2.0, 3.0]])
    a = jnp.full(2, 100.0)
    search = dataclasses.replace(rid.FitOptions(), quiet=True, max_iterations=500, acceptable_loss=0.5)
    res = rid.fit(residuals, u0, a, 3, options=search, reference_loss=0.0)
    assert np.all(np.asarray(res.reason) == 8), res.reason
    assert np.all(np.asarray(res.iterations) >= rid.ABANDON_AFTER) and np.all(np.asarray(res.loss) > 1.0 + 1e-3)
    res = rid.fit(residuals, u0, a, 3, options=search)
    assert int(np.asarray(res.reason)[int(np.argmin(np.asarray(res.loss)))]) in rid.CONVERGED_REASONS
    plain = dataclasses.replace(search, acceptable_loss=float("inf"))
    res = rid.fit(residuals, u0, a, 3, options=plain, reference_loss=0.0)
    assert np.all(np.isin(np.asarray(res.reason), rid.CONVERGED_REASONS)), res.reason
    np.testing.assert_allclose(np.asarray(res.loss), 1.0, rtol=1e-9)
    assert np.all(np.asarray(res.iterations) > 60)


def test_fit_basis_is_full_where_the_full_model_is_cheaper():
    """Critical speeds and natural frequencies at rest of an undamped rotor are fitted on the
    full model (its pencil is one of the model's size; a rebuilt basis needs that very solve);
    spinning natural frequencies, and rest frequencies of a damped rotor (the general path has
    no real pencil at rest), on a reduced basis."""
    import rotorjax as rj
    from rotorjax.model import replace_values

    aniso = replace_values(rj.examples.acww1000(), {"bearing.upper.kxx": 3e7})
    damped = replace_values(aniso, {"bearing.upper.cxx": 1e3})
    assert (aniso.structure, damped.structure) == ("hermitian", "general")
    rest = [rid.natural_frequency(9.8, 0.1, rpm=0.0), rid.natural_frequency(41.0, 0.1, rpm=0.0)]
    crit = [rid.critical_speed(11.0, 0.1, whirl="forward")]
    spin = [rid.natural_frequency(13.9, 0.1, rpm=1800.0)]
    basis = lambda r, ms: rid.fit_basis(r, rid.layout(ms, r.n_dof))
    assert basis(aniso, rest) == "full" and basis(aniso, crit) == "full" and basis(aniso, rest + crit) == "full"
    assert isinstance(basis(aniso, rest + spin), int)
    assert isinstance(basis(damped, rest), int)
