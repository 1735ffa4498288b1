"""kind = "natural_frequency": a damped natural frequency (Hz) at a speed (rpm)."""

from __future__ import annotations

from ...analyses import WHIRL_LABELS
from .._measurements import WHIRLS, Measurement
from .._tables import ConfigError, integer, num, string
from ._base import Kind


class NaturalFrequency(Kind):
    name = "natural_frequency"
    unit = "Hz"
    keys = ("hz", "sigma_hz", "rpm", "whirl", "mode")

    def from_table(self, table, where, ctx):
        hz = num(table, "hz", where, required=True, positive=True)
        sigma = num(table, "sigma_hz", where, required=True, positive=True)
        whirl = string(table, "whirl", where, choices=tuple(WHIRLS))
        rpm = num(table, "rpm", where, default=0.0, nonnegative=True)
        mode = integer(table, "mode", where, default=None)
        if whirl is not None and rpm == 0.0:
            raise ConfigError(f"{where}.whirl: a mode at rest (rpm = 0) has no whirl direction, got {whirl!r}")
        return [Measurement(self.name, hz, sigma, table["name"], rpm=rpm, whirl=whirl, mode=mode)]

    def describe(self, m):
        w = f", {m.whirl}" if m.whirl else ""
        mode = f", mode {m.mode}" if m.mode else ""
        return f"natural frequency at {m.rpm:g} rpm{w}{mode}"

    def describe_pairing(self, m, position, whirl_code=None):
        w = f" ({WHIRL_LABELS[int(whirl_code)]})" if whirl_code is not None else ""
        return f"mode {position + 1}{w} at {m.rpm:g} rpm"


KIND = NaturalFrequency()
