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
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from .._errors import AnalysisError
from .._pytree import pytree_dataclass, static
from ..eigen import choose_solver, critical, prepare, solve, solver_path
from ..model import Rotor, check_path, field_of_path, replace_values
from ..reduction import DEFAULT_TOLERANCE, basis_of_method, reduced_factors
from ._campbell import _campbell_core, campbell
from ._common import ArrayLike, check_count, check_speeds, is_concrete, rad_s_to_rpm, rpm_to_rad_s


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


def batch_map(
    fn: Callable[[jax.Array], Any],
    xs: ArrayLike,
    *,
    chunk_size: int = 1024,
    progress: bool | None = None,
    devices: Sequence[jax.Device] | None = None,
    label: str = "batch",
) -> Any:
    """Apply `fn` (one sample -> pytree) to every row of `xs` (B, ...), chunked and sharded.

    This is the one batching entry point of rotorjax: inside a traced function (a fit's
    residuals, say) use `jax.vmap` directly.

    Arguments:
        fn: a pure function of one row; it is vmapped and jitted once.
        xs: array of shape (B, ...).
        chunk_size: samples per compiled call (bounds memory); rounded up to the device count.
        progress: print a progress bar on stderr (default: when there are several chunks and
            stderr is a terminal).
        devices: devices to shard over (default: all `jax.devices()`).
        label: the name in the progress bar and in error messages.

    Returns:
        The stacked outputs (numpy arrays), leading axis B.

    Example::

        >>> import jax.numpy as jnp, rotorjax as rj
        >>> rj.batch_map(lambda x: {"square": x**2}, jnp.arange(4.0), chunk_size=3)["square"].tolist()
        [0.0, 1.0, 4.0, 9.0]
    """
    devices = list(jax.devices() if devices is None else devices)
    nd = len(devices)
    xs = jnp.asarray(xs)
    B = int(xs.shape[0])
    if B < 1:
        raise AnalysisError(f"{label}: empty batch")
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) or chunk_size < 1:
        raise AnalysisError(f"chunk_size: must be a positive integer, got {chunk_size!r}")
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


@pytree_dataclass
class BatchModes:
    """The lowest modes at one speed of every model variant of a batch (leading axis B).

    Fields:
        rpm: the speed (rpm).
        frequency_hz: damped natural frequencies (Hz), shape (B, count), ascending per variant.
        whirl: +1 forward, -1 backward, 0 none (`WHIRL_LABELS`), shape (B, count).
        damping_ratio: shape (B, count).
        solver: the eigen-solver path used for every variant.
    """

    rpm: jax.Array
    frequency_hz: jax.Array
    whirl: jax.Array
    damping_ratio: jax.Array
    solver: str = static()


@pytree_dataclass
class BatchCriticalSpeeds:
    """Critical speeds of every model variant of a batch (leading axis B).

    Fields:
        rpm: critical speeds (rpm), shape (B, M), ascending per variant, `inf` for modes that
            never become critical.
        whirl: +1 forward, -1 backward, shape (B, M).
        order: excitation order n (whirl frequency = n x spin).
        solver, undamped: as in `CriticalSpeeds`.
    """

    rpm: jax.Array
    whirl: jax.Array
    order: jax.Array
    solver: str = static()
    undamped: bool = static(default=False)


@pytree_dataclass
class BatchCampbell:
    """Tracked Campbell diagrams of every model variant of a batch (leading axis B).

    Fields:
        rpm: speeds (rpm), shape (S,).
        frequency_hz: shape (B, S, count), the branches of each variant as in `Campbell`.
        whirl: shape (B, S, count).
        solver: the eigen-solver path used.
        method: "full" or the reduced basis every variant rebuilds (`Campbell.method`).
    """

    rpm: jax.Array
    frequency_hz: jax.Array
    whirl: jax.Array
    solver: str = static()
    method: str = static(default="full")


def batch_modes(
    rotor: Rotor,
    samples: Mapping[str, ArrayLike],
    rpm: float = 0.0,
    *,
    count: int = 6,
    solver: str | None = None,
    chunk_size: int = 1024,
    progress: bool | None = None,
    devices: Sequence[jax.Device] | None = None,
) -> BatchModes:
    """Lowest `count` modes at `rpm` of every model variant in `samples` (full model).

    Arguments:
        rotor: the nominal model.
        samples: {path: array (B,)} of model values, or {"path1,path2": array} to give several
            paths one sampled value.
        rpm: speed of the modes (rpm).
        count: number of modes.
        solver: None (from the model and the varied values) or a more general path.
        chunk_size, progress, devices: as for `batch_map`.

    Returns:
        A `BatchModes`.

    Example (the ACWW 1000 rotor with three values of the lower bearing's stiffness)::

        >>> import numpy as np, rotorjax as rj
        >>> k = np.array([5e7, 1e8, 2e8])
        >>> b = rj.batch_modes(rj.examples.acww1000(), {"bearing.lower.kxx,bearing.lower.kyy": k}, count=2)
        >>> np.round(b.frequency_hz[:, 0], 2).tolist(), b.solver
        ([9.34, 9.81, 10.06], 'isotropic')
    """
    check_speeds("rpm", rpm)
    count = check_count(count, rotor.n_dof)
    items, _ = _split_paths(samples, rotor)
    solver = _batch_solver(rotor, items, solver)
    om = rpm_to_rad_s(float(rpm))

    def one(x):
        r = _variant(rotor, items, x)
        s = solve(prepare(r, solver), om)
        return s.omega_d[:count] / (2 * jnp.pi), s.whirl[:count], s.damping_ratio[:count]

    f, w, z = batch_map(one, _stack(items), chunk_size=chunk_size, progress=progress, devices=devices, label="modes")
    return BatchModes(rpm=np.asarray(float(rpm)), frequency_hz=f, whirl=w, damping_ratio=z, solver=solver)


