"""Identification: synthetic recovery with and without noise, identifiability,
unreachable targets, config errors and loss gradients.

Small models (the ACWW geometry with 8 elements) and few speeds keep this file fast; each
test compiles one fit loop at most.
"""

from __future__ import annotations

import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sl

import rotorjax as rj
import rotorjax.identify as rid
from rotorjax.cli import main

TRUTH = {
    "bearing.lower.kxx": 5.0e7,
    "bearing.lower.kyy": 2.0e8,
    "disk.separator.Id": 19.95,
    "disk.separator.Ip": 24.83,
}
#: the x/y mirror of TRUTH: the same natural frequencies at every speed
MIRROR = dict(
    TRUTH, **{"bearing.lower.kxx": TRUTH["bearing.lower.kyy"], "bearing.lower.kyy": TRUTH["bearing.lower.kxx"]}
)
SPEEDS = (0.0, 3000.0)
MODES_PER_SPEED = 4
SIGMA_HZ = 0.01


def small_model_dict(kxx=5.0e7, kyy=2.0e8, Id=19.95, Ip=24.83):
    """The ACWW rotor with 4 shaft elements (nodes at 0, 0.15, 0.45, 0.825, 1.2 m: 20 DOFs)
    and anisotropic bearings (kxx != kyy): coarse, but the synthetic data come from the same
    model, so recovery is exact; small matrices keep the batched fits fast."""
    return {
        "name": "small ACWW",
        "beam": "rayleigh",
        "material": {"steel": {"E": 2.1e11, "rho": 7850.0, "nu": 0.3}},
        "shaft": [
            {"length": 0.15, "od": 0.07, "material": "steel", "elements": 1},
            {"length": 0.30, "od": 0.07, "material": "steel", "elements": 1},
            {"length": 0.75, "od": 0.07, "material": "steel", "elements": 2},
        ],
        "disk": [
            {"name": "coupling", "at": 0.0, "mass": 20.43, "Id": 0.1491, "Ip": 0.2808},
            {"name": "separator", "at": 1.2, "mass": 202.6, "Id": Id, "Ip": Ip},
        ],
        "bearing": [
            {"name": "upper", "at": 0.15, "kxx": kxx, "kyy": kyy},
            {"name": "lower", "at": 0.45, "kxx": kxx, "kyy": kyy},
        ],
    }


