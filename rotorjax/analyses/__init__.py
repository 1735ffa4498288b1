"""Analyses: modes at a speed, Campbell diagrams, critical speeds, unbalance response,
sensitivities and batched studies over model variants."""

from ._batch import (
    BatchCampbell,
    BatchCriticalSpeeds,
    BatchModes,
    batch_campbell,
    batch_critical_speeds,
    batch_map,
    batch_modes,
)
from ._campbell import Campbell, campbell, track
from ._common import WHIRL_LABELS, rad_s_to_rpm, rpm_to_rad_s, whirl_labels
from ._critical import CriticalSpeeds, critical_speeds
from ._frf import FRF, frf
from ._margins import SeparationMargins, separation_margins
from ._modes import Modes, modes
from ._response import (
    CIRCLE_TOLERANCE,
    Orbit,
    Peaks,
    Unbalance,
    UnbalanceResponse,
    complex_magnitude,
    complex_phase,
    find_peaks,
    node_index,
    orbit_of,
    response_to_unbalance_arrays,
    unbalance_force,
    unbalance_response,
)
from ._sensitivity import Sensitivity, sensitivity
from ._stability import CAMPBELL_COLORS, Onset, log_decrement, refine_onset, stability_onset
from ._ucs import UCS, ucs

__all__ = [
    "CAMPBELL_COLORS",
    "CIRCLE_TOLERANCE",
    "FRF",
    "UCS",
    "WHIRL_LABELS",
    "BatchCampbell",
    "BatchCriticalSpeeds",
    "BatchModes",
    "Campbell",
    "CriticalSpeeds",
    "Modes",
    "Onset",
    "Orbit",
    "Peaks",
    "Sensitivity",
    "SeparationMargins",
    "Unbalance",
    "UnbalanceResponse",
    "batch_campbell",
    "batch_critical_speeds",
    "batch_map",
    "batch_modes",
    "campbell",
    "complex_magnitude",
    "complex_phase",
    "critical_speeds",
    "find_peaks",
    "frf",
    "log_decrement",
    "modes",
    "node_index",
    "orbit_of",
    "rad_s_to_rpm",
    "refine_onset",
    "response_to_unbalance_arrays",
    "rpm_to_rad_s",
    "sensitivity",
    "separation_margins",
    "stability_onset",
    "track",
    "ucs",
    "unbalance_force",
    "unbalance_response",
    "whirl_labels",
]
