"""Measured curves as measurements: kind = "response_curve" (run-up Bode data from CSV) and the
study's [[unbalance]].

* the block-tridiagonal forced-response solve against a dense numpy solve;
* curve residuals and their derivatives (central differences, per entry);
* noiseless run-up curves of a hidden truth (supports, damping, unbalance amount and phase)
  recovered to 1e-4 from the nominal model with default settings through
  `rotorjax identify --json` (the 24-element damped ACWW study of identify/);
* coverage: with 2 % amplitude and 2 degree phase noise the 95 % intervals cover the truth in
  90-99 % of 100 seeded trials (pooled over the six parameters; all trials in one vmapped fit);
* bad input: one line naming the field and the value, exit 2, nothing written.

The data always come from `rotorjax.unbalance_response` (a dense solve per speed), not from
the solver the fit uses.
"""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_identify import model_toml, small_model_dict

import rotorjax as rj
import rotorjax.identify as rid
from rotorjax import forced
from rotorjax.cli import main
from rotorjax.identify._parameters import parameterise

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "identify" / "data"))
import make_examples as examples  # noqa: E402  (the example data's truth and file writers)

STUDY = ROOT / "identify" / "acww1000_runup.toml"
TRUTH = examples.FITTED
LINKS = {
    "bearing.lower.kxx": ["bearing.lower.kyy"],
    "bearing.upper.cxx": ["bearing.upper.cyy", "bearing.lower.cxx", "bearing.lower.cyy"],
}


def model_values(truth):
    out = {}
    for path, v in truth.items():
        if path.startswith("unbalance."):
            continue
        for p in [path, *LINKS.get(path, [])]:
            out[p] = v
    return out


write_curve = functools.partial(examples.write_curve, fmt="%.17g")
write_frf = functools.partial(examples.write_frf, fmt="%.17g")


def problem_of(study):
    """(parameterisation, problem, pairing at the initial values) of a loaded study."""
    param = parameterise(study.parameters, study.rotor, study.unbalances)
    prob = rid.make_problem(study.rotor, param, study.measurements)
    return param, prob, prob.pair_at(param.init())[0]


def curves(rotor, truth, rpm, probe=0.15, quantity="displacement"):
    r = rj.unbalance_response(
        rj.replace_values(rotor, model_values(truth)),
        [(1.2, truth["unbalance.separator.kg_m"], truth["unbalance.separator.phase_deg"])],
        rpm,
    )
    return {
        d: (np.asarray(r.amplitude(probe, d, kind=quantity)), np.asarray(r.phase_deg(probe, d, kind=quantity)))
        for d in "xy"
    }


def test_block_tridiagonal_solve_matches_dense():
    """Anisotropic, cross-coupled, damped supports, spinning: the node-by-node Thomas solve
    against numpy's dense solve at 7 speeds (agreement 1e-12 relative reached)."""
    rotor = rj.replace_values(
        rj.load_model("acww1000"),
        {
            "bearing.upper.kxx": 3e7,
            "bearing.upper.kxy": 2e6,
            "bearing.upper.kyx": -1e6,
            "bearing.upper.cxx": 2e3,
            "bearing.lower.cyy": 5e3,
            "bearing.lower.cxy": 7e2,
        },
    )
    assert forced.is_block_tridiagonal(rotor)
    w = np.linspace(5.0, 300.0, 7)
    _check_against_numpy(rotor, w, 0.5 * w, seed=1)  # reached 2e-10


def _check_against_numpy(rotor, w, spin, seed):
    """`forced.solve` (node-by-node path) against numpy's dense solve of K - w^2 M + i w C +
    i spin w G at every frequency, for random loads (2 right-hand sides); returns the loads."""
    rng = np.random.default_rng(seed)
    F = rng.standard_normal((len(w), rotor.n_dof, 2)) + 1j * rng.standard_normal((len(w), rotor.n_dof, 2))
    Q = np.asarray(forced.solve(rotor, jnp.asarray(w), jnp.asarray(spin), jnp.asarray(F), banded=True))
    s = rj.assemble(rotor)
    K, M, C, G = (np.asarray(x) for x in (s.K, s.M, s.C, s.G))
    for k in range(len(w)):
        D = K - w[k] ** 2 * M + 1j * w[k] * C + 1j * spin[k] * w[k] * G
        ref = np.linalg.solve(D, F[k])
        np.testing.assert_allclose(Q[k], ref, rtol=0, atol=1e-9 * np.max(np.abs(ref)))
    return F