def batch_critical_speeds(
    rotor: Rotor,
    samples: Mapping[str, ArrayLike],
    *,
    solver: str | None = None,
    order: float = 1.0,
    chunk_size: int = 1024,
    progress: bool | None = None,
    devices: Sequence[jax.Device] | None = None,
) -> BatchCriticalSpeeds:
    """Critical speeds (rpm, ascending, inf padded) and whirl of every variant in `samples`
    (full model; `samples` and the options as for `batch_modes`).

    Example::

        >>> import numpy as np, rotorjax as rj
        >>> k = np.array([5e7, 1e8, 2e8])
        >>> b = rj.batch_critical_speeds(rj.examples.acww1000(), {"bearing.lower.kxx,bearing.lower.kyy": k})
        >>> np.round(b.rpm[:, :2], 1).tolist()
        [[...], [514.9, 689.3], [...]]
    """
    if is_concrete(order) and not float(order) > 0:
        raise AnalysisError(f"order: must be > 0, got {order!r}")
    items, _ = _split_paths(samples, rotor)
    solver = _batch_solver(rotor, items, solver)
    path = solver_path(solver).critical_path

    def one(x):
        c = critical(_variant(rotor, items, x), order, path)
        return rad_s_to_rpm(c.omega), c.whirl

    rpm, whirl = batch_map(
        one, _stack(items), chunk_size=chunk_size, progress=progress, devices=devices, label="critical speeds"
    )
    return BatchCriticalSpeeds(
        rpm=rpm,
        whirl=whirl,
        order=np.asarray(float(order)),
        solver=path,
        undamped=solver_path(solver).critical_ignores_damping,
    )


def batch_campbell(
    rotor: Rotor,
    samples: Mapping[str, ArrayLike],
    rpm: ArrayLike,
    *,
    count: int = 6,
    solver: str | None = None,
    reduction: str | int | tuple[int, int] = "auto",
    tolerance: float = DEFAULT_TOLERANCE,
    chunk_size: int = 1024,
    progress: bool | None = None,
    devices: Sequence[jax.Device] | None = None,
) -> BatchCampbell:
    """Tracked Campbell diagrams of every variant in `samples` over the speed grid `rpm`.

    The reduced basis size (if any) is the one `campbell` chooses for the nominal model (its
    error estimate on the tracked branches meeting `tolerance`); each variant then rebuilds its
    own basis of that size inside the compiled call (no per-variant estimate). `samples` and the
    other options as for `batch_modes` and `campbell`.

    Example::

        >>> import numpy as np, rotorjax as rj
        >>> k = np.array([5e7, 1e8, 2e8])
        >>> b = rj.batch_campbell(rj.examples.acww1000(), {"bearing.lower.kxx,bearing.lower.kyy": k},
        ...                       np.linspace(0.0, 1800.0, 7), count=2)
        >>> b.frequency_hz.shape, np.round(b.frequency_hz[1, -1], 2).tolist()
        ((3, 7, 2), [6.07, 13.91])
    """
    rpm = jnp.asarray(rpm, dtype=float)
    check_speeds("rpm", rpm)
    count = check_count(count, rotor.n_dof)
    items, _ = _split_paths(samples, rotor)
    solver = _batch_solver(rotor, items, solver)
    method = campbell(rotor, rpm, count=count, solver=solver, reduction=reduction, tolerance=tolerance).method
    m = basis_of_method(method)

    def one(x):
        r = _variant(rotor, items, x)
        f = prepare(r, solver) if m is None else reduced_factors(r, solver, m)
        freq, whirl, _, _ = _campbell_core(f, rpm, count)
        return freq, whirl

    freq, whirl = batch_map(
        one, _stack(items), chunk_size=chunk_size, progress=progress, devices=devices, label="campbell"
    )
    return BatchCampbell(rpm=np.asarray(rpm), frequency_hz=freq, whirl=whirl, solver=solver, method=method)


def _batch_solver(rotor, items, solver):
    """The solver path for variants: traced values may break the nominal model's symmetry."""
    x = jax.ShapeDtypeStruct((len(items),), jnp.float64)
    structure = jax.eval_shape(lambda v: _variant(rotor, items, v), x).structure
    return choose_solver(rotor.replace(structure=structure), solver)


__all__ = [
    "BatchCampbell",
    "BatchCriticalSpeeds",
    "BatchModes",
    "batch_campbell",
    "batch_critical_speeds",
    "batch_map",
    "batch_modes",
]
