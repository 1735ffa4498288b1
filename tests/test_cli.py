"""The CLI contract (JSON keys, types, order, counts), exit code 2 with one
stderr line for every bad input, and output files never overwritten without --force."""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
from test_model import BAD, BAD_IDS, BASE, write_model

import rotorjax as rj
from rotorjax.cli import main

WHIRL = {"forward", "backward", "none"}
SOLVERS = {"isotropic", "hermitian", "general"}


def run(capsys, *argv):
    """main(argv) in-process -> (exit code, stdout, stderr); argparse errors exit via SystemExit."""
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def one_line_error(code, out, err, *expected):
    assert code == 2
    assert out == ""
    assert err.endswith("\n") and "\n" not in err[:-1] and "Traceback" not in err, err
    assert "error" in err
    for s in expected:
        assert s in err, (s, err)


def is_float(x):
    return isinstance(x, float) and np.isfinite(x)


# ------------------------------------------------------------------------------ JSON contract
def test_modes_json(capsys, acww):
    code, out, err = run(capsys, "modes", "acww1000", "--rpm", "1800", "--json")
    assert code == 0 and err == ""
    doc = json.loads(out)
    assert set(doc) == {"rpm", "solver", "method", "error_estimate", "modes"}
    assert doc["method"] == "full" and doc["error_estimate"] == 0.0
    assert doc["rpm"] == 1800.0 and isinstance(doc["rpm"], float)
    assert doc["solver"] == "isotropic"
    assert len(doc["modes"]) == 6  # default count
    for m in doc["modes"]:
        assert set(m) == {"frequency_hz", "whirl", "damping_ratio", "log_dec"}
        assert is_float(m["frequency_hz"]) and is_float(m["damping_ratio"]) and m["whirl"] in WHIRL
    f = [m["frequency_hz"] for m in doc["modes"]]
    assert f == sorted(f)
    ref = rj.modes(acww, 1800.0)
    np.testing.assert_allclose(f, ref.frequency_hz, rtol=1e-15)  # JSON floats round-trip
    assert [m["whirl"] for m in doc["modes"]] == ["backward", "forward"] * 3
    assert all(m["damping_ratio"] == 0.0 for m in doc["modes"])


def test_modes_json_at_rest_counts_pairs_as_two(capsys):
    code, out, _ = run(capsys, "modes", "acww1000", "--count", "3", "--json")
    doc = json.loads(out)
    assert code == 0 and doc["rpm"] == 0.0 and len(doc["modes"]) == 3
    f = [m["frequency_hz"] for m in doc["modes"]]
    # a degenerate pair: equal to rounding (1.2e-12 apart on some CPUs; an anisotropy splits by >= 1e-6)
    assert f[0] == pytest.approx(f[1], rel=1e-10) and f[2] > 4 * f[1]  # 9.81, 9.81, 41.6 Hz
    assert [m["whirl"] for m in doc["modes"]] == ["none"] * 3


def test_modes_json_damped_model(capsys, tmp_path):
    model = dict(BASE, bearing=[dict(b, cxx=5e3, cyy=5e3) for b in BASE["bearing"]])
    path = write_model(tmp_path, model)
    code, out, _ = run(capsys, "modes", str(path), "--rpm", "3000", "--count", "4", "--json")
    doc = json.loads(out)
    assert code == 0 and doc["solver"] == "general"
    ref = rj.modes(rj.load_model(path), 3000.0, count=4)
    np.testing.assert_allclose([m["damping_ratio"] for m in doc["modes"]], ref.damping_ratio, rtol=1e-15)
    assert all(m["damping_ratio"] > 0 for m in doc["modes"])


def test_campbell_json(capsys, tmp_path, acww):
    code, out, err = run(capsys, "campbell", "acww1000", "--rpm", "0:3000:4", "--count", "4", "--json", "-")
    assert code == 0 and err == ""
    doc = json.loads(out)
    # the contract's keys; "solver" is the one addition (as in `modes`)
    assert (
        {"rpm", "frequency_hz", "whirl"}
        <= set(doc)
        <= {"rpm", "frequency_hz", "whirl", "solver", "method", "error_estimate"}
    )
    assert doc["rpm"] == [0.0, 1000.0, 2000.0, 3000.0]
    assert len(doc["frequency_hz"]) == len(doc["whirl"]) == 4  # speeds x branches
    assert all(len(row) == 4 and all(is_float(x) for x in row) for row in doc["frequency_hz"])
    assert all(len(row) == 4 and all(w in WHIRL for w in row) for row in doc["whirl"])
    assert doc["whirl"][-1] == ["backward", "forward", "backward", "forward"]
    ref = rj.campbell(acww, np.array([0.0, 1000.0, 2000.0, 3000.0]), count=4)
    np.testing.assert_allclose(doc["frequency_hz"], ref.frequency_hz, rtol=1e-15)
    # to a file: the same document, and a readable table on stdout
    target = tmp_path / "c.json"
    code, out, _ = run(capsys, "campbell", "acww1000", "--rpm", "0:3000:4", "--count", "4", "--json", str(target))
    assert code == 0 and json.loads(target.read_text()) == doc
    assert "rpm" in out and "branch 1" in out and "3000" in out