def model_toml(d) -> str:
    lines = [f'name = "{d["name"]}"', f'beam = "{d["beam"]}"', "[material.steel]"]
    lines += [f"{k} = {v!r}" for k, v in d["material"]["steel"].items()]
    for s in d["shaft"]:
        lines += ["[[shaft]]"] + [f"{k} = {v!r}" if not isinstance(v, str) else f'{k} = "{v}"' for k, v in s.items()]
    for t in ("disk", "bearing"):
        for e in d[t]:
            lines += [f"[[{t}]]"] + [f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {v!r}" for k, v in e.items()]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="session")
def truth_rotor():
    return rj.rotor_from_dict(small_model_dict())


@pytest.fixture(scope="session")
def synthetic(truth_rotor):
    """Frequencies of the true model at two speeds (4 modes each), computed by the library."""
    out = []
    for rpm in SPEEDS:
        m = rj.modes(truth_rotor, rpm, count=MODES_PER_SPEED)
        for k, (f, w) in enumerate(zip(np.asarray(m.frequency_hz), m.whirl_labels())):
            out.append(
                rid.natural_frequency(
                    float(f), SIGMA_HZ, rpm=rpm, whirl=None if rpm == 0 else w, name=f"{rpm:g} rpm mode {k + 1}"
                )
            )
    return tuple(out)


def parameters(start_factor_k=3.0, start_factor_I=1.2):
    """kxx, kyy (each linked over both bearings), separator Id and Ip; started off the truth."""
    return (
        rid.Parameter(
            "bearing.lower.kxx",
            1e6,
            1e10,
            "log",
            TRUTH["bearing.lower.kxx"] * start_factor_k,
            link=("bearing.upper.kxx",),
        ),
        rid.Parameter(
            "bearing.lower.kyy",
            1e6,
            1e10,
            "log",
            TRUTH["bearing.lower.kyy"] * start_factor_k,
            link=("bearing.upper.kyy",),
        ),
        rid.Parameter("disk.separator.Id", 10.0, 30.0, "log", TRUTH["disk.separator.Id"] * start_factor_I),
        rid.Parameter("disk.separator.Ip", 10.0, 40.0, "log", TRUTH["disk.separator.Ip"] / start_factor_I),
    )


def study(rotor, measurements, params, starts=2, **kw):
    return rid.Study(
        source="test",
        rotor=rotor,
        model="small ACWW",
        measurements=tuple(measurements),
        parameters=tuple(params),
        options=rid.FitOptions(**kw),
        starts=starts,
    )


# ---------------------------------------------------------------------------------------
def test_transforms_keep_bounds_and_invert():
    t = rid.Parameter("disk.separator.Id", 10.0, 30.0, "log").transform()
    u = jnp.array([-800.0, -30.0, 0.0, 30.0, 800.0])
    x = np.asarray(t.forward(u))
    assert np.all((x >= 10.0) & (x <= 30.0))
    assert x[2] == pytest.approx(math.sqrt(10.0 * 30.0), rel=1e-14)  # log midpoint
    back = np.asarray(t.forward(t.inverse(jnp.array([11.0, 20.0, 29.0]))))
    np.testing.assert_allclose(back, [11.0, 20.0, 29.0], rtol=1e-13)
    lin = rid.Parameter("shaft.0.od", 0.06, 0.08, "linear").transform()
    assert float(lin.forward(0.0)) == pytest.approx(0.07, rel=1e-14)


def test_links_keep_isotropic_solver_and_unlinked_escalate(acww):
    """A kxx/kyy link sets both with one traced value (isotropic solver stays); fitting kxx
    alone moves the traced model to the Hermitian solver."""
    linked = rid.parameterise([rid.Parameter("bearing.lower.kxx", 1e6, 1e10, link=("bearing.lower.kyy",))], acww)
    alone = rid.parameterise([rid.Parameter("bearing.lower.kxx", 1e6, 1e10)], acww)
    u = jnp.zeros(1)
    assert jax.eval_shape(lambda v: linked.apply(acww, v), u).structure == "isotropic"
    assert jax.eval_shape(lambda v: alone.apply(acww, v), u).structure == "hermitian"
    r = linked.apply(acww, linked.init([3e8]))
    assert float(r.bearings[1].kxx) == pytest.approx(3e8, rel=1e-12)
    assert float(r.bearings[1].kyy) == pytest.approx(3e8, rel=1e-12)


def test_noiseless_recovery(truth_rotor, synthetic):
    """Anisotropic bearings kxx, kyy and separator Id, Ip from 8 frequencies at 0 and 3000 rpm,
    started 3x off in stiffness and 20 % off in inertia: recovered to 1e-6 relative, as the
    truth or its exact x/y mirror (kxx <-> kyy: every frequency is the same, so which of the
    two ends first is a matter of rounding; this machine's BLAS has given each), and the other
    twin is listed among the solutions."""
    res = rid.identify(study(truth_rotor, synthetic, parameters()), quiet=True)
    assert res.converged, res.message
    mirror = MIRROR
    paths = res.problem.parameterisation.paths
    found = dict(zip(paths, res.values))
    twin, other = (TRUTH, mirror) if found["bearing.lower.kxx"] < found["bearing.lower.kyy"] else (mirror, TRUTH)
    for path in paths:
        assert found[path] == pytest.approx(twin[path], rel=1e-6), path
    assert any(
        all(v == pytest.approx(other[p], rel=1e-6) for p, v in zip(paths, s["values"])) for s in res.solutions[1:]
    ), [s["values"] for s in res.solutions]
    np.testing.assert_allclose(res.predicted, [m.hz for m in synthetic], rtol=1e-9)
    assert res.loss < 1e-10
    assert res.uncertainty.poorly_determined == []
    assert np.all(np.isfinite(res.uncertainty.std))
    assert res.problem.rotor_at(res.z).structure == "hermitian"


def test_noiseless_recovery_through_cli_and_json(tmp_path, synthetic):
    (tmp_path / "rotor.toml").write_text(model_toml(small_model_dict(kxx=1e8, kyy=1e8)), encoding="utf-8")
    lines = ['model = "rotor.toml"', "[fit]", "starts = 2"]
    for m in synthetic:
        lines += [
            "[[measurement]]",
            f'name = "{m.name}"',
            'kind = "natural_frequency"',
            f"hz = {m.hz!r}",
            f"sigma_hz = {m.sigma_hz!r}",
            f"rpm = {m.rpm!r}",
        ]
        if m.whirl:
            lines.append(f'whirl = "{m.whirl}"')
    for p in parameters():
        lines += [
            "[[parameter]]",
            f'path = "{p.path}"',
            f"lower = {p.lower!r}",
            f"upper = {p.upper!r}",
            f'scale = "{p.scale}"',
            f"initial = {p.initial!r}",
        ]
        if p.link:
            lines.append("link = [" + ", ".join(f'"{q}"' for q in p.link) + "]")
    cfg = tmp_path / "study.toml"
    cfg.write_text("\n".join(lines) + "\n", encoding="utf-8")
    out = tmp_path / "fit.json"
    assert main(["identify", str(cfg), "--json", str(out), "--quiet"]) == 0
    doc = json.loads(out.read_text())
    assert set(doc) == {
        "converged",
        "message",
        "loss",
        "iterations",
        "parameters",
        "measurements",
        "identifiability",
        "correlations",
        "solutions",
        "acceptance",
        "global_search",
    }
    assert doc["solutions"][0]["parameters"] == {p: v["value"] for p, v in doc["parameters"].items()}
    assert doc["converged"] is True
    assert doc["iterations"] >= 1
    found = {p: v["value"] for p, v in doc["parameters"].items()}
    twin, other = (TRUTH, MIRROR) if found["bearing.lower.kxx"] < found["bearing.lower.kyy"] else (MIRROR, TRUTH)
    assert any(s["parameters"] == pytest.approx(other, rel=1e-6) for s in doc["solutions"][1:])
    for path, want in twin.items():  # the truth or its x/y mirror (`test_noiseless_recovery`)
        entry = doc["parameters"][path]
        assert set(entry) == {"value", "std", "initial", "at_bound"}
        assert entry["value"] == pytest.approx(want, rel=1e-6)
        assert entry["std"] > 0 and entry["at_bound"] is False
    assert len(doc["measurements"]) == len(synthetic)
    for m, e in zip(synthetic, doc["measurements"]):
        assert set(e) == {"name", "measured_hz", "predicted_hz", "residual_hz", "paired_mode"}
        assert e["predicted_hz"] == pytest.approx(m.hz, rel=1e-9)
        assert abs(e["residual_hz"]) < 1e-6
    assert [e["paired_mode"] for e in doc["measurements"]] == [1, 2, 3, 4] * 2
    ident = doc["identifiability"]
    assert len(ident["singular_values"]) == 4 and ident["condition_number"] > 1
    assert ident["poorly_determined"] == []
    assert doc["correlations"]["disk.separator.Id"]["disk.separator.Id"] == pytest.approx(1.0, abs=1e-12)
    # an existing output is not overwritten without --force
    assert main(["identify", str(cfg), "--json", str(out), "--quiet"]) == 2


COVERAGE_SETS = 200


@pytest.fixture(scope="module")
def coverage_batch(truth_rotor, synthetic):
    """COVERAGE_SETS noisy copies (fixed seed, sigma SIGMA_HZ) of the synthetic frequencies."""
    param = rid.parameterise(parameters(), truth_rotor)
    prob = rid.make_problem(truth_rotor, param, synthetic)
    pairing, _ = prob.pair_at(param.init(list(TRUTH.values())))
    clean = prob.measured
    noise = np.random.default_rng(20240611).normal(0.0, SIGMA_HZ, size=(COVERAGE_SETS, len(clean)))
    data = prob.data(pairing)
    batch = {
        "hz": jnp.asarray(clean + noise),
        "pairing": jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (COVERAGE_SETS, *a.shape)), data["pairing"]),
    }
    return param, prob, batch


