"""Identification: fit model values (bearing stiffness, disk inertias, any value by path) to
measured natural frequencies, critical speeds and run-up (unbalance response) peaks, with
uncertainty and identifiability.

Pieces (each usable alone):

* parameters: `Parameter`, `parameterise`, transforms (`interval`, `exp_transform`, `chain`);
* measurements: `natural_frequency`, `critical_speed`, `response_peak`, `peak_amplitude`,
  `pair`, `predict` (response peaks: `peak_speed`, `PeakSpec`; the method is described in
  `rotorjax.identify._peaks`);
* the loop: `fit` (jit-compiled, multi-start vmapped, tolerance-based stopping) with
  `levenberg_marquardt` (an optax transformation) or `optax.lbfgs`;
* uncertainty: `analyse` (Laplace covariance, correlations, SVD identifiability);
* studies: `load_study` (TOML config), `identify`, reports `text`, `to_json`, `plots`.

Example::

    import rotorjax.identify as rid
    study = rid.load_study("identify/acww1000.toml")
    result = rid.identify(study, quiet=True)
    print(rid.text(result))
"""

from ._config import ConfigError, Study, load_study, study_from_dict
from ._fit import (
    CONVERGED_REASONS,
    OPTIMIZERS,
    REASONS,
    FitOptions,
    FitResult,
    LevenbergMarquardtState,
    fit,
    levenberg_marquardt,
    starting_points,
)
from ._measurements import (
    AMPLITUDE,
    KINDS,
    Layout,
    Measurement,
    PairingError,
    check_measurements,
    critical_speed,
    describe_pairing,
    layout,
    natural_frequency,
    pair,
    peak_amplitude,
    predict,
    response_peak,
    spectra,
)
from ._parameters import (
    SCALES,
    Parameter,
    Parameterisation,
    Transform,
    chain,
    exp_transform,
    interval,
    natural_transform,
    parameterise,
)
from ._peaks import PeakSpec, peak_speed
from ._report import PLOT_FILES, plot_files, plots, text, to_json
from ._study import Identification, Problem, identify, make_problem, sensitivity_to_others
from ._uncertainty import Uncertainty, analyse, covariance_from_jacobian, jacobian

__all__ = [
    "AMPLITUDE",
    "CONVERGED_REASONS",
    "KINDS",
    "OPTIMIZERS",
    "PLOT_FILES",
    "REASONS",
    "SCALES",
    "ConfigError",
    "FitOptions",
    "FitResult",
    "Identification",
    "Layout",
    "LevenbergMarquardtState",
    "Measurement",
    "PairingError",
    "Parameter",
    "Parameterisation",
    "PeakSpec",
    "Problem",
    "Study",
    "Transform",
    "Uncertainty",
    "analyse",
    "chain",
    "check_measurements",
    "covariance_from_jacobian",
    "critical_speed",
    "describe_pairing",
    "exp_transform",
    "fit",
    "identify",
    "interval",
    "jacobian",
    "layout",
    "levenberg_marquardt",
    "load_study",
    "make_problem",
    "natural_frequency",
    "natural_transform",
    "pair",
    "parameterise",
    "peak_amplitude",
    "peak_speed",
    "plot_files",
    "plots",
    "predict",
    "response_peak",
    "sensitivity_to_others",
    "spectra",
    "starting_points",
    "study_from_dict",
    "text",
    "to_json",
]
