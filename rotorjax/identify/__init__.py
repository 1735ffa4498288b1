"""Identification: fit model values (bearing stiffness, damping, disk inertias, any value by
path, and the study's unbalances) to measured natural frequencies, critical speeds, run-up
(unbalance response) peaks, run-up curves (1X Bode data from CSV), frequency response
functions and mode shapes, with uncertainty and identifiability.

Pieces (each usable alone):

* parameters: `Parameter`, `parameterise`, transforms (`interval`, `exp_transform`, `chain`);
* measurement kinds: one module each in `rotorjax.identify.kinds` (`REGISTRY`, `KINDS`):
  reading a [[measurement]] table, describing it, predicting its residual rows;
* measurements: `natural_frequency`, `critical_speed`, `response_peak`, `peak_amplitude`,
  `pair`, `predict` (response peaks: `peak_speed`, `PeakSpec`; the method is described in
  `rotorjax.identify._peaks`);
* the loop: `fit` (jit-compiled, multi-start vmapped, tolerance-based stopping) with
  `levenberg_marquardt` (an optax transformation) or `optax.lbfgs`;
* the global search (any residual): `design_u` / `latin_hypercube` (a space-filling design
  over the bounds), `screen` (one vmapped, chunked evaluation of a loss), `distinct_best`
  (starts), `cluster` (optima into solutions), `chi2_quantile` (acceptance),
  `mirror_permutation` (the x/y mirror twin);
* uncertainty: `analyse` (Laplace covariance, correlations, SVD identifiability);
* the posterior: `posterior` (NUTS in the fit's coordinates, numpyro; `Posterior`, `RESULTS`),
  `posterior_log_density`, `PosteriorOptions` (the study's `[posterior]` table);
* studies: `load_study` (TOML config), `identify`, reports `text`, `to_json`, `plots`;
* fleets: `fleet` (many machines of one design from their records, batched; drift between
  records; `Fleet`, `MachineFit`, `RecordFit`, `Drift`, `FleetError`; its outputs `fleet_json`,
  `write_fleet_csv`, `write_fleet_parquet`, `plot_fleet`; docs/fleet.md);
* test design: `load_candidates` (a candidate file), `design` (greedy D-optimal choice of
  what to measure next), `verify` (the chosen design checked by simulation).

Example::

    import rotorjax.identify as rid
    study = rid.load_study("identify/acww1000.toml")
    result = rid.identify(study, quiet=True)
    print(rid.text(result))
"""

from .._float64 import export as _export
from ._band import band_check
from ._candidates import CANDIDATE_KINDS, Candidate, candidates_from_dict, load_candidates
from ._config import ConfigError, Study, load_study, study_from_dict
from ._design import Design, Step, design, determined_by, log_det, verify, with_budget
from ._design_plot import plot_design
from ._fit import (
    ABANDON_AFTER,
    ABANDON_PACE,
    ABANDON_WINDOW,
    ABANDONED_REASONS,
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
from ._fleet import fleet
from ._fleet_fit import RecordFit
from ._fleet_manifest import FleetError
from ._fleet_report import Drift, Fleet, MachineFit, fleet_json, plot_fleet, write_fleet_csv, write_fleet_parquet
from ._global import (
    EDGE,
    chi2_quantile,
    cluster,
    default_candidates,
    default_starts,
    design_u,
    distinct_best,
    latin_hypercube,
    screen,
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
from ._peaks import QUANTITIES, PeakSpec, band_peaks, peak_speed
from ._posterior import RESULTS, Posterior, posterior, posterior_draws, posterior_log_density
from ._prior import PRIORS, PosteriorOptions
from ._problem import Problem, fit_basis, make_problem, sensitivity_to_others
from ._report import PLOT_FILES, plot_files, plots, text, to_json
from ._solutions import mirror_permutation
from ._study import ACCEPT_PROBABILITY, Identification, identify
from ._uncertainty import Uncertainty, analyse, covariance_from_jacobian, jacobian
from .kinds import KINDS, REGISTRY, describe_pairing
from .kinds.critical_speed import critical_speed
from .kinds.natural_frequency import natural_frequency
from .kinds.response_peak import AMPLITUDE, peak_amplitude, response_peak
from .kinds.spectral import (
    Layout,
    Measurement,
    PairingError,
    check_measurements,
    layout,
    pair,
    predict,
    spectra,
)

__all__ = [
    "ABANDONED_REASONS",
    "ABANDON_AFTER",
    "ABANDON_PACE",
    "ABANDON_WINDOW",
    "ACCEPT_PROBABILITY",
    "AMPLITUDE",
    "CANDIDATE_KINDS",
    "CONVERGED_REASONS",
    "EDGE",
    "KINDS",
    "OPTIMIZERS",
    "PLOT_FILES",
    "PRIORS",
    "QUANTITIES",
    "REASONS",
    "REGISTRY",
    "RESULTS",
    "SCALES",
    "Candidate",
    "ConfigError",
    "Design",
    "Drift",
    "FitOptions",
    "FitResult",
    "Fleet",
    "FleetError",
    "Identification",
    "Layout",
    "LevenbergMarquardtState",
    "MachineFit",
    "Measurement",
    "PairingError",
    "Parameter",
    "Parameterisation",
    "PeakSpec",
    "Posterior",
    "PosteriorOptions",
    "Problem",
    "RecordFit",
    "Step",
    "Study",
    "Transform",
    "Uncertainty",
    "analyse",
    "band_check",
    "band_peaks",
    "candidates_from_dict",
    "chain",
    "check_measurements",
    "chi2_quantile",
    "cluster",
    "covariance_from_jacobian",
    "critical_speed",
    "default_candidates",
    "default_starts",
    "describe_pairing",
    "design",
    "design_u",
    "determined_by",
    "distinct_best",
    "exp_transform",
    "fit",
    "fit_basis",
    "fleet",
    "fleet_json",
    "identify",
    "interval",
    "jacobian",
    "latin_hypercube",
    "layout",
    "levenberg_marquardt",
    "load_candidates",
    "load_study",
    "log_det",
    "make_problem",
    "mirror_permutation",
    "natural_frequency",
    "natural_transform",
    "pair",
    "parameterise",
    "peak_amplitude",
    "peak_speed",
    "plot_design",
    "plot_files",
    "plot_fleet",
    "plots",
    "posterior",
    "posterior_draws",
    "posterior_log_density",
    "predict",
    "response_peak",
    "screen",
    "sensitivity_to_others",
    "spectra",
    "starting_points",
    "study_from_dict",
    "text",
    "to_json",
    "verify",
    "with_budget",
    "write_fleet_csv",
    "write_fleet_parquet",
]

_export(globals(), __all__)  # float64 whatever jax_enable_x64 (rotorjax._float64)
