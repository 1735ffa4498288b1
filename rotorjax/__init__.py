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
