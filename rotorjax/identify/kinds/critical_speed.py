"""kind = "critical_speed": a critical speed as rotation frequency (Hz = rpm / 60) of an
excitation order."""

from __future__ import annotations

from ...analyses import WHIRL_LABELS
from .._measurements import WHIRLS, Measurement
from .._tables import num, string
from ._base import Kind


class CriticalSpeed(Kind):
    name = "critical_speed"
    unit = "Hz"
    keys = ("hz", "sigma_hz", "order", "whirl")

    def from_table(self, table, where, ctx):
        hz = num(table, "hz", where, required=True, positive=True)
        sigma = num(table, "sigma_hz", where, required=True, positive=True)
        whirl = string(table, "whirl", where, choices=tuple(WHIRLS))
        order = num(table, "order", where, default=1.0, positive=True)
        return [Measurement(self.name, hz, sigma, table["name"], order=order, whirl=whirl)]

    def describe(self, m):
        w = f", {m.whirl}" if m.whirl else ""
        return f"{m.order:g}X critical speed{w}"

    def describe_pairing(self, m, position, whirl_code=None):
        w = f" ({WHIRL_LABELS[int(whirl_code)]})" if whirl_code is not None else ""
        return f"critical speed {position + 1}{w}, {m.order:g}X"


KIND = CriticalSpeed()
