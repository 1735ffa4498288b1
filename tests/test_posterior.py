"""The posterior (`rotorjax.identify.posterior`): against the Laplace approximation where it
holds, the prior reproduced without data (the log-Jacobian), an underdetermined pair, the
[posterior] table and prior errors as one line, the --posterior command, and the log density's
gradient. Small chains: every test runs a few hundred draws."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_cli import one_line_error, run

import rotorjax.identify as rid
from rotorjax.identify import _posterior
from rotorjax.identify._posterior_report import CORNER_FILE, corner_plot

F1 = 9.805155  # Hz, the first natural frequency at rest of acww1000 (both bearings 1e8 N/m)
LOWER = {"path": "bearing.lower.kxx", "link": ["bearing.lower.kyy"], "lower": 1e6, "upper": 1e10, "initial": 3e7}
UPPER = {"path": "bearing.upper.kxx", "link": ["bearing.upper.kyy"], "lower": 1e6, "upper": 1e10, "initial": 3e7}


def study(sigma_hz, parameters=(LOWER,), **extra):
    return rid.study_from_dict(
        {
            "model": "acww1000",
            "fit": {"starts": 1},
            "measurement": [{"kind": "natural_frequency", "hz": F1, "sigma_hz": sigma_hz, "mode": 1}],
            "parameter": list(parameters),
            **extra,
        }
    )


def ks_uniform(z, lo, hi):
    """Kolmogorov-Smirnov distance of draws z from the uniform distribution on [lo, hi]."""
    x = np.sort((np.ravel(z) - lo) / (hi - lo))
    n = x.size
    return float(max(np.max(np.arange(1, n + 1) / n - x), np.max(x - np.arange(n) / n)))


@pytest.fixture(scope="module")
def narrow():
    s = study(0.01)
    ident = rid.identify(s, quiet=True)
    return s, ident, rid.posterior(s, ident, chains=2, warmup=150, samples=300, seed=1)


def test_narrow_sigma_matches_the_laplace_approximation(narrow):
    # sigma 0.01 Hz on 9.8 Hz: the frequency is linear in ln k over the posterior's width (0.7 %),
    # so the posterior of ln k is the Laplace Gaussian, mean at the fit, std `uncertainty.std`
    # (the identification's first-order std; `std_values` = k * that std). Monte Carlo error with
    # ESS >= 200: the median's std error is 1.25 / sqrt(ESS) = 0.09 std, a 5 % / 95 % quantile's
    # sqrt(0.05 * 0.95 / ESS) / pdf(1.645) = 0.15 std; tolerances of 0.35 / 0.45 std are > 3 errors.
    _, ident, post = narrow
    s = ident.uncertainty.std[0]
    z = np.log(ident.values[0])
    assert post.result in (rid.RESULTS.successful,), post.message
    assert post.ess[0] >= 200 and post.rhat[0] <= 1.01
    assert abs(np.log(post.median[0]) - z) < 0.35 * s
    lo, hi = np.log(post.interval_90[0])
    assert abs(lo - (z - _posterior.Z90 * s)) < 0.45 * s
    assert abs(hi - (z + _posterior.Z90 * s)) < 0.45 * s
    np.testing.assert_allclose(ident.std_values[0], ident.values[0] * s)
    assert post.determined[0] and post.divergences == 0
    # the predicted frequency: its band is the data's +-1.645 sigma, as the Laplace one
    assert abs(post.predicted_median[0] - F1) < 0.004
    width = post.predicted_interval_90[0, 1] - post.predicted_interval_90[0, 0]
    assert 2 * 1.2 * 0.01 < width < 2 * 2.1 * 0.01
    assert post.pairing_changed == 0 and post.pairings == 1


def test_reports(narrow, tmp_path):
    _, ident, post = narrow
    doc = rid.to_json(ident, post)["posterior"]
    path = "bearing.lower.kxx"
    for key in ("sampler", "chains", "samples", "median", "interval_90", "determined", "rhat", "ess", "divergences"):
        assert key in doc
    assert doc["sampler"] == "nuts" and doc["chains"] == 2 and len(doc["samples"][path]) == 600
    assert doc["determined"][path] is True and doc["divergences"] == 0
    json.dumps(doc)
    text = rid.text(ident, post)
    assert "Posterior (numpyro" in text and "R-hat" in text and path in text
    figure = corner_plot(post, tmp_path / CORNER_FILE)
    assert (tmp_path / CORNER_FILE).stat().st_size > 1000 and figure.endswith(CORNER_FILE)


@pytest.mark.parametrize("jacobian", [True, False])
def test_without_data_the_samples_are_the_prior(monkeypatch, jacobian):
    # sigma 1e5 Hz: no information, so the draws of ln k must be uniform on [ln 1e6, ln 1e10].
    # KS distance: the 99.9 % critical value of n independent draws is 1.95 / sqrt(n); with
    # ESS >= 150 it is < 0.16, so 0.15 leaves a margin only for a correct sampler. Without the
    # log-Jacobian the density is flat in u (improper): the draws drift out to where the sigmoid
    # saturates and pile at the bounds, KS distance ~0.3 and more (the second case proves the
    # check can fail).
    if not jacobian:
        monkeypatch.setattr(_posterior, "_log_jacobian", lambda parameterisation, u: 0.0)
    s = study(1e5)
    # (tree depth 6, and 4 without the Jacobian: its flat density lets every tree grow to the limit)
    sizes = {"warmup": 150, "samples": 400, "max_tree_depth": 6}
    if not jacobian:
        sizes = {"warmup": 50, "samples": 200, "max_tree_depth": 4}
    post = rid.posterior(s, rid.identify(s, quiet=True), chains=2, seed=2, **sizes)
    d = ks_uniform(post.natural[..., 0], np.log(1e6), np.log(1e10))
    if jacobian:
        assert d < 0.15, (d, post.message)
        assert not post.determined[0]
        assert 0.7 < post.width_ratio[0] < 1.3
    else:
        assert d > 0.2, d


def test_underdetermined_pair_determines_one_combination():
    # one natural frequency (sigma 0.2 Hz, 2 %), two bearing stiffnesses within a decade: the
    # data fix the frequency (a combination of the two), neither stiffness alone. (With a
    # narrow sigma over four decades the ridge is a thin curve along which NUTS needs its
    # deepest trees: minutes, not a unit test.)
    narrow_bounds = {"lower": 3e7, "upper": 3e8, "initial": 5e7}
    s = study(0.2, (dict(LOWER, **narrow_bounds), dict(UPPER, **narrow_bounds)))
    ident = rid.identify(s, quiet=True)
    post = rid.posterior(s, ident, chains=2, warmup=150, samples=300, seed=3, max_tree_depth=8)
    assert not np.any(post.determined), post.width_ratio
    assert np.all(post.width_ratio > 0.3), post.width_ratio
    width = post.predicted_interval_90[0, 1] - post.predicted_interval_90[0, 0]
    assert width < 2 * 2.0 * 0.2, width  # the frequency is determined to the data's sigma
    assert post.correlation[0, 1] < -0.3, post.correlation  # a stiffer lower bearing wants a softer upper one


def test_log_density_jit_grad_against_finite_differences():
    s = study(0.05, (LOWER, dict(UPPER, prior="lognormal:1e8:1.0")))
    param = rid.parameterise(s.parameters, s.rotor)
    problem = rid.make_problem(s.rotor, param, s.measurements)
    f = jax.jit(rid.posterior_log_density(problem))
    g = jax.jit(jax.grad(rid.posterior_log_density(problem)))
    u = jnp.array([0.3, -0.4])
    h = 1e-5
    fd = np.array([(f(u.at[i].add(h)) - f(u.at[i].add(-h))) / (2 * h) for i in range(2)])
    np.testing.assert_allclose(np.asarray(g(u)), fd, rtol=1e-5, atol=1e-6)
    assert np.isfinite(float(f(u)))


@pytest.mark.parametrize(
    ("table", "expected"),
    [
        ({"posterior": {"chains": 0}}, "posterior.chains: must be an integer from 1 to 64, got 0"),
        ({"posterior": {"sampler": "metropolis"}}, "posterior.sampler: must be one of nuts, got 'metropolis'"),
        ({"posterior": {"warmup": 2.5}}, "posterior.warmup: must be an integer"),
        ({"posterior": {"thin": 2}}, "thin"),
        ({"posterior": 4}, "posterior: expected a table [posterior], got 4"),
    ],
)
def test_posterior_table_errors_are_one_line(table, expected):
    with pytest.raises(rid.ConfigError) as exc:
        study(0.01, **table)
    msg = str(exc.value)
    assert expected in msg and "\n" not in msg, msg


@pytest.mark.parametrize(
    ("prior", "expected"),
    [
        ("normal:1e8", "parameter[0].prior: must be 'uniform', 'normal:MEAN:STD'"),
        ("lognormal:-1:0.5", "got 'lognormal:-1:0.5'"),
        ("normal:1e8:0", "got 'normal:1e8:0'"),
        ("cauchy:1:1", "got 'cauchy:1:1'"),
    ],
)
def test_prior_errors_are_one_line(prior, expected):
    with pytest.raises(rid.ConfigError) as exc:
        study(0.01, (dict(LOWER, prior=prior),))
    assert expected in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(rid.ConfigError, match="prior_sigma or a non-uniform prior"):
        study(0.01, (dict(LOWER, prior="normal:1e8:1e7", prior_sigma=0.5),))


def test_posterior_options_parsed():
    s = study(0.01, posterior={"chains": 3, "warmup": 40, "samples": 50, "seed": 7})
    assert s.posterior == rid.PosteriorOptions(chains=3, warmup=40, samples=50, seed=7)
    assert study(0.01).posterior is None


def write_study(path, posterior=""):
    path.write_text(
        'model = "acww1000"\n[fit]\nstarts = 1\n'
        f'[[measurement]]\nkind = "natural_frequency"\nhz = {F1}\nsigma_hz = 0.01\nmode = 1\n'
        '[[parameter]]\npath = "bearing.lower.kxx"\nlink = ["bearing.lower.kyy"]\nlower = 1e6\nupper = 1e10\n'
        'initial = 3e7\nprior = "lognormal:1e8:2.0"\n' + posterior
    )
    return str(path)


def test_cli_bad_posterior_table_exits_2(capsys, tmp_path):
    cfg = write_study(tmp_path / "s.toml", "[posterior]\nsamples = -1\n")
    one_line_error(*run(capsys, "identify", cfg, "--quiet"), "posterior.samples: must be an integer")


def test_cli_posterior_json(capsys, tmp_path):
    cfg = write_study(tmp_path / "s.toml", "[posterior]\nchains = 2\nwarmup = 60\nsamples = 60\n")
    code, out, _ = run(capsys, "identify", cfg, "--quiet", "--json", "-", "--posterior")
    assert code == 0
    doc = json.loads(out)["posterior"]
    assert doc["chains"] == 2 and doc["draws_per_chain"] == 60
    assert len(doc["samples"]["bearing.lower.kxx"]) == 120
    lo, hi = doc["interval_90"]["bearing.lower.kxx"]
    assert lo < 1e8 < hi