@pytest.mark.parametrize("start", ["truth", "away"])
def test_noisy_recovery_coverage(coverage_batch, start):
    """200 noisy data sets, fitted in one batched compiled call, started at the truth or away
    from it (kxx, kyy x 3, Id x 1.2, Ip / 1.2: the starts of the recovery tests). For every
    parameter the spread of the fitted values over the sets matches the reported (Laplace)
    standard deviation within 15 % (the sampling error of an SD from 200 sets is 5 %; a
    sqrt(2) error in the covariance would be 41 %), and the 95 % intervals contain the truth
    90-99 % of the time."""
    param, prob, batch = coverage_batch
    u_truth = param.init(list(TRUTH.values()))
    u_start = u_truth if start == "truth" else param.init()
    assert start == "truth" or float(jnp.max(jnp.abs(u_start - u_truth))) > 0.1
    u0 = jnp.broadcast_to(u_start, (COVERAGE_SETS, param.size))
    res = rid.fit(prob.residuals_u, u0, batch, prob.n_data, options=rid.FitOptions(quiet=True))
    assert bool(np.all(np.asarray(res.converged)))
    z = jax.vmap(param.natural_from_u)(res.u)
    J = np.asarray(jax.jit(lambda zz, bb: jax.vmap(jax.jacfwd(prob.residuals_z))(zz, bb))(z, batch))
    std = np.array([rid.analyse(Ji, prob.n_data, param.column_scales).std for Ji in J])
    z_true = np.log(np.array(list(TRUTH.values())))
    err = np.asarray(z) - z_true[None, :]
    sd_ratio = err.std(axis=0, ddof=1) / np.sqrt(np.mean(std**2, axis=0))
    coverage = np.mean(np.abs(err) <= 1.96 * std, axis=0)
    print(start, "SD ratio", sd_ratio, "coverage", coverage, "chi2 mean", float(np.mean(res.loss)))
    assert np.all(np.abs(sd_ratio - 1.0) <= 0.15), sd_ratio
    assert np.all(coverage >= 0.90) and np.all(coverage <= 0.99), coverage
    # the chi-square of the fits has mean (measurements - parameters) = 4, SE 0.2 over 200 sets
    chi2 = np.asarray(res.loss)
    assert 3.4 < chi2.mean() < 4.6, chi2.mean()


