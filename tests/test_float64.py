"""No import-time global switch (rotorjax._float64): `import rotorjax` leaves jax_enable_x64 as
the user had it, and rotorjax still computes in float64. The test process has x64 on
(conftest.py), so the x64-off checks run in a fresh Python process."""

import inspect
import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pytest

import rotorjax as rj
import rotorjax.identify as rid
from rotorjax._float64 import MESSAGE, Float64Error, float64

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = r"""
import json
import jax, jax.numpy as jnp
import rotorjax as rj
import rotorjax.identify as rid

out = {"after_import": bool(jax.config.jax_enable_x64)}
rotor = rj.examples.acww1000()
dt = out["dtypes"] = {}
m = rj.modes(rotor, 1800.0)
dt["modes"] = str(m.frequency_hz.dtype)
dt["modes.log_decrement"] = str(m.log_decrement.dtype)
out["whirl_labels"] = m.whirl_labels()[:2]
dt["campbell"] = str(rj.campbell(rotor, jnp.linspace(0.0, 3000.0, 4)).frequency_hz.dtype)
cs = rj.critical_speeds(rotor)
dt["critical_speeds"] = str(cs.hz.dtype)
out["listed"] = type(cs.listed()[0][0]).__name__
ur = rj.unbalance_response(rotor, rj.Unbalance(0.6, 1e-4, 0.0), jnp.linspace(100.0, 3000.0, 5))
dt["unbalance_response"] = str(ur.q.dtype)
dt["unbalance_response.rpm"] = str(ur.rpm.dtype)
dt["unbalance_response.amplitude"] = str(ur.amplitude(0.6).dtype)
h = rj.frf(rotor, 1800.0, jnp.array([5.0, 10.0]), inputs=(0.6, "x"), outputs=(0.6, "x"))
dt["frf"] = str(h.receptance.dtype)
dt["frf.magnitude"] = str(h.magnitude.dtype)
dt["assemble"] = str(rj.assemble(rotor, 1800.0).K.dtype)
f1 = float(m.frequency_hz[0])
study = rid.Study(
    source="test", rotor=rotor, model="acww1000",
    measurements=(rid.natural_frequency(f1 * 1.05, 0.05, rpm=1800.0, mode=1, name="m1"),),
    parameters=(rid.Parameter("bearing.lower.kxx", 1e6, 1e10, link=("bearing.lower.kyy",)),),
    options=rid.FitOptions(), starts=1,
)
res = rid.identify(study, quiet=True)
dt["identify.values"] = str(res.values.dtype)
dt["identify.predicted"] = str(res.predicted.dtype)
dt["identify.std"] = str(res.uncertainty.std.dtype)
dt["identify.residual_hz"] = str(res.residual_hz.dtype)
out["identify_converged"] = bool(res.converged)
out["after_calls"] = bool(jax.config.jax_enable_x64)
out["user_op"] = str((jnp.ones(3) * 2.0).dtype)
try:
    jax.jit(lambda k: rj.modes(rj.replace_values(rotor, {"bearing.lower.kxx": k})).frequency_hz[0])(1e8)
    out["traced"] = None
except rj.Float64Error as exc:
    out["traced"] = [type(exc).__name__, isinstance(exc, rj.RotorjaxError), str(exc)]
with jax.enable_x64(True):
    g = jax.grad(lambda k: rj.modes(rj.replace_values(rotor, {"bearing.lower.kxx": k})).frequency_hz[0])(1e8)
out["grad_under_context"] = [str(g.dtype), bool(jnp.isfinite(g))]
out["after_all"] = bool(jax.config.jax_enable_x64)
print("RESULT " + json.dumps(out))
"""


def _env():
    env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"}
    env.update(PYTHONPATH=str(ROOT), ROTORJAX_CACHE_DIR="off", OPENBLAS_NUM_THREADS="1", JAX_PLATFORMS="cpu")
    return env


def _run(code):
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=_env(), timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    line = [x for x in p.stdout.splitlines() if x.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT ") :])


@pytest.fixture(scope="module")
def x64_off():
    return _run(SCRIPT)


def test_import_leaves_x64_off(x64_off):
    assert x64_off["after_import"] is False
    assert x64_off["after_calls"] is False and x64_off["after_all"] is False


def test_results_are_float64_with_x64_off(x64_off):
    wrong = {k: v for k, v in x64_off["dtypes"].items() if v not in ("float64", "complex128")}
    assert not wrong, wrong
    assert x64_off["whirl_labels"] and x64_off["listed"] == "float"
    assert x64_off["identify_converged"]


def test_users_own_arrays_follow_their_setting(x64_off):
    assert x64_off["user_op"] == "float32"


def test_inside_a_trace_with_x64_off_is_one_line_error(x64_off):
    name, is_rotorjax_error, message = x64_off["traced"]
    assert name == "Float64Error" and is_rotorjax_error
    assert message == MESSAGE and "\n" not in message
    assert 'jax.config.update("jax_enable_x64", True)' in message and "jax.enable_x64(True)" in message


def test_transformations_work_under_enable_x64_context(x64_off):
    assert x64_off["grad_under_context"] == ["float64", True]


def test_cli_enables_x64_for_its_own_process():
    code = (
        "import jax, rotorjax\nfrom rotorjax.cli import main\n"
        "before = bool(jax.config.jax_enable_x64)\nrc = main(['modes', 'acww1000', '--rpm', '1800'])\n"
        "import json; print('RESULT ' + json.dumps([before, rc, bool(jax.config.jax_enable_x64)]))"
    )
    assert _run(code) == [False, 0, True]


# in-process (x64 on): the wrappers are transparent
def _exported():
    for mod in (rj, rid):
        for name in mod.__all__:
            yield mod, name, getattr(mod, name)


def test_every_exported_function_and_method_is_wrapped():
    missing = []
    for mod, name, obj in _exported():
        if inspect.isfunction(obj) and not getattr(obj, "__rotorjax_float64__", False):
            missing.append(f"{mod.__name__}.{name}")
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for attr, member in vars(obj).items():
                fn = member.fget if isinstance(member, property) else getattr(member, "func", member)
                if not attr.startswith("_") and inspect.isfunction(fn) and not hasattr(fn, "__rotorjax_float64__"):
                    missing.append(f"{mod.__name__}.{name}.{attr}")
    if not getattr(rj.examples.acww1000, "__rotorjax_float64__", False):
        missing.append("rotorjax.examples.acww1000")
    assert not missing, missing


def test_wrapper_keeps_signature_and_docstring():
    assert inspect.signature(rj.modes) == inspect.signature(rj.modes.__wrapped__)
    assert rj.modes.__doc__ == rj.modes.__wrapped__.__doc__ and rj.modes.__name__ == "modes"
    assert float64(rj.modes) is rj.modes  # idempotent


def test_x64_on_is_the_plain_function(acww):
    assert jax.config.jax_enable_x64
    k = jax.jit(lambda k: rj.modes(rj.replace_values(acww, {"bearing.lower.kxx": k}), 1800.0).frequency_hz[0])(1e8)
    assert k.dtype == np.float64


def test_error_class_is_a_rotorjax_error():
    assert issubclass(Float64Error, rj.RotorjaxError) and rj.Float64Error is Float64Error
