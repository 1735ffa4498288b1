"""Batched studies over model variants: one compiled, vmapped call per chunk, sharded over
every JAX device.

A batch is a dict {path: array (B,)} of model values (or {"a,b": array} to give several paths
one sampled value). Chunks keep memory bounded; each chunk's batch axis is laid out over all
devices with `jax.sharding` (a 1-D `Mesh` named "batch" and `NamedSharding(mesh, P("batch"))`),
so the same code uses one CPU, several GPUs, or several hosts after
`jax.distributed.initialize()` (then `jax.devices()` lists every host's devices and each
process feeds the same global batch).
"""

from __future__ import annotations

import math
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from .._errors import AnalysisError
from ..eigen import choose_solver, critical, prepare, solve
from ..model import Rotor, replace_values
from ..model._fields import field_of_path
from ..model._paths import check_path
from ..reduction import basis_of_method, reduced_factors
from ._campbell import _campbell_core, campbell
from ._common import check_count, check_speeds, rad_s_to_rpm, rpm_to_rad_s


def _check_range(key, path, arr):
    """Sampled values must lie in the model's range for the field (`rotorjax.model.FIELDS`):
    outside it the answer would be NaN or meaningless."""
    f = field_of_path(path)
    a = np.asarray(arr)
    if f is not None and np.any(f.violations(a)):
        raise AnalysisError(f"samples[{key!r}]: {path} must be {f.describe()}, got {a[f.violations(a)][0]:g}")


def _split_paths(samples: dict, rotor: Rotor):
    """[(paths tuple, array)], validated: same length B for every entry."""
    if not samples:
        raise AnalysisError("samples: give at least one varied path")
    items, size, seen = [], None, set()
    for key, arr in samples.items():
        paths = tuple(p.strip() for p in key.split(","))
        for p in paths:
            check_path(rotor, p)
            if p in seen:
                raise AnalysisError(f"samples[{key!r}]: path {p!r} is varied twice")
            seen.add(p)
        arr = jnp.asarray(arr, dtype=float)
        if arr.ndim != 1:
            raise AnalysisError(f"samples[{key!r}]: expected a 1-D array, got shape {tuple(arr.shape)}")
        if size is not None and arr.shape[0] != size:
            raise AnalysisError(f"samples[{key!r}]: {arr.shape[0]} samples, others have {size}")
        size = arr.shape[0]
        if not bool(jnp.all(jnp.isfinite(arr))):
            raise AnalysisError(f"samples[{key!r}]: values must be finite")
        for p in paths:
            _check_range(key, p, arr)
        items.append((paths, arr))
    return items, size


def _variant(rotor, items, x):
    """The rotor with sample row x applied (one value per item, shared by its paths)."""
    values = {}
    for (paths, _), v in zip(items, x):
        for p in paths:
            values[p] = v
    return replace_values(rotor, values)


def batch_map(fn, xs, *, chunk_size: int = 1024, progress: bool | None = None, devices=None, label="batch"):
    """Apply `fn` (one sample -> pytree) to every row of `xs` (B, ...), chunked and sharded.

    Arguments:
        fn: a pure function of one row; it is vmapped and jitted once.
        xs: array of shape (B, ...).
        chunk_size: samples per compiled call (bounds memory); rounded up to the device count.
        progress: print a progress bar on stderr (default: when there are several chunks and
            stderr is a terminal).
        devices: devices to shard over (default: all `jax.devices()`).

    Returns:
        The stacked outputs, leading axis B.
    """
    devices = list(jax.devices() if devices is None else devices)
    nd = len(devices)
    B = int(xs.shape[0])
    if B < 1:
        raise AnalysisError(f"{label}: empty batch")
    chunk = max(nd, math.ceil(min(chunk_size, B) / nd) * nd)
    mesh = Mesh(np.array(devices), ("batch",))
    sharding = NamedSharding(mesh, PartitionSpec("batch"))
    f = jax.jit(jax.vmap(fn), in_shardings=sharding, out_shardings=sharding)
    n_chunks = math.ceil(B / chunk)
    show = (n_chunks > 1 and sys.stderr.isatty()) if progress is None else progress
    outs, t0 = [], time.time()
    for i in range(n_chunks):
        part = xs[i * chunk : (i + 1) * chunk]
        pad = chunk - part.shape[0]
        if pad:
            part = jnp.concatenate([part, jnp.repeat(part[-1:], pad, axis=0)])
        out = f(jax.device_put(part, sharding))
        if pad:
            out = jax.tree_util.tree_map(lambda a, keep=chunk - pad: a[:keep], out)
        outs.append(jax.tree_util.tree_map(np.asarray, out))
        if show:
            done = min(B, (i + 1) * chunk)
            bar = "#" * int(30 * done / B)
            sys.stderr.write(f"\r{label}: [{bar:<30}] {done}/{B} samples, {time.time() - t0:.1f} s")
            sys.stderr.flush()
    if show:
        sys.stderr.write("\n")
    return jax.tree_util.tree_map(lambda *a: np.concatenate(a, axis=0), *outs)


