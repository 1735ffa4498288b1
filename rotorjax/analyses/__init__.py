"""Analyses: modes at a speed, Campbell diagrams, critical speeds."""

from ._batch import batch_campbell, batch_critical_speeds, batch_map, batch_modes
from ._campbell import Campbell, campbell, track
from ._common import rad_s_to_rpm, rpm_to_rad_s
from ._critical import CriticalSpeeds, critical_speeds
from ._frf import FRF, frf
from ._modes import Modes, modes
from ._response import (
    Orbit,
    Peaks,
    SeparationMargins,
    Unbalance,
    UnbalanceResponse,
    find_peaks,
    separation_margins,
    unbalance_response,
)
from ._sensitivity import Sensitivity, sensitivity
from ._stability import Onset, log_decrement, refine_onset, stability_onset
from ._ucs import UCS, ucs

__all__ = [
    "FRF",
    "UCS",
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
    "critical_speeds",
    "find_peaks",
    "frf",
    "log_decrement",
    "modes",
    "rad_s_to_rpm",
    "refine_onset",
    "rpm_to_rad_s",
    "sensitivity",
    "separation_margins",
    "stability_onset",
    "track",
    "ucs",
    "unbalance_response",
]