def test_under_determined_is_flagged(truth_rotor):
    """Two rest frequencies, three parameters: Ip has no effect at rest (no gyroscopic
    coupling), so its direction is invisible: flagged, std unbounded; with a prior its std
    is the prior's."""
    m0 = rj.modes(truth_rotor, 0.0, count=2)
    meas = [
        rid.natural_frequency(float(f), SIGMA_HZ, rpm=0.0, name=f"rest {i + 1}")
        for i, f in enumerate(np.asarray(m0.frequency_hz))
    ]
    params = (
        rid.Parameter("bearing.lower.kxx", 1e6, 1e10, "log", 1e8, link=("bearing.upper.kxx",)),
        rid.Parameter("disk.separator.Id", 10.0, 30.0, "log", 19.95),
        rid.Parameter("disk.separator.Ip", 10.0, 40.0, "log", 24.83),
    )
    res = rid.identify(study(truth_rotor, meas, params, starts=1), quiet=True)
    doc = rid.to_json(res)
    ident = doc["identifiability"]
    s = np.array(ident["singular_values"])
    assert len(s) == 3 and s[-1] <= 1e-10 * s[0]
    assert ident["condition_number"] is None  # infinite
    assert "disk.separator.Ip" in ident["poorly_determined"]
    assert doc["parameters"]["disk.separator.Ip"]["std"] is None
    assert doc["parameters"]["disk.separator.Ip"]["value"] == pytest.approx(24.83, rel=1e-12)  # untouched
    # with a prior (0.1 ln units) the posterior std of the invisible Ip is exactly the prior's
    with_prior = (*params[:2], rid.Parameter("disk.separator.Ip", 10.0, 40.0, "log", 24.83, prior_sigma=0.1))
    res2 = rid.identify(study(truth_rotor, meas, with_prior, starts=1), quiet=True)
    assert res2.uncertainty.std[2] == pytest.approx(0.1, rel=1e-9)
    assert "disk.separator.Ip" in [res2.problem.parameterisation.paths[i] for i in res2.uncertainty.poorly_determined]