def _stack(items):
    return jnp.stack([a for _, a in items], axis=1)  # (B, n_items)


def batch_modes(rotor: Rotor, samples: dict, rpm=0.0, count: int = 6, solver: str | None = None, **kw):
    """Lowest `count` modes at `rpm` of every model variant in `samples`.

    Returns:
        dict with "frequency_hz" (B, count), "whirl" (B, count), "damping_ratio" (B, count).
    """
    check_speeds("rpm", rpm)
    count = check_count(count, rotor.n_dof)
    items, _ = _split_paths(samples, rotor)
    solver = _batch_solver(rotor, items, solver)
    om = rpm_to_rad_s(float(rpm))

    def one(x):
        r = _variant(rotor, items, x)
        s = solve(prepare(r, solver), om)
        return {
            "frequency_hz": s.omega_d[:count] / (2 * jnp.pi),
            "whirl": s.whirl[:count],
            "damping_ratio": s.damping_ratio[:count],
        }

    return batch_map(one, _stack(items), label="modes", **kw)


def batch_critical_speeds(rotor: Rotor, samples: dict, order=1.0, solver: str | None = None, **kw):
    """Critical speeds (rpm, ascending, inf padded) and whirl of every variant in `samples`."""
    items, _ = _split_paths(samples, rotor)
    solver = _batch_solver(rotor, items, solver)
    path = "isotropic" if solver == "isotropic" else "hermitian"

    def one(x):
        c = critical(_variant(rotor, items, x), order, path)
        return {"rpm": rad_s_to_rpm(c.omega), "whirl": c.whirl}

    return batch_map(one, _stack(items), label="critical speeds", **kw)


def batch_campbell(
    rotor: Rotor, samples: dict, rpm, count: int = 6, solver: str | None = None, reduction="auto", tolerance=1e-6, **kw
):
    """Tracked Campbell diagrams of every variant: "frequency_hz" (B, S, count), "whirl" (B, S, count).

    The reduced basis size (if any) is the one `campbell` chooses for the nominal model (its
    error estimate on the tracked branches meeting `tolerance`); each variant then rebuilds its
    own basis of that size inside the compiled call (no per-variant estimate).
    """
    rpm = jnp.asarray(rpm, dtype=float)
    check_speeds("rpm", rpm)
    count = check_count(count, rotor.n_dof)
    items, _ = _split_paths(samples, rotor)
    solver = _batch_solver(rotor, items, solver)
    m = basis_of_method(
        campbell(rotor, rpm, count=count, solver=solver, reduction=reduction, tolerance=tolerance).method
    )

    def one(x):
        r = _variant(rotor, items, x)
        f = prepare(r, solver) if m is None else reduced_factors(r, solver, m)
        freq, whirl, _, _ = _campbell_core(f, rpm, count)
        return {"frequency_hz": freq, "whirl": whirl}

    return batch_map(one, _stack(items), label="campbell", **kw)


def _batch_solver(rotor, items, solver):
    """The solver path for variants: traced values may break the nominal model's symmetry."""
    x = jax.ShapeDtypeStruct((len(items),), jnp.float64)
    structure = jax.eval_shape(lambda v: _variant(rotor, items, v), x).structure
    return choose_solver(rotor.replace(structure=structure), solver)


__all__ = ["batch_campbell", "batch_critical_speeds", "batch_map", "batch_modes"]
