"""rotorjax: differentiable rotordynamics in JAX."""

import jax as _jax

_jax.config.update("jax_enable_x64", True)

from ._errors import AnalysisError, ModelError, RotorjaxError  # noqa: E402
from .model import (  # noqa: E402
    Bearing,
    Disk,
    Material,
    Rotor,
    Section,
    get_value,
    load_model,
    replace_values,
    rotor_from_dict,
    value_paths,
)
from . import examples  # noqa: E402
from .analyses import (  # noqa: E402
    Campbell,
    CriticalSpeeds,
    Modes,
    Sensitivity,
    batch_campbell,
    batch_critical_speeds,
    batch_map,
    batch_modes,
    campbell,
    critical_speeds,
    modes,
    sensitivity,
)
from .analyses import Orbit, Peaks, Unbalance, UnbalanceResponse, find_peaks, unbalance_response  # noqa: E402
from .assembly import assemble, gravity_load, static_deflection  # noqa: E402

__version__ = "0.1.0"
