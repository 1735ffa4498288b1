"""Test design (`rotorjax design`, `rotorjax.identify.design`): the greedy D-optimal choice
against random designs and against a brute-force enumeration, the "no candidate set determines
X" answer, the Fisher information against finite differences, and bad candidate files."""

from __future__ import annotations

import itertools
import json
import math

import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax.identify as rid
from rotorjax.cli import main

#: two support stiffnesses (x = y at each bearing) from the first rest frequency: one number
#: for two values, underdetermined
STUDY = """
model = "acww1000"
[fit]
starts = 1
family = false
[[measurement]]
kind = "natural_frequency"
hz = 9.805155
sigma_hz = 0.01
mode = 1
[[parameter]]
path = "bearing.lower.kxx"
link = ["bearing.lower.kyy"]
lower = 1e6
upper = 1e10
initial = 3e7
[[parameter]]
path = "bearing.upper.kxx"
link = ["bearing.upper.kyy"]
lower = 1e6
upper = 1e10
initial = 3e7
"""

#: a rap test of the stopped rotor (modes 1-4) and the same modes at 1800 rpm
CANDIDATES = {
    "candidate": [{"kind": "natural_frequency", "rpm": [0.0, 1800.0], "mode": [1, 2, 3, 4], "sigma_hz": 0.05}]
}


def _study(text=STUDY):
    return rid.study_from_dict(__import__("tomllib").loads(text), source="study.toml")


@pytest.fixture(scope="module")
def fitted():
    study = _study()
    return study, rid.identify(study, quiet=True)


@pytest.fixture(scope="module")
def chosen(fitted):
    study, ident = fitted
    cands = rid.candidates_from_dict(CANDIDATES, study)
    return rid.design(study, cands, identification=ident)


def test_candidates_expand_every_combination(fitted):
    cands = rid.candidates_from_dict(CANDIDATES, fitted[0])
    assert len(cands) == 8
    assert [(c.entry["rpm"], c.entry["mode"]) for c in cands] == list(itertools.product([0.0, 1800.0], [1, 2, 3, 4]))
    assert all(c.cost == 1.0 and "hz" not in c.entry and "cost" not in c.entry for c in cands)


def test_design_determines_both_and_beats_random_designs(chosen):
    d = chosen
    assert not d.determined_before.any() and np.isinf(d.std_before).all()
    assert d.determined.all() and np.isfinite(d.std_after).all()
    assert "determine" in d.message and "all 2 parameters" in d.message
    assert d.steps[-1].total_cost == d.cost and set(d.steps[-1].determined) | set(d.steps[0].determined)
    lo, hi = d.interval_90_after.T
    assert np.all((lo < d.values) & (d.values < hi))
    # a random design of the same cost determines at most as many
    rng = np.random.default_rng(0)
    n = len(d.chosen)
    counts = [int(rid.determined_by(d, rng.choice(len(d.candidates), size=n, replace=False)).sum()) for _ in range(20)]
    assert max(counts) <= d.determined.sum()
    assert min(counts) < d.determined.sum()  # the comparison can fail: some designs of that cost do not determine both
    # the "determined" test is the identification report's: with no candidate, nothing is
    assert not rid.determined_by(d, []).any()


def test_greedy_against_brute_force(fitted, chosen):
    d = chosen
    S = d.existing.parameterisation.column_scales
    base = d.existing_information + d.prior_information
    f = lambda ks: float(rid.log_det(base + d.information[list(ks)].sum(0), S)) - float(rid.log_det(base, S))
    for budget in (1, 2, 3):
        g = rid.with_budget(d, budget)  # the same information, no new Jacobian
        if budget == 2:
            h = rid.design(fitted[0], d.candidates, budget=budget, identification=fitted[1])
            assert h.chosen == g.chosen and h.cost == g.cost
            np.testing.assert_allclose(h.information, d.information, rtol=1e-12, atol=0)
        assert g.cost <= budget
        best = max(f(ks) for n in range(budget + 1) for ks in itertools.combinations(range(len(d.candidates)), n))
        assert f(g.chosen) >= (1 - 1 / math.e) * best - 1e-9
        assert f(g.chosen) <= best + 1e-9
        assert sum(s.gain for s in g.steps) == pytest.approx(f(g.chosen), rel=1e-9, abs=1e-9)


