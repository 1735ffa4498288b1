"""Batched studies (`rotorjax.batch_modes`, `batch_critical_speeds`, `batch_campbell`) against
per-sample calls of the public analyses, chunking, bad samples, and sharding over 4 devices.

Tolerance: the eigensolvers' rounding is absolute, eps ||A|| with ||A|| set by the highest
mode of the full mesh, so two valid roundings of the same eigenproblem (a vmapped, traced
batch and a per-sample call compile to different programs) differ by up to 1e-11 relative on
the lowest mode and 6e-13 of the largest reported value. Results are compared to 1e-12 of the
largest value of each row (measured: 5.7e-13 modes, 2e-13 critical speeds, 3e-13 Campbell).
"""

import os
import subprocess
import sys
import textwrap

import jax
import numpy as np
import pytest

import rotorjax as rj

B = 16
RPM = 1800.0
CAMPBELL_RPM = np.linspace(0.0, 6000.0, 7)
LINKED = "bearing.lower.kxx,bearing.lower.kyy"


def row_close(a, b, rtol=1e-12):
    """|a - b| <= rtol * max |b| per sample row (a, b: (B, ...))."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape and np.all(np.isfinite(b))
    scale = np.max(np.abs(b).reshape(len(b), -1), axis=1)
    err = np.max(np.abs(a - b).reshape(len(b), -1), axis=1) / scale
    assert err.max() <= rtol, err.max()
    return err.max()


@pytest.fixture(scope="module")
def samples():
    rng = np.random.default_rng(7)
    k = 1e8 * (1 + 0.3 * rng.uniform(-1, 1, B))
    Id = 19.95 * (1 + 0.2 * rng.uniform(-1, 1, B))
    return {LINKED: k, "disk.separator.Id": Id}


def variants(rotor, samples):
    k, Id = samples[LINKED], samples["disk.separator.Id"]
    return [
        rj.replace_values(
            rotor,
            {"bearing.lower.kxx": float(k[i]), "bearing.lower.kyy": float(k[i]), "disk.separator.Id": float(Id[i])},
        )
        for i in range(B)
    ]


@pytest.fixture(scope="module")
def per_sample(acww, samples):
    rs = variants(acww, samples)
    assert all(r.structure == "isotropic" for r in rs)
    modes = [rj.modes(r, RPM, count=6) for r in rs]
    crit = [rj.critical_speeds(r) for r in rs]
    return rs, modes, crit


@pytest.fixture(scope="module")
def batched(acww, samples):
    return rj.batch_modes(acww, samples, rpm=RPM, count=6)


def test_batch_modes_equal_per_sample(per_sample, batched):
    _, modes, _ = per_sample
    f = np.stack([np.asarray(m.frequency_hz) for m in modes])
    # a result pytree: the arrays are its leaves, the solver path its static metadata
    assert isinstance(batched, rj.BatchModes) and batched.solver == "isotropic"
    assert len(jax.tree_util.tree_leaves(batched)) == 4  # rpm, frequency_hz, whirl, damping_ratio
    assert batched.frequency_hz.shape == (B, 6)
    print("modes", row_close(batched.frequency_hz, f))
    np.testing.assert_array_equal(batched.whirl, np.stack([np.asarray(m.whirl) for m in modes]))
    np.testing.assert_array_equal(batched.damping_ratio, 0.0)  # isotropic, undamped
    assert np.ptp(f[:, 0]) > 0.02 * f[:, 0].mean()  # the variants really differ (5 %)


def test_batch_critical_speeds_equal_per_sample(acww, samples, per_sample):
    _, _, crit = per_sample
    out = rj.batch_critical_speeds(acww, samples)
    rpm = np.stack([np.asarray(c.rpm) for c in crit])
    whirl = np.stack([np.asarray(c.whirl) for c in crit])
    np.testing.assert_array_equal(np.isinf(out.rpm), np.isinf(rpm))  # same inf padding
    # the 6 lowest (500 .. 23000 rpm); higher ones carry eps (w / w_1)^2 noise of the inverse form
    print("critical", row_close(out.rpm[:, :6], rpm[:, :6]))
    np.testing.assert_array_equal(out.whirl[:, :6], whirl[:, :6])
    assert np.ptp(rpm[:, 0]) > 0.02 * rpm[:, 0].mean()


def test_batch_campbell_equal_per_sample(acww, samples, per_sample):
    rs = per_sample[0]
    out = rj.batch_campbell(acww, samples, CAMPBELL_RPM, count=6)  # "auto": reduced, (5, 3)
    nominal = rj.campbell(acww, CAMPBELL_RPM, count=6)
    assert nominal.method == "reduced(m=5,q=3)"
    ref = [rj.campbell(r, CAMPBELL_RPM, count=6, reduction=(5, 3)) for r in rs]
    f = np.stack([np.asarray(c.frequency_hz) for c in ref])
    assert out.frequency_hz.shape == (B, 7, 6)
    print("campbell", row_close(out.frequency_hz, f))
    np.testing.assert_array_equal(out.whirl, np.stack([np.asarray(c.whirl) for c in ref]))
    # each variant rebuilt its own basis: within the reduction's accuracy of the full models
    full = np.stack([np.asarray(rj.campbell(r, CAMPBELL_RPM, count=6, reduction="full").frequency_hz) for r in rs])
    np.testing.assert_allclose(out.frequency_hz, full, rtol=1e-6)  # the default tolerance


def test_kxx_alone_uses_the_hermitian_solver(acww):
    """kxx varied alone breaks the isotropic model's symmetry: every variant is solved on the
    Hermitian path and equals a per-sample Hermitian solve (the isotropic path would give the
    circular-whirl approximation, 1e-3 off here)."""
    k = 1e8 * np.linspace(0.5, 1.5, B)
    out = rj.batch_modes(acww, {"bearing.lower.kxx": k}, rpm=RPM, count=6)
    ref = [
        rj.modes(rj.replace_values(acww, {"bearing.lower.kxx": float(x)}), RPM, count=6, solver="hermitian") for x in k
    ]
    f = np.stack([np.asarray(m.frequency_hz) for m in ref])
    print("kxx alone", row_close(out.frequency_hz, f))
    np.testing.assert_array_equal(out.whirl, np.stack([np.asarray(m.whirl) for m in ref]))
    # not the isotropic answer: sample 0 (kxx = 0.5 kyy) solved as if kyy = kxx differs
    iso = rj.modes(rj.replace_values(acww, {"bearing.lower.kxx": k[0], "bearing.lower.kyy": k[0]}), RPM, count=6)
    assert np.max(np.abs(out.frequency_hz[0] / np.asarray(iso.frequency_hz) - 1)) > 1e-2


@pytest.mark.parametrize("chunk_size", [5, 16])  # 5: 4 chunks, the last padded; 16: one
def test_chunking_gives_identical_results(acww, samples, batched, chunk_size):
    out = rj.batch_modes(acww, samples, rpm=RPM, count=6, chunk_size=chunk_size)
    for key in ("frequency_hz", "whirl", "damping_ratio"):
        np.testing.assert_array_equal(getattr(out, key), getattr(batched, key))


def test_progress_bar(acww, samples, capsys):
    rj.batch_modes(acww, samples, rpm=RPM, count=6, chunk_size=5, progress=True)
    err = capsys.readouterr().err
    assert "modes: [" in err and "16/16 samples" in err and err.count("\r") == 4  # 4 chunks


@pytest.mark.parametrize(
    "bad, error, message",
    [
        ({"disk.nothing.Id": np.ones(3)}, rj.ModelError, "path: 'disk.nothing.Id': no disk 'nothing'"),
        (
            {"bearing.lower.kxx,bearing.lower.kzz": np.ones(3)},
            rj.ModelError,
            "path: 'bearing.lower.kzz': unknown field 'kzz'",
        ),
        (
            {LINKED: np.ones(3) * 1e8, "disk.separator.Id": np.ones(4) * 20},
            rj.AnalysisError,
            "samples['disk.separator.Id']: 4 samples, others have 3",
        ),
        ({LINKED: np.array([1e8, np.nan, 1e8])}, rj.AnalysisError, f"samples[{LINKED!r}]: values must be finite"),
        ({LINKED: np.array([1e8, np.inf])}, rj.AnalysisError, f"samples[{LINKED!r}]: values must be finite"),
        ({LINKED: np.ones((2, 3))}, rj.AnalysisError, f"samples[{LINKED!r}]: expected a 1-D array, got shape (2, 3)"),
        ({}, rj.AnalysisError, "samples: give at least one varied path"),
        ({LINKED: np.zeros(0)}, rj.AnalysisError, "modes: empty batch"),
        (
            {LINKED: np.array([1e8, -1e7])},
            rj.AnalysisError,
            f"samples[{LINKED!r}]: bearing.lower.kxx must be >= 0, got -1e+07",
        ),
        (
            {"disk.separator.mass": np.array([200.0, 0.0])},
            rj.AnalysisError,
            "samples['disk.separator.mass']: disk.separator.mass must be > 0, got 0",
        ),
        (
            {"material.steel.nu": np.array([0.3, 0.5])},
            rj.AnalysisError,
            "samples['material.steel.nu']: material.steel.nu must be in (-1, 0.5), got 0.5",
        ),
        (
            {LINKED: np.ones(2), "bearing.lower.kyy": np.ones(2)},
            rj.AnalysisError,
            "samples['bearing.lower.kyy']: path 'bearing.lower.kyy' is varied twice",
        ),
    ],
)
def test_bad_samples(acww, bad, error, message):
    with pytest.raises(error) as e:
        rj.batch_modes(acww, bad, rpm=RPM)
    assert str(e.value) == message or str(e.value).startswith(message), str(e.value)
    assert "\n" not in str(e.value)
    if bad and len(bad) == 1 and error is rj.AnalysisError and "empty" not in message:
        for fn in (lambda: rj.batch_critical_speeds(acww, bad), lambda: rj.batch_campbell(acww, bad, CAMPBELL_RPM)):
            with pytest.raises(error, match="samples"):
                fn()


# ============================================================================ sharding
SHARDED = textwrap.dedent(
    """
    import json, sys
    import jax, numpy as np
    import rotorjax as rj

    devices = jax.devices()
    assert len(devices) == 4, devices
    # record how batch_map lays out each chunk
    layouts, put = [], jax.device_put
    def recording_put(x, sharding=None, **kw):
        out = put(x, sharding, **kw)
        layouts.append(sorted((s.device.id, s.data.shape[0]) for s in out.addressable_shards))
        return out
    jax.device_put = recording_put

    r = rj.examples.acww1000()
    rng = np.random.default_rng(3)
    B = 10  # not a multiple of 4: the last chunk is padded
    samples = {"bearing.lower.kxx,bearing.lower.kyy": 1e8 * (1 + 0.3 * rng.uniform(-1, 1, B)),
               "disk.separator.Id": 19.95 * (1 + 0.2 * rng.uniform(-1, 1, B))}
    KEYS = ("frequency_hz", "whirl", "damping_ratio")
    sharded = rj.batch_modes(r, samples, rpm=1800.0, count=6)
    sharded_layouts = list(layouts)
    one = rj.batch_modes(r, samples, rpm=1800.0, count=6, devices=[devices[0]])
    chunked = rj.batch_modes(r, samples, rpm=1800.0, count=6, chunk_size=3)
    out = {
        "layouts": sharded_layouts,
        "max_diff": max(float(np.max(np.abs(getattr(sharded, k) - getattr(one, k)))) for k in KEYS),
        "bitwise": all(np.array_equal(getattr(sharded, k), getattr(one, k)) for k in KEYS),
        "chunked_bitwise": all(np.array_equal(getattr(sharded, k), getattr(chunked, k)) for k in KEYS),
        "scale": float(np.max(np.abs(one.frequency_hz))),
        "shape": list(sharded.frequency_hz.shape),
    }
    print("RESULT " + json.dumps(out))
    """
)


def test_sharded_over_four_cpu_devices_equals_one_device():
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4", JAX_PLATFORMS="cpu")
    proc = subprocess.run([sys.executable, "-c", SHARDED], env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    import json

    res = json.loads(next(line for line in proc.stdout.splitlines() if line.startswith("RESULT "))[7:])
    print(res)
    assert res["shape"] == [10, 6]
    # one chunk of 12 (10 rounded up to the device count), 3 samples on each of the 4 devices
    assert res["layouts"] == [[[0, 3], [1, 3], [2, 3], [3, 3]]]
    assert res["max_diff"] <= 1e-12 * res["scale"]
    assert res["bitwise"] and res["chunked_bitwise"]  # measured: bit for bit