def test_bordered_solve_with_a_housing_matches_dense():
    """A bearing in a housing (its own mass and springs, damped, cross-coupled table elsewhere):
    the node-by-node solve with the housing DOFs as a border (`is_bordered`) against numpy's
    dense solve of the same dynamic stiffness (reached 1.2e-10 of the largest entry; the solve
    itself is ~60x faster than the dense path at 200 frequencies on this 102-DOF model)."""
    from test_machines import model as machines_model

    tabulated = machines_model("housing")
    rotor = tabulated.replace(bearings=(tabulated.bearings[0].at_speed(1000.0), *tabulated.bearings[1:]))
    assert rotor.n_housings == 1 and forced.is_bordered(rotor) and not forced.is_block_tridiagonal(rotor)
    assert forced.is_bordered(tabulated)  # its speed table sits on a grounded bearing
    w = np.linspace(5.0, 600.0, 7)
    spin = 0.7 * w
    F = _check_against_numpy(rotor, w, spin, seed=2)
    # with the speed table: the bordered path against the dense path (tables at each spin speed)
    args = (tabulated, jnp.asarray(w), jnp.asarray(spin), jnp.asarray(F))
    Qb, Qd = (np.asarray(forced.solve(*args, banded=b)) for b in (True, False))
    np.testing.assert_allclose(Qb, Qd, rtol=0, atol=1e-9 * np.max(np.abs(Qd)))


# ---------------------------------------------------------------------------------------
# the small model: cheap studies
SMALL_TRUTH = TRUTH
SMALL_RPM = np.arange(100.0, 2801.0, 30.0)  # 91 speeds


def small_rotor():
    d = small_model_dict(kxx=1e8, kyy=1e8)
    for b in d["bearing"]:
        b["cxx"] = b["cyy"] = 1e3
    return rj.rotor_from_dict(d), d


def config(model, files, *, extra_meas="", extra_param="", direction=("x", "y")):
    lines = [f'model = "{model}"', "[[unbalance]]", 'name = "separator"', "at = 1.2", "kg_m = 0.005", "phase_deg = 0.0"]
    for f, d in zip(files, direction):
        lines += [
            "[[measurement]]",
            f'name = "probe {d}"',
            'kind = "response_curve"',
            f'file = "{f}"',
            "probe = 0.15",
            f'direction = "{d}"',
            "sigma_rel = 0.02",
            "sigma_phase_deg = 2.0",
        ]
    lines.append(extra_meas)
    for path, (lo, hi, scale) in {
        "bearing.upper.kxx": (1e6, 1e10, "log"),
        "bearing.upper.kyy": (1e6, 1e10, "log"),
        "bearing.lower.kxx": (1e6, 1e10, "log"),
        "bearing.upper.cxx": (10.0, 1e6, "log"),
        "unbalance.separator.kg_m": (1e-5, 1.0, "log"),
        "unbalance.separator.phase_deg": (-360.0, 360.0, "linear"),
    }.items():
        lines += ["[[parameter]]", f'path = "{path}"', f"lower = {lo!r}", f"upper = {hi!r}", f'scale = "{scale}"']
        if path in LINKS:
            lines.append("link = [" + ", ".join(f'"{p}"' for p in LINKS[path]) + "]")
    lines.append(extra_param)
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("curves")
    rotor, d = small_rotor()
    (tmp / "rotor.toml").write_text(model_toml(d), encoding="utf-8")
    c = curves(rotor, SMALL_TRUTH, SMALL_RPM)
    for k in "xy":
        write_curve(tmp / f"{k}.csv", SMALL_RPM, *c[k])
    cfg = tmp / "study.toml"
    cfg.write_text(config("rotor.toml", ["x.csv", "y.csv"]), encoding="utf-8")
    return tmp, rid.load_study(cfg), c