def test_fisher_information_against_finite_differences(chosen):
    d = chosen
    p = d.problem
    z = np.asarray(d.z)
    h = 1e-3  # ln units: truncation ~h^2, round-off of the eigenvalues (~1e-10 relative) / h

    def rows(zz):
        return np.asarray(p.residuals_z(jnp.asarray(zz), d.data))[: p.n_data]

    cols = [(rows(z + h * e) - rows(z - h * e)) / (2 * h) for e in np.eye(z.shape[0])]
    J = np.stack(cols, axis=1)
    for k, s in enumerate(p.plan.slices):
        F = J[s].T @ J[s]
        np.testing.assert_allclose(d.information[k], F, rtol=1e-5, atol=1e-8 * np.abs(F).max())
    # the existing measurement's information is the identification's own Jacobian
    n0 = d.existing.n_data
    np.testing.assert_allclose(d.existing_information, d.existing_jacobian[:n0].T @ d.existing_jacobian[:n0])


def test_no_candidate_set_determines_an_invisible_parameter():
    # the separator's polar inertia enters only the gyroscopic matrix, times the speed: frequencies
    # at rest cannot see it
    text = STUDY + '[[parameter]]\npath = "disk.separator.Ip"\nlower = 1.0\nupper = 100.0\n'
    study = _study(text)
    rest = {"candidate": [{"kind": "natural_frequency", "rpm": 0.0, "mode": [1, 2, 3, 4], "sigma_hz": 0.05}]}
    d = rid.design(study, rid.candidates_from_dict(rest, study))
    assert d.message.startswith("no candidate set determines disk.separator.Ip: disk.separator.Ip does not enter")
    assert [p for p, _ in d.undeterminable] == ["disk.separator.Ip"]
    assert list(d.determined) == [True, True, False]  # the greedy set still determines the supports


BAD = [
    ({"candidate": [{"kind": "natural_frequency", "hz": 9.8, "mode": 1, "sigma_hz": 0.05}]}, "candidate[0].hz", "9.8"),
    ({"candidate": [{"kind": "natural_frequency", "rpm": 0.0, "sigma_hz": 0.05}]}, "candidate[0].mode", "missing"),
    ({"candidate": [{"kind": "frf", "sigma_rel": 0.05}]}, "candidate[0].kind", "'frf'"),
    ({"candidate": [{"kind": "natural_frequency", "mode": 1, "sigma_hz": 0.05, "cost": -1}]}, ".cost", "-1"),
    ({"candidate": [{"kind": "natural_frequency", "mode": [], "sigma_hz": 0.05}]}, "candidate[0].mode", "[]"),
    ({"candidate": [{"kind": "natural_frequency", "mode": 1, "sigma_hz": 0.05, "colour": 1}]}, "colour", "colour"),
    ({"candidate": [{"kind": "natural_frequency", "mode": 1, "sigma_hz": 0.05, "probe": 0.15}]}, "probe", "0.15"),
    ({"candidat": []}, "candidat", "candidat"),
    (
        {"candidate": [{"kind": "natural_frequency", "mode": [1, 2], "sigma_hz": 0.05}] * 2},
        "candidate[1].mode",
        "mode 1 at 0 rpm is already a candidate (c.toml.candidate[0])",
    ),
    ({"trial_weight": [{"at": 1.2, "kg_m": 0.005}]}, "c.toml.candidate", "missing"),
]


@pytest.mark.parametrize("data, field, value", BAD)
def test_bad_candidates_one_line(fitted, data, field, value):
    with pytest.raises(rid.ConfigError) as exc:
        rid.candidates_from_dict(data, fitted[0], source="c.toml")
    msg = str(exc.value)
    assert len(msg.splitlines()) == 1 and field in msg and value in msg, msg


