"""XLA:CPU settings for compile-bound programs: one table, used two ways, with one way out.

An identification compiles each of its programs once and runs it for seconds (a fit loop, a
screen, the full-model check), so on the CPU most of a cold run is XLA compiling them. One XLA
option cuts that without slowing the programs down: LLVM optimisation level 1 instead of 3
(`xla_backend_optimization_level`); the level-3 passes buy these small-matrix programs nothing
and level 1 gives the same results to the last digit (level 0 rounds differently). Measured on
the main job (identify/fit.py, empty compilation cache, jaxlib 0.8.3, 2 cores): XLA compilation
18.0 s with XLA's defaults, 14.0 s at level 1.

What is not here any more, and why: XLA:CPU's classic emitters
(`xla_cpu_use_fusion_emitters = false`) took compilation to 10.7 s, but together with level 1
jaxlib 0.8.3 dies with SIGSEGV while compiling for a CPU with AVX-512 (issue 19: every
`rotorjax` command crashed there; level 1 alone, the classic emitters alone, or both with
`--xla_cpu_max_isa=AVX2` ran). A debug option whose safety depends on the instruction set is not
a default. `tests/test_runs_everywhere.py` runs the command and identifications as subprocesses
with the defaults a user gets, and again on the AVX2 code path where the CPU has AVX-512.

The way out: ``ROTORJAX_XLA_OPTIONS=off`` in the environment turns every rotorjax-chosen XLA
option off (XLA's own defaults), in the `rotorjax` command's process and in `compile_bound_jit`
alike; unset (or ``compile-bound``) keeps the table below. Any other value is a
`CompileOptionsError` naming the variable and the value.

Used by `compile_bound_jit` (the identification's programs, on the CPU backend) and by the
`rotorjax` command's process defaults (`command_xla_flags`: every program of the process).
An unknown option is fatal to XLA, so each carries the oldest jaxlib that knows it. This module
imports jax only inside functions (the command sets XLA_FLAGS before jax loads).
"""

from __future__ import annotations

import functools
import os

from ._errors import RotorjaxError

#: (XLA debug option, value, oldest jaxlib (major, minor) that knows it)
COMPILE_BOUND = (("xla_backend_optimization_level", 1, (0, 4)),)

#: the environment variable that turns every rotorjax-chosen XLA option off, and its values
OPTIONS_VARIABLE = "ROTORJAX_XLA_OPTIONS"
OPTIONS_VALUES = ("compile-bound", "off")


class CompileOptionsError(RotorjaxError):
    """`ROTORJAX_XLA_OPTIONS` has a value other than ``compile-bound`` or ``off``."""


def options_enabled(environ=None) -> bool:
    """Whether rotorjax chooses XLA options (`ROTORJAX_XLA_OPTIONS`, default ``compile-bound``)."""
    value = (os.environ if environ is None else environ).get(OPTIONS_VARIABLE, "").strip().lower()
    if value in ("", "compile-bound"):
        return True
    if value == "off":
        return False
    raise CompileOptionsError(
        f"{OPTIONS_VARIABLE}: {value!r} is not one of {', '.join(OPTIONS_VALUES)} (off: XLA's own defaults)"
    )


def _jaxlib_version() -> tuple | None:
    try:
        from importlib.metadata import version

        return tuple(int(x) for x in version("jaxlib").split(".")[:2])
    except Exception:  # no metadata: leave XLA alone
        return None


def compile_bound_options(environ=None) -> dict:
    """The `COMPILE_BOUND` options the installed jaxlib knows, as `jax.jit` compiler_options;
    none with ``ROTORJAX_XLA_OPTIONS=off``."""
    if not options_enabled(environ):
        return {}
    have = _jaxlib_version()
    return {} if have is None else {k: v for k, v, since in COMPILE_BOUND if have >= since}


def command_xla_flags(environ=None) -> list:
    """The same options as XLA_FLAGS entries (`--name=value`)."""
    return [f"--{k}={str(v).lower()}" for k, v in compile_bound_options(environ).items()]


class CompileBoundJit:
    """`jax.jit(fun, **jit_kwargs)` compiled with `compile_bound_options()` when the default
    backend is the CPU (XLA's defaults elsewhere), decided at the first call so that importing
    rotorjax does not start a backend. Called inside another trace (under a user's `jax.jit`,
    `vmap` or `grad`), where JAX takes compiler options on top-level programs only, it is the
    plain `jax.jit` of `fun` (the outer program is compiled as its caller decides). `lower` goes
    to the top-level jit."""

    def __init__(self, fun, **jit_kwargs):
        self._fun = fun
        self._kwargs = jit_kwargs
        self._jit = None
        self._nested = None
        functools.update_wrapper(self, fun)

    def _jitted(self):
        if self._jit is None:
            import jax

            options = compile_bound_options() if jax.default_backend() == "cpu" else {}
            self._jit = jax.jit(self._fun, compiler_options=options or None, **self._kwargs)
        return self._jit

    def _plain(self):
        if self._nested is None:
            import jax

            self._nested = jax.jit(self._fun, **self._kwargs)
        return self._nested

    def __call__(self, *args, **kwargs):
        import jax

        if any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves((args, kwargs))):
            return self._plain()(*args, **kwargs)
        try:
            return self._jitted()(*args, **kwargs)
        except ValueError as exc:  # inside a trace that passes it only constants
            if "compiler_options" not in str(exc):
                raise
            return self._plain()(*args, **kwargs)

    def lower(self, *args, **kwargs):
        return self._jitted().lower(*args, **kwargs)


def compile_bound_jit(fun=None, **jit_kwargs):
    """`jax.jit` for compile-bound programs (`CompileBoundJit`); a decorator, with or without
    keyword arguments (`@compile_bound_jit(static_argnames=(...))`)."""
    if fun is None:
        return functools.partial(compile_bound_jit, **jit_kwargs)
    return CompileBoundJit(fun, **jit_kwargs)


__all__ = [
    "COMPILE_BOUND",
    "OPTIONS_VARIABLE",
    "CompileBoundJit",
    "CompileOptionsError",
    "command_xla_flags",
    "compile_bound_jit",
    "compile_bound_options",
    "options_enabled",
]