def test_unreachable_target_reports_not_converged(tmp_path):
    """500 Hz for the first mode at rest with stiffness bounded to 1e6..1e10 N/m."""
    cfg = tmp_path / "unreachable.toml"
    cfg.write_text(
        """model = "acww1000"
[fit]
starts = 1
[[measurement]]
name = "impossible"
kind = "natural_frequency"
hz = 500.0
sigma_hz = 0.5
mode = 1
[[parameter]]
path = "bearing.lower.kxx"
lower = 1e6
upper = 1e10
link = ["bearing.lower.kyy", "bearing.upper.kxx", "bearing.upper.kyy"]
""",
        encoding="utf-8",
    )
    out = tmp_path / "u.json"
    assert main(["identify", str(cfg), "--json", str(out), "--quiet"]) == 1
    doc = json.loads(out.read_text())
    assert doc["converged"] is False
    assert "not reached inside the bounds" in doc["message"] and "impossible" in doc["message"]
    assert "bearing.lower.kxx at its upper bound" in doc["message"]
    assert doc["parameters"]["bearing.lower.kxx"]["at_bound"] is True
    assert doc["parameters"]["bearing.lower.kxx"]["value"] == pytest.approx(1e10, rel=1e-3)
    # the prediction is the first mode at the bound, from an independent dense solve
    # (scipy.linalg.eigh of the assembled K, M at rest with all four stiffnesses 1e10 N/m)
    stiff = {f"bearing.{b}.{f}": 1e10 for b in ("upper", "lower") for f in ("kxx", "kyy")}
    s = rj.assemble(rj.replace_values(rj.examples.acww1000(), stiff))
    f1 = float(np.sqrt(sl.eigh(np.asarray(s.K), np.asarray(s.M), eigvals_only=True)[0]) / (2 * np.pi))
    assert doc["measurements"][0]["predicted_hz"] == pytest.approx(f1, rel=4e-10)  # measured 3.8e-11
    assert "would help most" in doc["message"]


BAD = [
    ('path = "bearing.lower.kxx"', 'path = "bearing.middle.kxx"', "parameter[0].path", "middle"),
    ("lower = 1e6", "lower = 1e11", "parameter[0].lower", "1e+11"),
    ("initial = 1e8", "initial = 1e12", "parameter[0].initial", "1e+12"),
    ("sigma_hz = 0.25", "sigma_hz = 0.0", "measurement[0].sigma_hz", "0"),
    ('kind = "natural_frequency"', 'kind = "resonance"', "measurement[0].kind", "resonance"),
    ("hz = 19.0\n", "", "measurement[0].hz", "missing"),
    ('link = ["bearing.lower.kyy"]', 'link = ["bearing.lower.kxx"]', "parameter[0].link[0]", "itself"),
    ("[[measurement]]", "[[measurement]]\nfrequency = 3", "measurement[0]", "frequency"),
    ('scale = "log"', 'scale = "logarithmic"', "parameter[0].scale", "logarithmic"),
]
GOOD = """model = "acww1000"
[[measurement]]
name = "peak"
kind = "natural_frequency"
hz = 19.0
sigma_hz = 0.25
[[parameter]]
path = "bearing.lower.kxx"
lower = 1e6
upper = 1e10
scale = "log"
initial = 1e8
link = ["bearing.lower.kyy"]
"""


def test_good_config_loads():
    s = rid.study_from_dict(__import__("tomllib").loads(GOOD), source="good.toml")
    assert s.parameters[0].link == ("bearing.lower.kyy",)
    assert s.measurements[0].hz == 19.0 and s.measurements[0].rpm == 0.0