def test_critical_json(capsys):
    code, out, err = run(capsys, "critical", "acww1000", "--max-rpm", "2000", "--json")
    assert code == 0 and err == ""
    doc = json.loads(out)
    assert (
        {"order", "critical_speeds"}
        <= set(doc)
        <= {"order", "critical_speeds", "solver", "undamped", "method", "error_estimate"}
    )
    assert doc["solver"] == "isotropic" and doc["undamped"] is False
    assert doc["order"] == 1.0
    cs = doc["critical_speeds"]
    assert all(set(c) == {"rpm", "whirl"} and is_float(c["rpm"]) and c["whirl"] in {"forward", "backward"} for c in cs)
    rpm = [c["rpm"] for c in cs]
    assert rpm == sorted(rpm) and max(rpm) <= 2000.0
    np.testing.assert_allclose(rpm, [514.93, 689.31, 1909.58], atol=0.006)  # ROSS 3.1.0
    assert [c["whirl"] for c in cs] == ["backward", "forward", "backward"]
    code, out, _ = run(capsys, "critical", "acww1000", "--max-rpm", "2000", "--order", "2", "--json")
    doc2 = json.loads(out)
    assert code == 0 and doc2["order"] == 2.0 and doc2["critical_speeds"][0]["rpm"] < rpm[0]


def test_tables_without_json(capsys):
    code, out, _ = run(capsys, "modes", "acww1000", "--rpm", "1800")
    assert code == 0 and "13.909516" in out and "forward" in out and "frequency [Hz]" in out
    code, out, _ = run(capsys, "critical", "acww1000", "--max-rpm", "2000")
    assert code == 0 and "689.31" in out and "backward" in out