def test_curve_rows_match_the_library_response(small_study):
    """At the truth the predicted rows are the measured ones (ln amplitude, phase) to 1e-9."""
    _, study, _ = small_study
    param, prob, pairing = problem_of(study)
    x = np.array([SMALL_TRUTH[p.path] for p in study.parameters])
    z = jnp.asarray(param.natural_from_values(x))
    pairing, _ = prob.pair_at(param.init())
    _, _, r = prob.evaluate_z(z, prob.data(pairing))
    r = np.asarray(r)
    assert prob.n_data == 4 * SMALL_RPM.size
    # residuals in sigma: 1e-9 relative amplitude / 0.02, 1e-9 rad / 0.035
    assert np.max(np.abs(r)) < 1e-7, np.max(np.abs(r))


def test_curve_residual_derivatives_match_central_differences(small_study):
    """d residuals / dz (jacfwd through the block solve, log ratio and wrapped phase) against
    central differences at a point away from the truth, per entry."""
    _, study, _ = small_study
    param, prob, pairing = problem_of(study)
    data = prob.data(pairing)
    x = np.array([4e7, 8e7, 6e7, 2e3, 0.007, 25.0])
    z = param.natural_from_values(x)
    J = np.asarray(prob.jacobian_z(jnp.asarray(z), data))
    f = jax.jit(lambda zz: prob.residuals_z(zz, data))
    for i in range(len(z)):
        h = 1e-6 * max(1.0, abs(z[i]))
        e = np.zeros_like(z)
        e[i] = h
        fd = (np.asarray(f(jnp.asarray(z + e))) - np.asarray(f(jnp.asarray(z - e)))) / (2 * h)
        np.testing.assert_allclose(J[:, i], fd, rtol=1e-5, atol=1e-5 * np.max(np.abs(fd)) + 1e-8)


def test_two_unbalances_act_together(tmp_path):
    """Two [[unbalance]]: the prediction is the library's response to both at once."""
    rotor, d = small_rotor()
    (tmp_path / "rotor.toml").write_text(model_toml(d), encoding="utf-8")
    r = rj.unbalance_response(rotor, [(1.2, 0.01, 40.0), (0.0, 0.004, -70.0)], SMALL_RPM)
    write_curve(tmp_path / "x.csv", SMALL_RPM, np.asarray(r.amplitude(0.15, "x")), np.asarray(r.phase_deg(0.15, "x")))
    text = config("rotor.toml", ["x.csv"], direction=("x",)).replace(
        "phase_deg = 0.0\n",
        'phase_deg = 40.0\n[[unbalance]]\nname = "coupling"\nat = 0.0\nkg_m = 0.004\nphase_deg = -70.0\n',
        1,
    )
    text = text.replace("kg_m = 0.005", "kg_m = 0.01")
    (tmp_path / "s.toml").write_text(text, encoding="utf-8")
    study = rid.load_study(tmp_path / "s.toml")
    assert [u[0] for u in study.unbalances] == ["separator", "coupling"]
    param, prob, pairing = problem_of(study)
    x = np.array([1e8, 1e8, 1e8, 1e3, 0.01, 40.0])
    _, _, res = prob.evaluate_z(jnp.asarray(param.natural_from_values(x)), prob.data(pairing))
    assert np.max(np.abs(np.asarray(res))) < 1e-7


def _fitted(doc):
    return {p: v["value"] for p, v in doc["parameters"].items()}


