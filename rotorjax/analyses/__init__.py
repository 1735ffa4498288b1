"""Analyses: modes at a speed, Campbell diagrams, critical speeds."""

from ._campbell import Campbell, campbell, track
from ._common import rad_s_to_rpm, rpm_to_rad_s
from ._critical import CriticalSpeeds, critical_speeds
from ._modes import Modes, modes

__all__ = [
    "Campbell",
    "CriticalSpeeds",
    "Modes",
    "campbell",
    "critical_speeds",
    "modes",
    "rad_s_to_rpm",
    "rpm_to_rad_s",
    "track",
]
