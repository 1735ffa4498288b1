"""Trial-weight runs: a run-up curve measured with a known unbalance added to the study's
(`trial_weight = {at, kg_m, phase_deg}` of kind = "response_curve"), fitted; and `[[trial_weight]]`
in a candidate file: every response-curve candidate's twin, its information against finite
differences and its prediction against `rotorjax.unbalance_response` of both unbalances."""

from __future__ import annotations

import tomllib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
import rotorjax.identify as rid

#: the ACWW geometry with 4 elements, damped supports (nodes 0, 0.15, 0.45, 0.825, 1.2 m)
MODEL = """
name = "small ACWW"
beam = "rayleigh"
[material.steel]
E = 2.1e11
rho = 7850.0
nu = 0.3
[[shaft]]
length = 0.15
od = 0.07
material = "steel"
elements = 1
[[shaft]]
length = 0.30
od = 0.07
material = "steel"
elements = 1
[[shaft]]
length = 0.75
od = 0.07
material = "steel"
elements = 2
[[disk]]
name = "coupling"
at = 0.0
mass = 20.43
Id = 0.1491
Ip = 0.2808
[[disk]]
name = "separator"
at = 1.2
mass = 202.6
Id = 19.95
Ip = 24.83
[[bearing]]
name = "upper"
at = 0.15
kxx = 1e6
kyy = 1e6
cxx = 300.0
cyy = 300.0
[[bearing]]
name = "lower"
at = 0.45
kxx = 3e6
kyy = 3e6
cxx = 300.0
cyy = 300.0
"""
TRUTH = {"bearing.upper.kxx": 1.3e6, "bearing.lower.kxx": 2.2e6}
UNBALANCE = (1.2, 0.01, 0.0)
TRIAL = (0.0, 0.004, 90.0)
RPM = np.linspace(200.0, 1800.0, 41)


def _curve(rotor, unbalances, probe=0.15):
    r = rj.unbalance_response(rotor, list(unbalances), RPM)
    return np.asarray(r.amplitude(probe, "x")), np.asarray(r.phase_deg(probe, "x"))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    d = tmp_path_factory.mktemp("trial")
    (d / "model.toml").write_text(MODEL)
    truth = rj.replace_values(rj.load_model(str(d / "model.toml")), {**TRUTH, "bearing.upper.kyy": 1.3e6,
                                                                     "bearing.lower.kyy": 2.2e6})  # fmt: skip
    for name, ubs in (("plain", [UNBALANCE]), ("trial", [UNBALANCE, TRIAL])):
        amp, ph = _curve(truth, ubs)
        rows = "\n".join(f"{r:.10g},{a:.17g},{p:.17g}" for r, a, p in zip(RPM, amp, ph))
        (d / f"{name}.csv").write_text("rpm,amplitude,phase_deg\n" + rows + "\n")
    text = f"""
model = "model.toml"
[fit]
starts = 1
family = false
[[unbalance]]
name = "separator"
at = {UNBALANCE[0]}
kg_m = {UNBALANCE[1]}
[[measurement]]
kind = "response_curve"
file = "trial.csv"
probe = 0.15
direction = "x"
sigma_rel = 0.02
sigma_phase_deg = 2.0
trial_weight = {{at = {TRIAL[0]}, kg_m = {TRIAL[1]}, phase_deg = {TRIAL[2]}}}
[[parameter]]
path = "bearing.upper.kxx"
link = ["bearing.upper.kyy"]
lower = 1e5
upper = 1e8
initial = 1.45e6
[[parameter]]
path = "bearing.lower.kxx"
link = ["bearing.lower.kyy"]
lower = 1e5
upper = 1e8
initial = 2.0e6
"""
    (d / "study.toml").write_text(text)
    return rid.load_study(d / "study.toml"), truth, d


@pytest.fixture(scope="module")
def fitted(study):
    return rid.identify(study[0], quiet=True)


def test_fit_with_a_trial_weight_run_recovers_the_truth(study, fitted):
    s = study[0]
    assert s.measurements[0].trial == TRIAL
    assert "trial weight 0.004 kg m at z = 0 m, 90 deg" in s.measurements[0].describe()
    x = dict(zip(fitted.problem.parameterisation.paths, np.asarray(fitted.values)))
    for p, v in TRUTH.items():  # noiseless data of both unbalances: exact recovery
        assert x[p] == pytest.approx(v, rel=1e-6)
    # (without the weight the model misses these data: the twin test below compares both runs)
    assert float(fitted.loss) < 1e-12, float(fitted.loss)


BAD_TRIAL = [
    ({"at": 0.0, "kg_m": -1.0}, "trial_weight.kg_m", "-1"),
    ({"at": 0.1, "kg_m": 0.01}, "trial_weight.at", "0.1"),
    ({"kg_m": 0.01}, "trial_weight.at", "missing"),
    ({"at": 0.0, "kg_m": 0.01, "mass": 1}, "trial_weight.mass", "mass"),
    (0.01, "trial_weight", "0.01"),
]


@pytest.mark.parametrize("tw, field, value", BAD_TRIAL)
def test_bad_trial_weight_one_line(study, tw, field, value):
    data = tomllib.loads((study[2] / "study.toml").read_text())
    data["measurement"][0]["trial_weight"] = tw
    with pytest.raises(rid.ConfigError) as exc:
        rid.study_from_dict(data, source="s.toml", base=study[2])
    msg = str(exc.value)
    assert len(msg.splitlines()) == 1 and field in msg and value in msg, msg


