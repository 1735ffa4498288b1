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
from ._modes import Modes, modes
from ._response import (
    CIRCLE_TOLERANCE,
    Orbit,
    Peaks,
    Unbalance,
    UnbalanceResponse,
    find_peaks,
    node_index,
    orbit_of,
    unbalance_force,
    unbalance_response,
)
from ._sensitivity import Sensitivity, sensitivity

__all__ = [
    "CIRCLE_TOLERANCE",
    "WHIRL_LABELS",
    "BatchCampbell",
    "BatchCriticalSpeeds",
    "BatchModes",
    "Campbell",
    "CriticalSpeeds",
    "Modes",
    "Orbit",
    "Peaks",
    "Sensitivity",
    "Unbalance",
    "UnbalanceResponse",
    "batch_campbell",
    "batch_critical_speeds",
    "batch_map",
    "batch_modes",
    "campbell",
    "critical_speeds",
    "find_peaks",
    "modes",
    "node_index",
    "orbit_of",
    "rad_s_to_rpm",
    "rpm_to_rad_s",
    "sensitivity",
    "track",
    "unbalance_force",
    "unbalance_response",
    "whirl_labels",
]
