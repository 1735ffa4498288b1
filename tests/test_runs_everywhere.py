"""Runs on every machine: the `rotorjax` command, `identify/fit.py` and an in-process
identification as real subprocesses, with the defaults a user gets (issue 19).

XLA compiles for the CPU it runs on, so a compiler option that crashes only where the CPU has
AVX-512 (as `--xla_backend_optimization_level=1` with `--xla_cpu_use_fusion_emitters=false` did
with jaxlib 0.8.3) passes every in-process test on a machine without it and kills the process on
one with it. Each smoke job runs in a child process with the compilation cache off (a cache hit
compiles nothing), on each code-generation path the machine has:

* ``default``: what a user gets (rotorjax's compile-bound options, XLA's choice of instruction set);
* ``avx2``: the same with ``XLA_FLAGS=--xla_cpu_max_isa=AVX2``, only where the CPU has AVX-512
  (the pair then exercises both code generators; elsewhere it is skipped with the reason);
* ``xla-defaults``: ``ROTORJAX_XLA_OPTIONS=off``, the documented way out (every rotorjax-chosen
  XLA option off), in the command and in `compile_bound_jit` alike.

A child killed by a signal, or hung past its limit (a deadlock), fails the test with a message
naming the signal; it never takes a pytest worker down with it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

import rotorjax._compile as cb

ROOT = Path(__file__).resolve().parents[1]


def _has_avx512() -> bool:
    try:
        return "avx512f" in Path("/proc/cpuinfo").read_text().split()
    except OSError:  # not Linux: no way to tell, run the default path only
        return False


HAS_AVX512 = _has_avx512()
PATHS = [
    "default",
    pytest.param(
        "avx2",
        marks=pytest.mark.skipif(not HAS_AVX512, reason="the CPU has no AVX-512: the default path is the AVX2 path"),
    ),
    "xla-defaults",
]

# one fitted stiffness (four linked), one rest frequency: a fit of a few seconds
STUDY = """model = "acww1000"
[fit]
starts = 2
[[measurement]]
name = "first mode at rest"
kind = "natural_frequency"
hz = 5.5
sigma_hz = 0.05
rpm = 0.0
mode = 1
[[parameter]]
path = "bearing.lower.kxx"
lower = 1e5
upper = 1e10
scale = "log"
initial = 1e8
link = ["bearing.lower.kyy", "bearing.upper.kxx", "bearing.upper.kyy"]
"""

IN_PROCESS = """
import rotorjax.identify as rid
res = rid.identify(rid.load_study({study!r}), quiet=True)
assert res.converged, res.message
print("converged", res.loss)
"""


def _environment(path: str, tmp_path: Path) -> dict:
    """A user's environment: no XLA settings of ours, no compilation cache; then the path's."""
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", cb.OPTIONS_VARIABLE, "ROTORJAX_COMMAND")}
    env["ROTORJAX_CACHE_DIR"] = "off"
    env["MPLBACKEND"] = "Agg"
    if path == "avx2":
        env["XLA_FLAGS"] = "--xla_cpu_max_isa=AVX2"
    elif path == "xla-defaults":
        env[cb.OPTIONS_VARIABLE] = "off"
    return env


def run_child(argv: list, env: dict, cwd: Path, timeout: float = 240.0) -> subprocess.CompletedProcess:
    """Run argv; a signal death or a hang fails the calling test, naming the signal."""
    try:
        p = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, env=env, cwd=cwd)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{' '.join(argv[-3:])}: no answer in {timeout:.0f} s (hung: a deadlock?)")
    if p.returncode < 0:
        name = signal.Signals(-p.returncode).name
        pytest.fail(
            f"{' '.join(argv)}: killed by {name} (signal {-p.returncode}); XLA_FLAGS={env.get('XLA_FLAGS', '')!r}, "
            f"{cb.OPTIONS_VARIABLE}={env.get(cb.OPTIONS_VARIABLE, '')!r}\n{p.stderr[-2000:]}"
        )
    return p


def _rotorjax(*args) -> list:
    return [sys.executable, "-m", "rotorjax.cli", *args]


@pytest.fixture
def study(tmp_path):
    path = tmp_path / "smoke.toml"
    path.write_text(STUDY, encoding="utf-8")
    return path


@pytest.mark.parametrize("path", PATHS)
def test_command_modes_and_campbell(path, tmp_path):
    env = _environment(path, tmp_path)
    p = run_child(_rotorjax("modes", "acww1000", "--rpm", "1800", "--json"), env, tmp_path)
    assert p.returncode == 0, p.stderr
    assert '"frequency_hz"' in p.stdout
    p = run_child(_rotorjax("campbell", "acww1000", "--rpm", "0:1800:4", "--json", "-"), env, tmp_path)
    assert p.returncode == 0, p.stderr


@pytest.mark.parametrize("path", PATHS)
def test_command_identify_and_main_job_script(path, tmp_path, study):
    env = _environment(path, tmp_path)
    p = run_child(_rotorjax("identify", str(study), "--quiet"), env, tmp_path)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    p = run_child([sys.executable, str(ROOT / "identify" / "fit.py"), str(study), "--quiet"], env, tmp_path)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]


@pytest.mark.parametrize("path", PATHS)
def test_identification_in_process(path, tmp_path, study):
    """`rotorjax.identify.identify` in a plain Python process (not the command): its programs
    carry the compile-bound options per program (`compile_bound_jit`), which XLA_FLAGS does not
    reach; ``ROTORJAX_XLA_OPTIONS=off`` must."""
    env = _environment(path, tmp_path)
    p = run_child([sys.executable, "-c", IN_PROCESS.format(study=str(study))], env, tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.startswith("converged"), p.stdout


def test_the_way_out_turns_every_chosen_option_off():
    """``ROTORJAX_XLA_OPTIONS=off``: no XLA option from rotorjax, in the command's flags and in
    `compile_bound_jit`'s per-program options alike; a bad value is one line naming it."""
    assert cb.compile_bound_options({cb.OPTIONS_VARIABLE: "off"}) == {}
    assert cb.command_xla_flags({cb.OPTIONS_VARIABLE: "OFF"}) == []
    assert cb.compile_bound_options({}) == {"xla_backend_optimization_level": 1}
    assert cb.compile_bound_options({cb.OPTIONS_VARIABLE: "compile-bound"}) == {"xla_backend_optimization_level": 1}
    with pytest.raises(cb.CompileOptionsError, match=r"ROTORJAX_XLA_OPTIONS: 'fast' is not one of") as exc:
        cb.compile_bound_options({cb.OPTIONS_VARIABLE: "fast"})
    assert isinstance(exc.value, ValueError) and "\n" not in str(exc.value)


def test_a_bad_way_out_value_exits_2_with_one_line(tmp_path):
    env = _environment("default", tmp_path)
    env[cb.OPTIONS_VARIABLE] = "fast"
    p = run_child(_rotorjax("modes", "acww1000", "--rpm", "0"), env, tmp_path, timeout=120)
    assert p.returncode == 2
    assert (
        p.stderr.strip()
        == "rotorjax: error: ROTORJAX_XLA_OPTIONS: 'fast' is not one of compile-bound, off (off: XLA's own defaults)"
    )


def test_no_option_pair_known_to_crash_is_chosen():
    """The pair that crashed XLA:CPU on AVX-512 (level 1 with the classic emitters) is never a
    default again: a guard on the table itself, for machines without AVX-512, where the
    subprocess runs above cannot see the crash."""
    names = {name for name, _, _ in cb.COMPILE_BOUND}
    assert "xla_cpu_use_fusion_emitters" not in names