CANDIDATES = {
    "candidate": [
        {"kind": "response_curve", "probe": 0.45, "direction": "y", "rpm": "200:1800:41", "sigma_rel": 0.05,
         "sigma_phase_deg": 5.0, "cost": 1.0},
        {"kind": "natural_frequency", "rpm": 0.0, "mode": [1, 2], "sigma_hz": 0.05, "cost": 0.5},
    ],
    "trial_weight": [{"at": 1.2, "kg_m": 0.005, "phase_deg": [0.0, 90.0], "cost": 0.5}],
}  # fmt: skip


def test_trial_weight_candidates_information_and_prediction(study, fitted):
    s, _, base = study
    cands = rid.candidates_from_dict(CANDIDATES, s)
    assert [c.entry["name"] for c in cands] == [
        "candidate 1", "candidate 1 + trial weight 1", "candidate 1 + trial weight 2", "candidate 4", "candidate 5"
    ]  # fmt: skip
    assert [c.cost for c in cands] == [1.0, 1.5, 1.5, 0.5, 0.5]
    assert cands[2].entry["trial_weight"] == {"at": 1.2, "kg_m": 0.005, "phase_deg": 90.0}
    d = rid.design(s, cands[:3], identification=fitted)  # the curve and its twins (one program to compile)
    # the twins' predictions are the response to both unbalances (an independent code path)
    model = rj.replace_values(s.rotor, {q: v for p, v in zip(d.paths, d.values)
                                        for q in (p, p.replace("kxx", "kyy"))})  # fmt: skip
    n = RPM.shape[0]
    for k, phase in ((0, None), (1, 0.0), (2, 90.0)):
        ubs = [UNBALANCE] + ([] if phase is None else [(1.2, 0.005, phase)])
        r = rj.unbalance_response(model, ubs, RPM)
        amp, ph = np.asarray(r.amplitude(0.45, "y")), np.asarray(r.phase_deg(0.45, "y"))
        pred = d.predicted[k]
        np.testing.assert_allclose(np.exp(pred[:n]), amp, rtol=1e-9)
        dphi = np.angle(np.exp(1j * (pred[n:] - np.radians(ph))))
        np.testing.assert_allclose(dphi, 0.0, atol=1e-9)
    assert not np.allclose(d.predicted[1], d.predicted[0], rtol=1e-3)  # the weight changes the run
    # each candidate's information is J_k^T J_k of a finite-difference Jacobian of its rows
    # (central differences in ln k, Richardson-extrapolated: truncation ~h^4 Q^4 with a peak's Q ~ 50,
    # round-off ~1e-16 |rows| / h; a plain central difference at h = 1e-4 is off by ~1e-5 here)
    p, z, h = d.problem, np.asarray(d.z), 1e-3
    rows = jax.jit(lambda zz: p.residuals_z(zz, d.data)[: p.n_data])
    cd = lambda e, s: (np.asarray(rows(jnp.asarray(z + s * e))) - np.asarray(rows(jnp.asarray(z - s * e)))) / (2 * s)
    J = np.stack([(4 * cd(e, h / 2) - cd(e, h)) / 3 for e in np.eye(z.shape[0])], axis=1)
    for k, sl in enumerate(p.plan.slices):
        F = J[sl].T @ J[sl]
        np.testing.assert_allclose(d.information[k], F, rtol=1e-7, atol=1e-10 * np.abs(F).max())
    # a chosen twin's ENTRY pasted into the study file (with a file) is a measurement of it
    entry = dict(d.candidates[2].entry, file="trial.csv", name="pasted")
    entry.pop("rpm")
    data = tomllib.loads((base / "study.toml").read_text())
    data["measurement"].append(entry)
    pasted = rid.study_from_dict(data, source="s.toml", base=base).measurements[-1]
    assert pasted.trial == (1.2, 0.005, 90.0) and pasted.probe == 0.45 and pasted.direction == "y"


def test_bad_trial_weight_candidates(study):
    s = study[0]
    for tw, field, value in [
        ({"at": 1.2, "kg_m": 0.005, "phase_deg": []}, "trial_weight[0].phase_deg", "[]"),
        ({"at": 1.2, "kg_m": 0.005, "cost": 0}, "trial_weight[0].cost", "0"),
        ({"at": 1.2, "kg_m": [0.005, -1.0]}, "trial_weight[0].trial_weight.kg_m", "-1"),
        ({"at": 1.2, "kg_m": 0.005, "colour": 1}, "trial_weight[0]: unknown key", "colour"),
    ]:
        with pytest.raises(rid.ConfigError) as exc:
            rid.candidates_from_dict({**CANDIDATES, "trial_weight": [tw]}, s, source="c.toml")
        msg = str(exc.value)
        assert len(msg.splitlines()) == 1 and field in msg and value in msg, msg
    with pytest.raises(rid.ConfigError, match=r"c\.toml\.trial_weight: a trial weight acts on response_curve"):
        data = {"candidate": [CANDIDATES["candidate"][1]], "trial_weight": [{"at": 1.2, "kg_m": 1.0}]}
        rid.candidates_from_dict(data, s, source="c.toml")