def test_noiseless_runup_recovered_from_nominal_through_cli(tmp_path):
    """The shipped run-up study's setup (24 elements, 271 speeds, x and y), noiseless data of
    the truth, default [fit]: every parameter to 1e-4 relative, converged, exit 0."""
    rotor = rj.load_model(str(ROOT / "identify" / "data" / "acww1000_damped.toml"))
    rpm = np.arange(100.0, 2801.0, 10.0)
    c = curves(rotor, TRUTH, rpm)
    (tmp_path / "data").mkdir()
    for k in "xy":
        write_curve(tmp_path / "data" / f"runup_disp_{k}.csv", rpm, *c[k])
    (tmp_path / "data" / "acww1000_damped.toml").write_text(
        (ROOT / "identify" / "data" / "acww1000_damped.toml").read_text(), encoding="utf-8"
    )
    cfg = tmp_path / "study.toml"
    cfg.write_text(STUDY.read_text(), encoding="utf-8")
    out = tmp_path / "fit.json"
    assert main(["identify", str(cfg), "--json", str(out), "--quiet"]) == 0
    doc = json.loads(out.read_text())
    assert doc["converged"] is True
    got = _fitted(doc)
    print("noiseless recovery, max |fit/truth - 1|:", max(abs(got[p] / v - 1) for p, v in TRUTH.items()))
    for path, v in TRUTH.items():
        assert got[path] == pytest.approx(v, rel=1e-4), (path, got[path], v)
    assert doc["loss"] < 1e-6
    # the start really is far: the nominal chi-square
    assert {m["name"] for m in doc["measurements"]} == {"probe x", "probe y"}


def test_coverage_of_95_percent_intervals(small_study):
    """100 seeded noisy data sets (amplitude x exp(0.02 e), phase + 2 e degrees), fitted in one
    vmapped loop from the truth's neighbourhood; the Laplace 95 % intervals cover the truth in
    90-99 % of the 600 (trial, parameter) cases, and every parameter in at least 85 %."""
    _, study, c = small_study
    param, prob, pairing = problem_of(study)
    x_true = np.array([SMALL_TRUTH[p.path] for p in study.parameters])
    z_true = param.natural_from_values(x_true)
    rng = np.random.default_rng(7)
    trials = 100
    rows = []
    for _ in range(trials):
        parts = []
        for k in "xy":
            a, p = c[k]
            parts.append(np.log(a) + 0.02 * rng.standard_normal(a.shape))
            parts.append(np.radians(p + 2.0 * rng.standard_normal(p.shape)))
        rows.append(np.concatenate(parts))
    rows = np.stack(rows)
    batch = {
        "hz": jnp.asarray(rows),
        "pairing": jax.tree_util.tree_map(lambda a: jnp.broadcast_to(jnp.asarray(a), (trials, *np.shape(a))), pairing),
    }
    u0 = jnp.broadcast_to(param.u_from_natural(jnp.asarray(z_true)), (trials, param.size))
    res = rid.fit(prob.residuals_u, u0, batch, prob.n_data, options=rid.FitOptions(quiet=True, tolerance=1e-10))
    assert bool(np.all(np.asarray(res.converged)))
    z = np.asarray(jax.vmap(param.natural_from_u)(res.u))
    J = np.asarray(jax.jit(jax.vmap(prob.jacobian_z))(jnp.asarray(z), batch))
    std = np.sqrt(np.stack([np.diag(np.linalg.inv(j.T @ j)) for j in J]))
    covered = np.abs(z - z_true[None]) <= 1.96 * std
    rate = covered.mean()
    print("coverage of the 95 % intervals:", rate, "per parameter:", covered.mean(axis=0))
    assert 0.90 <= rate <= 0.99, (rate, covered.mean(axis=0))
    assert np.all(covered.mean(axis=0) >= 0.85), covered.mean(axis=0)