# ------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize("case, model, expected", BAD, ids=BAD_IDS)
def test_bad_model_exits_2_with_one_line(capsys, tmp_path, case, model, expected):
    path = write_model(tmp_path, model)
    one_line_error(*run(capsys, "modes", str(path), "--json"), "rotorjax modes: error:", *expected)


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["campbell", "acww1000", "--rpm", "0:100"], "START:STOP:NUM"),
        (["campbell", "acww1000", "--rpm", "a:b:c"], "'a:b:c'"),
        (["campbell", "acww1000", "--rpm", "100:0:5"], "'100:0:5'"),
        (["campbell", "acww1000", "--rpm", "0:100:0"], "'0:100:0'"),
        (["campbell", "acww1000", "--rpm", "0:100:2.5"], "'0:100:2.5'"),
        (["campbell", "acww1000", "--rpm=-10:100:5"], "'-10:100:5'"),
        (["campbell", "acww1000", "--rpm", "0:nan:5"], "'0:nan:5'"),
        (["campbell", "acww1000", "--rpm", "0:inf:5"], "'0:inf:5'"),
        (["campbell", "acww1000"], "--rpm"),
        (["modes", "acww1000", "--rpm", "abc"], "'abc'"),
        (["modes", "acww1000", "--rpm", "-5"], "'-5'"),
        (["modes", "acww1000", "--rpm", "nan"], "'nan'"),
        (["modes", "acww1000", "--rpm", "inf"], "'inf'"),
        (["modes", "acww1000", "--count", "0"], "'0'"),
        (["critical", "acww1000", "--max-rpm", "0"], "'0'"),
        (["critical", "acww1000", "--order", "-1"], "'-1'"),
        (["modes", "acww1000", "--solver", "fast"], "'fast'"),
        (["modes", "no_such_model.toml"], "no_such_model.toml"),
        (["frobnicate"], "frobnicate"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(capsys, argv, expected):
    one_line_error(*run(capsys, *argv), expected)


def test_solver_that_cannot_solve_the_model(capsys, tmp_path):
    path = write_model(tmp_path, dict(BASE, bearing=[dict(b, kyy=5e7) for b in BASE["bearing"]]))
    one_line_error(*run(capsys, "modes", str(path), "--solver", "isotropic"), "solver", "'isotropic'")


def test_existing_output_needs_force(capsys, tmp_path):
    target = tmp_path / "c.json"
    target.write_text("precious\n")
    one_line_error(
        *run(capsys, "campbell", "acww1000", "--rpm", "0:1000:2", "--json", str(target)), "--json", "--force"
    )
    assert target.read_text() == "precious\n"
    plot = tmp_path / "c.png"
    plot.write_bytes(b"precious")
    one_line_error(*run(capsys, "campbell", "acww1000", "--rpm", "0:1000:2", "--plot", str(plot)), "--plot", "--force")
    one_line_error(*run(capsys, "modes", "acww1000", "--plot", str(plot)), "--plot", "--force")
    assert plot.read_bytes() == b"precious"
    one_line_error(
        *run(capsys, "campbell", "acww1000", "--rpm", "0:1000:2", "--json", str(tmp_path / "no" / "c.json")),
        "does not exist",
    )
    code, _, _ = run(
        capsys, "campbell", "acww1000", "--rpm", "0:1000:2", "--count", "4", "--json", str(target), "--force"
    )
    assert code == 0 and len(json.loads(target.read_text())["rpm"]) == 2


def test_console_script_exit_code_and_no_traceback(tmp_path):
    """The installed `rotorjax` script, as a user runs it: exit 2, one line, no traceback."""
    path = write_model(tmp_path, dict(BASE, shaft=[dict(BASE["shaft"][0], lenght=0.3)]))
    exe = shutil.which("rotorjax")
    cmd = [exe] if exe else [sys.executable, "-m", "rotorjax.cli"]
    p = subprocess.run([*cmd, "modes", str(path), "--json"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert "unknown key 'lenght'" in p.stderr


def test_compilation_cache_runs_are_quiet(tmp_path):
    """A second run loads its programs from the persistent cache; XLA's spurious per-entry
    error lines about CPU tuning attributes (jax-ml/jax#38445) must not reach the user."""
    import os

    env = {k: v for k, v in os.environ.items() if k != "TF_CPP_MIN_LOG_LEVEL"}
    env["ROTORJAX_CACHE_DIR"] = str(tmp_path / "cache")
    cmd = [sys.executable, "-m", "rotorjax.cli", "critical", "acww1000", "--json"]
    for _ in range(2):
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
        assert p.returncode == 0, p.stderr
        assert p.stderr == "", p.stderr[:300]
        assert json.loads(p.stdout)["method"] == "full"
    assert any((tmp_path / "cache").iterdir())  # the cache was written


def test_command_process_defaults_keep_the_users_settings(monkeypatch):
    """The command's process defaults (`rotorjax._command_environment`): quiet XLA log,
    single-threaded OpenBLAS and the compile-bound XLA options (`rotorjax._compile`), each only
    where the user set nothing; options the installed jaxlib does not know are left out."""
    import rotorjax._compile as cb

    env = {}
    rj._command_environment(env)
    assert env["TF_CPP_MIN_LOG_LEVEL"] == "3" and env["OPENBLAS_NUM_THREADS"] == "1"
    assert env["XLA_FLAGS"].split() == ["--xla_backend_optimization_level=1"]
    env = {"XLA_FLAGS": "--xla_backend_optimization_level=3 --foo=1", "OPENBLAS_NUM_THREADS": "4"}
    rj._command_environment(env)
    assert env["OPENBLAS_NUM_THREADS"] == "4"
    assert env["XLA_FLAGS"].split() == ["--xla_backend_optimization_level=3", "--foo=1"]
    env = {"ROTORJAX_XLA_OPTIONS": "off"}  # the way out: XLA's own defaults
    rj._command_environment(env)
    assert "XLA_FLAGS" not in env and env["OPENBLAS_NUM_THREADS"] == "1"
    monkeypatch.delenv("ROTORJAX_XLA_OPTIONS", raising=False)
    monkeypatch.setattr(cb, "COMPILE_BOUND", (*cb.COMPILE_BOUND, ("xla_future_option", True, (9, 0))))
    monkeypatch.setattr(cb, "_jaxlib_version", lambda: (0, 7))
    assert cb.compile_bound_options() == {"xla_backend_optimization_level": 1}
    monkeypatch.setattr(cb, "_jaxlib_version", lambda: None)
    assert cb.command_xla_flags() == []


def test_compile_bound_programs_nest_under_a_users_transformations():
    """A compile-bound program (`rotorjax._compile.compile_bound_jit`, compiler options on the
    CPU) still works under a user's jit, vmap and grad, where JAX allows options only on
    top-level programs: inside a trace it is the plain jit, also when it is passed constants."""
    import jax
    import jax.numpy as jnp

    from rotorjax._compile import compile_bound_jit

    f = compile_bound_jit(lambda x: jnp.sin(x) * x)
    x = jnp.linspace(0.1, 1.0, 5)
    ref = np.sin(np.asarray(x)) * np.asarray(x)
    np.testing.assert_allclose(f(x), ref, rtol=1e-15)
    np.testing.assert_allclose(jax.jit(f)(x), ref, rtol=1e-15)
    np.testing.assert_allclose(jax.vmap(f)(x), ref, rtol=1e-15)
    np.testing.assert_allclose(jax.jit(lambda: f(x))(), ref, rtol=1e-15)  # constants inside a trace
    g = jax.grad(lambda v: f(v).sum())(x)
    np.testing.assert_allclose(g, np.cos(np.asarray(x)) * np.asarray(x) + np.sin(np.asarray(x)), rtol=1e-14)
    assert f.lower(x).compile()(x).shape == (5,)
