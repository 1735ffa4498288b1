"""Analyses: modes at a speed, Campbell diagrams, critical speeds."""

from ._batch import batch_campbell, batch_critical_speeds, batch_map, batch_modes
from ._campbell import Campbell, campbell, track
from ._common import rad_s_to_rpm, rpm_to_rad_s
from ._critical import CriticalSpeeds, critical_speeds
from ._modes import Modes, modes
from ._response import Orbit, Peaks, Unbalance, UnbalanceResponse, find_peaks, unbalance_response
from ._sensitivity import Sensitivity, sensitivity

__all__ = [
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
    "rad_s_to_rpm",
    "rpm_to_rad_s",
    "sensitivity",
    "track",
    "unbalance_response",
]