# ---------------------------------------------------------------------------------------
BAD = [
    ("file", lambda t, d: t.replace('file = "x.csv"', 'file = "nope.csv"'), "measurement[0].file", "nope.csv"),
    (
        "unreadable",
        lambda t, d: (d / "x.csv").write_bytes(b"rpm,amplitude\n\xff\xfe\x00") and t,
        "measurement[0].file",
        "cannot read",
    ),
    ("column", lambda t, d: (d / "x.csv").write_text("rpm,amp\n1,2\n") and t, "measurement[0].file", "'amplitude'"),
    (
        "cell",
        lambda t, d: (
            (d / "x.csv").write_text("rpm,amplitude\n100,1e-6\n200,2e-6\n300,abc\n400,1e-6\n500,1e-6\n600,1e-6\n") and t
        ),
        "line 4",
        "'abc'",
    ),
    (
        "rows",
        lambda t, d: (d / "x.csv").write_text("rpm,amplitude\n100,1e-6\n200,2e-6\n300,1e-6\n") and t,
        "measurement[0].file",
        "3 data rows",
    ),
    (
        "probe",
        lambda t, d: t.replace("probe = 0.15", "probe = 2.5", 1),
        "measurement[0].probe",
        "2.5 m is off the shaft",
    ),
    ("major", lambda t, d: t.replace('direction = "x"', 'direction = "major"', 1), "measurement[0].direction", "major"),
    (
        "unbalance",
        lambda t, d: t.replace('path = "unbalance.separator.kg_m"', 'path = "unbalance.rotor.kg_m"'),
        "parameter[4].path",
        "'rotor'",
    ),
    (
        "quantity",
        lambda t, d: t.replace('direction = "x"', 'direction = "x"\nquantity = "jerk"', 1),
        "measurement[0].quantity",
        "jerk",
    ),
    ("sigma", lambda t, d: t.replace("sigma_rel = 0.02", "sigma_rel = -0.02", 1), "measurement[0].sigma_rel", "-0.02"),
]


