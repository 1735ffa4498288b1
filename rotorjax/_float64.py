"""float64 results without a process-wide switch: importing rotorjax leaves
``jax_enable_x64`` as the user set it.

The policy:

* Every public function of `rotorjax` and `rotorjax.identify` (and the public methods and
  properties of their classes, and the `rotorjax.examples` factories) is wrapped by `float64`
  where it is exported (`export`). Called with x64 off and concrete inputs, it runs under
  ``jax.enable_x64(True)``, so its arrays are float64; float32 and complex64 JAX arrays among
  its inputs (what JAX makes with x64 off) are widened first. The user's setting holds outside
  the call: their own operations on a returned array follow it (float32 with x64 off).
* With x64 on (``jax.config.update("jax_enable_x64", True)``, or inside
  ``with jax.enable_x64(True):``) it is the plain function, under a user's jit, vmap or grad too.
* Inside a user's trace (a JAX Tracer among the inputs) with x64 off it raises `Float64Error`:
  switching precision in the middle of a trace is not safe.
* The `rotorjax` command enables x64 for its own process (`rotorjax.cli.main`).
* Not covered: the unwrapped originals in the submodules (`rotorjax.analyses.modes`, ...), and
  functions that rotorjax objects hold and a user calls later (a `Transform`'s ``forward``, a
  `Problem`'s compiled helpers): they follow the caller's setting.

>>> import jax, rotorjax as rj
>>> rj.modes(rj.examples.acww1000(), 1800.0).frequency_hz.dtype
dtype('float64')
>>> rj.modes.__wrapped__.__module__
'rotorjax.analyses._modes'
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Iterable, MutableMapping
from typing import Any, TypeVar

import jax
import numpy as np

from ._errors import RotorjaxError

try:  # the public name; it moved before (jax._src.core is where it lives)
    _Tracer = jax.core.Tracer
except AttributeError:  # pragma: no cover - a JAX without jax.core.Tracer
    from jax._src.core import Tracer as _Tracer

F = TypeVar("F", bound=Callable[..., Any])
C = TypeVar("C", bound=type)

#: the one-line message of `Float64Error`
MESSAGE = (
    "rotorjax computes in float64, but jax_enable_x64 is off inside this JAX transformation "
    '(jit, vmap, grad, ...): call jax.config.update("jax_enable_x64", True) first, or run the '
    "transformation inside `with jax.enable_x64(True):`"
)

_MARK = "__rotorjax_float64__"


class Float64Error(RotorjaxError):
    """A rotorjax function was called inside a JAX transformation while x64 is off."""


def _narrow(x) -> bool:
    """A JAX array of a floating or complex dtype narrower than float64 / complex128."""
    if not isinstance(x, jax.Array):
        return False
    kind = np.dtype(x.dtype).kind
    return (kind == "f" and x.dtype.itemsize < 8) or (kind == "c" and x.dtype.itemsize < 16)


def _widen(x):
    if not _narrow(x):
        return x
    return x.astype(np.complex128 if np.dtype(x.dtype).kind == "c" else np.float64)


def float64(fn: F) -> F:
    """`fn` computing in float64 whatever the process's x64 setting (the module's policy).
    Keeps the signature, annotations and docstring (`functools.wraps`); idempotent."""
    if getattr(fn, _MARK, False):
        return fn

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        if jax.config.jax_enable_x64:
            return fn(*args, **kwargs)
        leaves = jax.tree_util.tree_leaves((args, kwargs))
        if any(isinstance(x, _Tracer) for x in leaves):
            raise Float64Error(MESSAGE)
        with jax.enable_x64(True):
            if any(_narrow(x) for x in leaves):
                args, kwargs = jax.tree_util.tree_map(_widen, (args, kwargs))
            return fn(*args, **kwargs)

    setattr(wrapper, _MARK, True)
    return wrapper  # type: ignore[return-value]


def float64_methods(cls: C) -> C:
    """Wrap, in place, the public methods, properties and cached properties that `cls` defines
    (not those it inherits, nor dataclass or NamedTuple fields) with `float64`."""
    for name, attr in list(vars(cls).items()):
        if name.startswith("_"):
            continue
        if isinstance(attr, property):
            if attr.fget is None or getattr(attr.fget, _MARK, False):
                continue
            new: Any = property(float64(attr.fget), attr.fset, attr.fdel, attr.__doc__)
        elif isinstance(attr, functools.cached_property):
            if getattr(attr.func, _MARK, False):
                continue
            new = functools.cached_property(float64(attr.func))
            new.__set_name__(cls, name)
        elif isinstance(attr, (staticmethod, classmethod)):
            new = type(attr)(float64(attr.__func__))
        elif inspect.isfunction(attr):
            new = float64(attr)
        else:
            continue
        setattr(cls, name, new)
    return cls


def export(namespace: MutableMapping[str, Any], names: Iterable[str]) -> None:
    """Apply the policy to a package's exports, in its namespace: each function in `names`
    rebound to its `float64` wrapper, each class's methods wrapped (`float64_methods`;
    exception classes and constants left alone)."""
    for name in names:
        obj = namespace[name]
        if inspect.isclass(obj):
            if not issubclass(obj, BaseException):
                float64_methods(obj)
        elif inspect.isfunction(obj):
            namespace[name] = float64(obj)


__all__ = ["MESSAGE", "Float64Error", "export", "float64", "float64_methods"]