def test_cli_bad_candidate_file_exit_2(tmp_path, capsys):
    (tmp_path / "study.toml").write_text(STUDY)
    (tmp_path / "c.toml").write_text('[[candidate]]\nkind = "natural_frequency"\nmode = [1, 0]\nsigma_hz = 0.05\n')
    assert main(["design", str(tmp_path / "study.toml"), "--candidates", str(tmp_path / "c.toml"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "c.toml.candidate[0].mode" in err and "0" in err, err
    assert "Traceback" not in err


def test_cli_json_and_no_overwrite(tmp_path, capsys, monkeypatch, chosen):
    # the command on a design computed once (its own study run is `identify`'s, tested there)
    import rotorjax.cli._design as cli

    monkeypatch.setattr(rid, "design", lambda *a, **k: chosen)
    (tmp_path / "study.toml").write_text(STUDY)
    (tmp_path / "c.toml").write_text('[[candidate]]\nkind = "natural_frequency"\nmode = [1, 2]\nsigma_hz = 0.05\n')
    out = tmp_path / "design.json"
    args = ["design", str(tmp_path / "study.toml"), "--candidates", str(tmp_path / "c.toml"), "--json", str(out)]
    assert main([*args, "--quiet"]) == 0
    doc = json.loads(out.read_text())["design"]
    assert doc["chosen"] == [dict(e) for e in chosen.entries]
    assert all(set(e) >= {"kind", "rpm", "mode", "sigma_hz"} and "hz" not in e for e in doc["chosen"])
    assert doc["determined"] == {"bearing.lower.kxx": True, "bearing.upper.kxx": True}
    assert doc["std_before"]["bearing.lower.kxx"] is None and doc["std_after"]["bearing.lower.kxx"] > 0
    assert set(doc) >= {"cost", "std_after", "interval_90_after"}
    assert "determine" in capsys.readouterr().out
    assert main([*args, "--quiet"]) == 2  # an existing file is not overwritten without --force
    assert "--force" in capsys.readouterr().err
    assert cli.to_json(chosen)["design"]["cost"] == chosen.cost


def test_verify_recovers_the_truth(chosen):
    v = rid.verify(chosen, 8, seed=1)
    assert v["runs"] == 8 and v["converged"] == 8 and v["start"] == "estimate"
    # the truth inside the 90 % interval: 8 draws, at least 5 (binomial(8, 0.9): P(< 5) < 0.5 %)
    assert all(c >= 5 for c in v["covered"].values()), v["covered"]
    for path, truth in v["truth"].items():
        assert np.median(v["recovered"][path]) == pytest.approx(truth, rel=0.1)


def test_response_curve_candidates_read():
    text = STUDY + '[[unbalance]]\nname = "separator"\nat = 1.2\nkg_m = 0.01\n'
    study = _study(text)
    data = {
        "candidate": [
            {"kind": "response_curve", "probe": [0.15, 1.2], "direction": ["x", "y"], "quantity": "velocity",
             "rpm": "300:1800:61", "sigma_rel": 0.05, "sigma_phase_deg": 5.0, "cost": 2.0},
            {"kind": "response_curve", "probe": 0.15, "direction": "major", "rpm": [600, 1200, 1800]},
        ]
    }  # fmt: skip
    cands = rid.candidates_from_dict(data, study)
    assert [(c.entry["probe"], c.entry["direction"]) for c in cands[:4]] == [
        (0.15, "x"), (0.15, "y"), (1.2, "x"), (1.2, "y")
    ]  # fmt: skip
    m = cands[0].measurement
    assert m.points == 61 and m.size == 122 and m.rpm[0] == 300.0 and m.rpm[-1] == 1800.0
    assert cands[0].cost == 2.0 and cands[0].entry["rpm"] == "300:1800:61"
    assert cands[4].measurement.size == 3 and cands[4].measurement.phase_deg is None  # no phase: amplitude alone
    for bad, field, value in [
        (dict(data["candidate"][1], sigma_phase_deg=5.0), "sigma_phase_deg", "5"),
        (dict(data["candidate"][1], rpm="1800:300:5"), "candidate[0].rpm", "'1800:300:5'"),
        (dict(data["candidate"][1], file="run.csv"), "candidate[0].file", "run.csv"),
    ]:
        with pytest.raises(rid.ConfigError) as exc:
            rid.candidates_from_dict({"candidate": [bad]}, study)
        assert field in str(exc.value) and value in str(exc.value), str(exc.value)
    with pytest.raises(rid.ConfigError, match=r"candidate\[0\]\.kind: .*\[\[unbalance\]\]"):
        rid.candidates_from_dict({"candidate": [data["candidate"][1]]}, _study())


def test_main_job_docs_block_is_rendered_from_the_results_file():
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("acww1000_design", root / "identify" / "acww1000_design.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    doc = json.loads((root / "identify" / "results" / "acww1000_design.json").read_text())
    text = (root / "docs" / "design.md").read_text()
    assert text.count(mod.BEGIN) == 1 and text.count(mod.END) == 1
    block = text.split(mod.BEGIN, 1)[1].split(mod.END, 1)[0].strip("\n")
    assert block == mod.docs_block(doc), "re-render with: python3 identify/acww1000_design.py --docs"
    assert set(doc["design"]) >= {"chosen", "cost", "determined", "std_before", "std_after", "interval_90_after"}
    assert doc["design"]["verify"]["runs"] == 20


def test_plot_curves_and_cli_plot_no_overwrite(tmp_path, capsys, monkeypatch, chosen):
    from rotorjax.identify._design_plot import design_curves

    d = chosen
    cost, std, det = design_curves(d)
    assert cost[0] == 0.0 and cost[-1] == pytest.approx(d.cost) and np.all(np.diff(cost) > 0)
    assert np.isinf(std[0]).all() and not det[0].any() and det[-1].all()
    # log scale: the dimensionless std is the std of ln x, std / x to first order
    np.testing.assert_allclose(std[-1], d.std_after / d.values, rtol=1e-12)
    assert np.all(std[-1] < 1.0)  # determined: below the singular-value-1 line
    assert np.all(np.diff(np.where(np.isinf(std), 1e300, std), axis=0) <= 1e-12 * std[1:])  # data never widen
    monkeypatch.setattr(rid, "design", lambda *a, **k: chosen)
    (tmp_path / "study.toml").write_text(STUDY)
    (tmp_path / "c.toml").write_text('[[candidate]]\nkind = "natural_frequency"\nmode = [1, 2]\nsigma_hz = 0.05\n')
    png = tmp_path / "design.png"
    args = ["design", str(tmp_path / "study.toml"), "--candidates", str(tmp_path / "c.toml"), "--plot", str(png)]
    assert main([*args, "--quiet"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    capsys.readouterr()
    png.write_bytes(b"keep")
    assert main([*args, "--quiet"]) == 2  # not overwritten without --force
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--plot" in err and "--force" in err, err
    assert png.read_bytes() == b"keep"
    assert main([*args, "--quiet", "--force"]) == 0 and png.read_bytes()[:4] == b"\x89PNG"


def _benchmark():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "design_vs_random.py"
    spec = importlib.util.spec_from_file_location("design_vs_random", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_benchmark_comparison_logic(chosen):
    # the comparison of benchmarks/design_vs_random.py on this file's design, at three budgets
    b = _benchmark()
    rng = np.random.default_rng(0)
    for budget in (None, 1, 2):
        d = chosen if budget is None else rid.with_budget(chosen, budget)
        c = b.compare(d, 20, rng)
        assert len(c["random_costs"]) == 20 and max(c["random_costs"]) <= d.cost * (1 + 1e-12)
        assert c["best_random_determined"] == max(c["random_determined"])
        assert c["determined"] == int(d.determined.sum()) and c["at_least_as_many"]
    # one candidate (cost 1) determines both parameters only for some candidates: random designs
    # of cost 1 differ, and a design that determines nothing loses the comparison
    c = b.compare(rid.with_budget(chosen, 1), 20, np.random.default_rng(1))
    assert min(c["random_determined"]) < 2 <= c["best_random_determined"]
    worse = __import__("dataclasses").replace(rid.with_budget(chosen, 1), determined=np.zeros(2, dtype=bool))
    assert not b.compare(worse, 20, np.random.default_rng(1))["at_least_as_many"]


def test_benchmark_readme_block_is_rendered_from_the_results_file():
    b = _benchmark()
    doc = json.loads(b.OUT.read_text())
    text = b.README.read_text()
    assert text.count(b.BEGIN) == 1 and text.count(b.END) == 1
    block = text.split(b.BEGIN, 1)[1].split(b.END, 1)[0].strip("\n")
    assert block == b.markdown(doc), "re-render with: python benchmarks/design_vs_random.py --readme"
    s = doc["summary"]
    assert s["studies"] >= 20 and s["at_least_as_many"] == sum(c["at_least_as_many"] for r in doc["studies"]
                                                                for c in r["cases"])  # fmt: skip