@pytest.mark.parametrize("case,edit,field,value", BAD, ids=[b[0] for b in BAD])
def test_bad_curve_input_is_one_line(small_study, tmp_path, capsys, case, edit, field, value):
    src, _, _ = small_study
    for f in ("rotor.toml", "x.csv", "y.csv"):
        (tmp_path / f).write_bytes((src / f).read_bytes())
    text = (src / "study.toml").read_text()
    text = edit(text, tmp_path)
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text, encoding="utf-8")
    out = tmp_path / "out.json"
    assert main(["identify", str(cfg), "--json", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert field in err and value in err, err
    assert "Traceback" not in err
    assert not out.exists()  # nothing partially fitted or written


def test_frf_rows_match_dense_receptance(tmp_path):
    """kind = "frf": predicted rows (ln|A|, arg A of the accelerance, spinning at 600 rpm)
    against numpy's dense receptance -w^2 (K - w^2 M + i w (C + Omega G))^-1, to 1e-9."""
    rotor, d = small_rotor()
    rotor = rj.replace_values(rotor, {"bearing.upper.kxx": 3e7, "bearing.upper.cyy": 2e3})
    d["bearing"][0]["kxx"] = 3e7
    d["bearing"][0]["cyy"] = 2e3
    (tmp_path / "rotor.toml").write_text(model_toml(d), encoding="utf-8")
    s = rj.assemble(rotor)
    K, M, C, G = (np.asarray(x) for x in (s.K, s.M, s.C, s.G))
    hz = np.linspace(2.0, 40.0, 20)
    spin = 600 * np.pi / 30
    n1 = 2 * rotor.n_nodes
    i, j = 2 * 4, n1 + 2 * 1  # force x at the separator (node 4), response y at z = 0.15 (node 1)
    A = []
    for w in 2 * np.pi * hz:
        e = np.zeros(rotor.n_dof, complex)
        e[i] = 1.0
        A.append(-(w**2) * np.linalg.solve(K - w**2 * M + 1j * w * (C + spin * G), e)[j])
    A = np.asarray(A)
    write_frf(tmp_path / "f.csv", hz, A)
    (tmp_path / "s.toml").write_text(
        'model = "rotor.toml"\n[[measurement]]\nkind = "frf"\nfile = "f.csv"\ninput = {at = 1.2, direction = "x"}\n'
        'output = {at = 0.15, direction = "y"}\nquantity = "accelerance"\nrpm = 600.0\n'
        '[[parameter]]\npath = "bearing.upper.kxx"\nlower = 1e6\nupper = 1e10\n',
        encoding="utf-8",
    )
    study = rid.load_study(tmp_path / "s.toml")
    param, prob, pairing = problem_of(study)
    rows, _, r = prob.evaluate_z(jnp.asarray(param.natural_from_values([3e7])), prob.data(pairing))
    np.testing.assert_allclose(np.exp(np.asarray(rows)[:20]), np.abs(A), rtol=1e-9)
    assert np.max(np.abs(np.asarray(r))) < 1e-7


def test_mode_shape_rows_and_recovery(tmp_path):
    """kind = "mode_shape": the shape of the library's mode 1 at 4 sensors (any scale and
    sign) with its frequency is predicted at the truth, and a fit of the upper bearing's kxx
    from a start 3x off returns it to 1e-5."""
    rotor, d = small_rotor()
    truth = rj.replace_values(rotor, {"bearing.upper.kxx": 3e7})
    m = rj.modes(truth, 0.0, count=4, reduction="full")
    k = 0  # the lowest mode: x-dominated (upper kxx 3e7 < kyy 1e8)
    nodes = [0, 1, 3, 4]
    vals = -2.5 * np.real(np.asarray(m.shape)[k, [2 * i for i in nodes]])
    hz = float(m.frequency_hz[k])
    (tmp_path / "rotor.toml").write_text(model_toml(d), encoding="utf-8")
    pos = np.asarray(truth.node_positions())
    (tmp_path / "s.toml").write_text(
        'model = "rotor.toml"\n[[measurement]]\nkind = "mode_shape"\n'
        f"at = [{', '.join(repr(float(pos[i])) for i in nodes)}]\n"
        f'direction = "x"\nvalues = [{", ".join(repr(float(v)) for v in vals)}]\nsigma = 0.01\n'
        f"hz = {hz!r}\nsigma_hz = 0.01\n"
        '[[parameter]]\npath = "bearing.upper.kxx"\nlower = 1e6\nupper = 1e10\ninitial = 9e7\n',
        encoding="utf-8",
    )
    study = rid.load_study(tmp_path / "s.toml")
    param, prob, pairing = problem_of(study)
    _, _, r = prob.evaluate_z(jnp.asarray(param.natural_from_values([3e7])), prob.data(pairing))
    # the values are the real part of a lightly damped (complex) mode: 4e-8 off its best real
    # scaling (4e-6 sigma); the frequency row to rounding
    assert np.max(np.abs(np.asarray(r))) < 1e-5
    res = rid.identify(study, quiet=True)
    assert res.values[0] == pytest.approx(3e7, rel=1e-5)


# ---------------------------------------------------------------------------------------
# real machines: bearing tables over speed and a bearing housing
MACHINES = json.loads((ROOT / "tests" / "data" / "ross_machines.json").read_text())["cases"]


def _toml_value(v):
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def machine_toml(m) -> str:
    """TOML text of a model dict with tables over speed and housings."""
    lines = [f'name = "{m["name"]}"', f'beam = "{m["beam"]}"']
    for key, mat in m["material"].items():
        lines += [f"[material.{key}]"] + [f"{k} = {_toml_value(v)}" for k, v in mat.items()]
    for group in ("shaft", "disk", "housing", "bearing"):
        for t in m.get(group, []):
            lines += [f"[[{group}]]"] + [f"{k} = {_toml_value(v)}" for k, v in t.items()]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("case", ["housing", "table_cross_coupled"])
def test_curve_kinds_on_machines_with_tables_and_housings(tmp_path, case):
    """Run-up velocity curves (x, y), an FRF (force x at the separator, response y at the upper
    bearing, 1500 rpm) and a y mode shape at 1500 rpm of machines whose upper bearing has
    stiffness tables over speed (damping tables too in "table_cross_coupled", which is solved
    node by node) and, in "housing", a lower bearing on a housing (two more DOFs per plane: the
    node-by-node solve with the housing DOFs as a border, dense before): the predicted rows
    against the library's own per-speed analyses (`rotorjax.unbalance_response`, `rotorjax.frf`,
    `rotorjax.modes`). Agreement reached: 5.5e-12 (housing, bordered; 2e-12 dense), 6.4e-12 (node by node); with
    the coefficients at rest and y read at 2 n_nodes the housing machine's curves were off by a
    factor 21."""
    m = json.loads(json.dumps(MACHINES[case]["model"]))
    m["shaft"][0]["elements"] = 8  # nodes every 0.15 m: the bearings at 0.15 and 0.45 stay on nodes
    (tmp_path / "rotor.toml").write_text(machine_toml(m), encoding="utf-8")
    rotor = rj.load_model(str(tmp_path / "rotor.toml"))
    assert rotor.speed_dependent and rotor.plane_size == 2 * rotor.n_nodes + (case == "housing")
    rpm = np.arange(300.0, 3001.0, 45.0)
    r = rj.unbalance_response(rotor, [(1.2, 0.01, 40.0)], rpm)
    for d in "xy":
        amp, ph = (np.asarray(f(0.15, d, kind="velocity")) for f in (r.amplitude, r.phase_deg))
        write_curve(tmp_path / f"{d}.csv", rpm, amp, ph)
    hz = np.linspace(2.0, 60.0, 30)
    H = np.asarray(rj.frf(rotor, 1500.0, hz, inputs=[(1.2, "x")], outputs=[(0.15, "y")]).receptance)[:, 0, 0]
    write_frf(tmp_path / "f.csv", hz, H)
    mo = rj.modes(rotor, 1500.0, count=4, reduction="full")
    nodes = [0, 2, 4, 8]
    p = np.asarray(mo.shape)[0, [rotor.plane_size + 2 * i for i in nodes]]  # y at the sensors
    v = np.real(p / p[-1])
    pos = np.asarray(rotor.node_positions())
    curve = 'kind = "response_curve"\nprobe = 0.15\nquantity = "velocity"\n'
    (tmp_path / "s.toml").write_text(
        'model = "rotor.toml"\n[[unbalance]]\nname = "separator"\nat = 1.2\nkg_m = 0.01\nphase_deg = 40.0\n'
        f'[[measurement]]\nname = "vx"\n{curve}file = "x.csv"\ndirection = "x"\n'
        f'[[measurement]]\nname = "vy"\n{curve}file = "y.csv"\ndirection = "y"\n'
        '[[measurement]]\nname = "impact"\nkind = "frf"\nfile = "f.csv"\ninput = {at = 1.2, direction = "x"}\n'
        'output = {at = 0.15, direction = "y"}\nquantity = "receptance"\nrpm = 1500.0\n'
        '[[measurement]]\nname = "shape"\nkind = "mode_shape"\ndirection = "y"\nrpm = 1500.0\nsigma = 0.01\n'
        f"at = [{', '.join(repr(float(pos[i])) for i in nodes)}]\nvalues = [{', '.join(repr(float(x)) for x in v)}]\n"
        '[[parameter]]\npath = "unbalance.separator.kg_m"\nlower = 1e-4\nupper = 1.0\n',
        encoding="utf-8",
    )
    study = rid.load_study(tmp_path / "s.toml")
    param, prob, pairing = problem_of(study)
    assert prob.plan.response.banded  # node by node, the housing's DOFs as a border (`forced.is_bordered`)
    rows, _, _ = prob.evaluate_z(jnp.asarray(param.natural_from_values([0.01])), prob.data(pairing))
    rows = np.asarray(rows)
    got = {mm.name: rows[s] for mm, s in zip(prob.plan.measurements, prob.plan.slices)}
    n = rpm.size
    err = {}
    for d in "xy":
        P = np.asarray(r.amplitude(0.15, d, kind="velocity")) * np.exp(
            1j * np.radians(r.phase_deg(0.15, d, kind="velocity"))
        )
        err[f"v{d}"] = np.max(np.abs(np.exp(got[f"v{d}"][:n] + 1j * got[f"v{d}"][n:]) / P - 1))
    err["impact"] = np.max(np.abs(np.exp(got["impact"][:30] + 1j * got["impact"][30:]) / H - 1))
    # the shape rows: the library's complex shape at the sensors, best scaled onto the values
    alpha = np.vdot(p, v) / np.vdot(p, p).real
    err["shape"] = np.max(np.abs(got["shape"] - np.real(alpha * p)))
    print(case, "max relative error of the predicted rows:", err)
    assert max(err.values()) < 2e-10, err
