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
    return argv0 == "rotorjax" or any(orig[i : i + 2] == ["-m", "rotorjax.cli"] for i in range(len(orig)))


# The `rotorjax` command keeps compiled programs in JAX's persistent cache. Loading an entry,
# XLA:CPU logs an error about the CPU *tuning* attributes +prefer-no-scatter/+prefer-no-gather
# (not instruction sets; jax-ml/jax#38445) for every entry, every run. In that process only,
# XLA's C++ log is kept to fatal messages unless the user set a level. This must precede the
# first import of jax.
if _is_cli_process():
    _os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
    # LAPACK (OpenBLAS, under numpy and jaxlib) runs single-threaded in that process unless the
    # user says otherwise: the models' matrices are small (~100 unknowns), where threads buy
    # nothing, and on a shared, loaded machine OpenBLAS's spinning threads made one 100 x 100
    # complex solve take 140 ms instead of 0.25 ms (2 cores, load 8). Also before numpy loads.
    _os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import jax as _jax  # noqa: E402

_jax.config.update("jax_enable_x64", True)

from . import examples  # noqa: E402
from ._errors import AnalysisError, ModelError, RotorjaxError  # noqa: E402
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
    "Housing",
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
