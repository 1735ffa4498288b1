"""rotorjax: differentiable rotordynamics in JAX.

Beam-element rotors (4 DOF per node), rigid disks and linear bearings described in TOML
(`load_model`) or in Python; their modes, Campbell diagrams, critical speeds and unbalance
response in compiled, vmapped calls; derivatives of any of them with respect to any model
value (`replace_values`, `jax.grad`); batched studies; identification of model values from
measurements (`rotorjax.identify`). Units: SI inside, rpm and Hz at the edges.

>>> import rotorjax as rj
>>> rotor = rj.examples.acww1000()
>>> [round(float(f), 2) for f in rj.modes(rotor, 1800.0, count=2).frequency_hz]
[6.07, 13.91]
"""

import os as _os
import sys as _sys


def _is_cli_process() -> bool:
    argv0 = _os.path.basename(_sys.argv[0]) if _sys.argv else ""
    orig = getattr(_sys, "orig_argv", [])
    return (
        argv0 == "rotorjax"
        or any(orig[i : i + 2] == ["-m", "rotorjax.cli"] for i in range(len(orig)))
        or _os.environ.get("ROTORJAX_COMMAND") == "1"  # scripts that run the command (identify/fit.py)
    )


def _command_environment(environ) -> None:
    """Process defaults of the `rotorjax` command (and of scripts that set ROTORJAX_COMMAND=1),
    each kept when the user set it. They must precede the first import of jax (and numpy).

    * XLA's C++ log kept to fatal messages: with the persistent compilation cache, XLA:CPU logs
      an error about the CPU *tuning* attributes +prefer-no-scatter/+prefer-no-gather (not
      instruction sets; jax-ml/jax#38445) for every cached entry, every run.
    * LAPACK (OpenBLAS, under numpy and jaxlib) single-threaded: the models' matrices are small
      (~100 unknowns), where threads buy nothing, and on a shared, loaded machine OpenBLAS's
      spinning threads made one 100 x 100 complex solve take 140 ms instead of 0.25 ms (2
      cores, load 8).
    * XLA:CPU compiled for compile-bound work (`rotorjax._compile.COMPILE_BOUND`): a command
      compiles every program once and runs it for seconds, so compilation is most of its time.
      ``ROTORJAX_XLA_OPTIONS=off`` leaves XLA's own defaults; a bad value of it is one line on
      stderr and exit 2.
    """
    from ._compile import CompileOptionsError, command_xla_flags

    environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
    environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    try:
        chosen = command_xla_flags(environ)
    except CompileOptionsError as exc:
        print(f"rotorjax: error: {exc}", file=_sys.stderr)
        raise SystemExit(2) from None
    flags = environ.get("XLA_FLAGS", "")
    for flag in chosen:
        if flag.split("=")[0] not in flags:  # the user's own setting wins
            flags = f"{flags} {flag}".strip()
    if flags:
        environ["XLA_FLAGS"] = flags


if _is_cli_process():
    _command_environment(_os.environ)

# no process-wide jax_enable_x64: each public function computes in float64 (rotorjax._float64)
from . import _float64, examples  # noqa: E402
from ._errors import AnalysisError, ModelError, RotorjaxError  # noqa: E402
from ._float64 import Float64Error  # noqa: E402
from .analyses import (  # noqa: E402
    FRF,
    UCS,
    WHIRL_LABELS,
    BatchCampbell,
    BatchCriticalSpeeds,
    BatchModes,
    Campbell,
    CriticalSpeeds,
    Modes,
    Onset,
    Orbit,
    Peaks,
    Sensitivity,
    SeparationMargins,
    Unbalance,
    UnbalanceResponse,
    batch_campbell,
    batch_critical_speeds,
    batch_map,
    batch_modes,
    campbell,
    critical_speeds,
    find_peaks,
    frf,
    log_decrement,
    modes,
    refine_onset,
    sensitivity,
    separation_margins,
    stability_onset,
    ucs,
    unbalance_response,
)
from .assembly import assemble, gravity_load, static_deflection  # noqa: E402
from .model import (  # noqa: E402
    Bearing,
    Disk,
    Housing,
    Layer,
    Material,
    Rotor,
    Section,
    get_value,
    load_model,
    replace_values,
    rotor_from_dict,
    value_paths,
)
from .ross_import import from_ross  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "FRF",
    "UCS",
    "WHIRL_LABELS",
    "AnalysisError",
    "BatchCampbell",
    "BatchCriticalSpeeds",
    "BatchModes",
    "Bearing",
    "Campbell",
    "CriticalSpeeds",
    "Disk",
    "Float64Error",
    "Housing",
    "Layer",
    "Material",
    "ModelError",
    "Modes",
    "Onset",
    "Orbit",
    "Peaks",
    "Rotor",
    "RotorjaxError",
    "Section",
    "Sensitivity",
    "SeparationMargins",
    "Unbalance",
    "UnbalanceResponse",
    "__version__",
    "assemble",
    "batch_campbell",
    "batch_critical_speeds",
    "batch_map",
    "batch_modes",
    "campbell",
    "critical_speeds",
    "examples",
    "find_peaks",
    "frf",
    "from_ross",
    "get_value",
    "gravity_load",
    "load_model",
    "log_decrement",
    "modes",
    "refine_onset",
    "replace_values",
    "rotor_from_dict",
    "sensitivity",
    "separation_margins",
    "stability_onset",
    "static_deflection",
    "ucs",
    "unbalance_response",
    "value_paths",
]

_float64.export(globals(), __all__)