def assert_bad_config(cfg, capsys, field, value):
    """`rotorjax identify cfg` exits 2 with one line naming `field` and `value`, no traceback."""
    assert main(["identify", str(cfg), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert field in err and value in err, err
    assert "Traceback" not in err


@pytest.mark.parametrize("old,new,field,value", BAD)
def test_bad_config_exit_2_one_line(tmp_path, capsys, old, new, field, value):
    assert old in GOOD
    cfg = tmp_path / "bad.toml"
    cfg.write_text(GOOD.replace(old, new, 1), encoding="utf-8")
    assert_bad_config(cfg, capsys, field, value)


def test_default_acww_config_is_valid():
    s = rid.load_study("identify/acww1000.toml")
    assert len(s.measurements) >= 2 and len(s.parameters) >= 2
    assert {m.hz for m in s.measurements} >= {19.0, 29.0}


def test_loss_gradient_matches_finite_differences(truth_rotor):
    """jax.grad of the loss (natural frequencies, critical speeds and a prior) against central
    differences in natural coordinates."""
    meas = [
        rid.natural_frequency(9.0, 0.05, rpm=0.0, name="rest"),
        rid.natural_frequency(14.0, 0.05, rpm=1500.0, whirl="forward", name="fwd"),
        rid.critical_speed(11.0, 0.1, whirl="forward", name="crit"),
    ]
    params = (
        rid.Parameter("bearing.lower.kxx", 1e6, 1e10, "log", 7e7),
        rid.Parameter("bearing.upper.kyy", 1e6, 1e10, "log", 3e8),
        rid.Parameter("disk.separator.Id", 10.0, 30.0, "log", 21.0, prior_sigma=0.2),
        rid.Parameter("disk.separator.Ip", 10.0, 40.0, "log", 26.0),
    )
    param = rid.parameterise(params, truth_rotor)
    prob = rid.make_problem(truth_rotor, param, meas)
    pairing, _ = prob.pair_at(param.init())
    data = prob.data(pairing)
    z0 = param.natural_from_u(param.init()) + jnp.array([0.05, -0.03, 0.02, 0.04])

    def loss(z):
        r = prob.residuals_z(z, data)
        return r @ r

    g = np.asarray(jax.jit(jax.grad(loss))(z0))
    f = jax.jit(loss)
    # 4-point central differences, h = 3e-3 ln units (2 points at h = 1e-4 are only good to
    # 3e-7): measured agreement <= 4.9e-9 relative, entry by entry
    h = 3e-3

    def central(i):
        e = lambda d: float(f(z0.at[i].add(d)))
        return (-e(2 * h) + 8 * e(h) - 8 * e(-h) + e(-2 * h)) / (12 * h)

    fd = np.array([central(i) for i in range(4)])
    np.testing.assert_allclose(g, fd, rtol=5e-8, atol=0)
    assert np.all(np.abs(g) > 1e-3)  # every parameter acts on this loss


def test_lbfgs_recovers_too():
    """The optax L-BFGS path (zoom line search) in the same loop: isotropic stiffness and
    separator Id from the two lowest rest frequencies, to 1e-6 relative."""
    rotor = rj.rotor_from_dict(small_model_dict(kxx=1e8, kyy=1e8))
    f = np.asarray(rj.modes(rotor, 0.0, count=4).frequency_hz)[::2]  # one of each rest pair
    ms = [rid.natural_frequency(float(x), SIGMA_HZ, mode=2 * k + 1, name=f"rest {k}") for k, x in enumerate(f)]
    params = (
        rid.Parameter(
            "bearing.lower.kxx",
            1e6,
            1e10,
            "log",
            3e8,
            link=("bearing.lower.kyy", "bearing.upper.kxx", "bearing.upper.kyy"),
        ),
        rid.Parameter("disk.separator.Id", 10.0, 30.0, "log", 19.95 * 1.2),
    )
    res = rid.identify(study(rotor, ms, params, starts=1, optimizer="lbfgs", max_iterations=400), quiet=True)
    assert res.converged, res.message
    assert res.problem.rotor_at(res.z).structure == "isotropic"
    assert res.values[0] == pytest.approx(1e8, rel=1e-6)
    assert res.values[1] == pytest.approx(19.95, rel=1e-6)
