"""kind = "frf": a measured frequency response function (an impact or shaker test) at a rotor
speed (default 0, the stopped rotor), read from a CSV file with the header `hz,real,imag` or
`hz,magnitude,phase_deg`.

The prediction is the transfer function from a unit force at `input = {at, direction}` to the
motion at `output = {at, direction}`: the receptance H(w) = [(K - w^2 M + i w (C + Omega G))^-1]
(m/N), times i w for mobility (m/s per N) or -w^2 for accelerance (m/s^2 per N), computed
directly from the assembled matrices by the forced-response kernel `rotorjax.forced` (all
frequencies at once, node by node; exact, no modal truncation).

Residuals, per frequency: the complex logarithm of predicted / measured, as for run-up curves
(`rotorjax.identify.kinds.response_curve`, where the reasons are given): ln|H_p| - ln|H_m|
over `sigma_rel`, and the phase difference wrapped into (-pi, pi] over `sigma_phase_deg`. Near
an anti-resonance a measured |H| is small and its phase noisy: trim with `hz_range` or raise
the sigmas.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._tables import ConfigError, keys, num, on_node, string
from ._base import Kind
from ._csv import read_columns
from ._curve import CurveRows, check_positive, in_range, phase_sigma, relative_sigma

QUANTITIES = {"receptance": ("m/N", 0), "mobility": ("m/s/N", 1), "accelerance": ("m/s^2/N", 2)}
DIRECTIONS = ("x", "y")


@dataclasses.dataclass(frozen=True, eq=False)
class TransferFunction(CurveRows):
    """A measured FRF (fields as in the config; `hz` (S,), `amplitude` |H| and `phase_deg`
    arg H per line; `input`, `output`: (at m, direction)); rows as a phased run-up curve."""

    kind: str
    name: str
    file: str
    input: tuple
    output: tuple
    quantity: str
    rpm: float
    hz: np.ndarray
    amplitude: np.ndarray
    phase_deg: np.ndarray
    sigma_log: np.ndarray
    sigma_phase_deg: float
    sigma_text: str = ""

    excitation = "force"
    QUANTITIES = QUANTITIES

    @property
    def omega(self) -> np.ndarray:
        return 2.0 * math.pi * self.hz

    def describe(self) -> str:
        return KIND.describe(self)


def _point(table, key, where, positions):
    w = f"{where}.{key}"
    if key not in table:
        raise ConfigError(f'{w}: missing required key (a table {{at = m, direction = "x"}})')
    t = table[key]
    keys(t, ("at", "direction"), w)
    at = num(t, "at", w, required=True)
    on_node(positions, at, f"{w}.at")
    d = string(t, "direction", w, choices=DIRECTIONS, required=True)
    return at, d


class FrequencyResponse(Kind):
    name = "frf"
    unit = "ln ratio"
    keys = ("file", "input", "output", "quantity", "rpm", "sigma_rel", "sigma_phase_deg", "hz_range")
    family = "response"

    def from_table(self, table, where, ctx):
        if "file" not in table:
            raise ConfigError(f"{where}.file: missing required key (a CSV file hz,real,imag or hz,magnitude,phase_deg)")
        positions = ctx.rotor.node_positions()
        inp = _point(table, "input", where, positions)
        out = _point(table, "output", where, positions)
        quantity = string(table, "quantity", where, choices=tuple(QUANTITIES), required=True)
        rpm = num(table, "rpm", where, default=0.0, nonnegative=True)
        cols = read_columns(
            ctx.base,
            table["file"],
            where,
            required=("hz",),
            alternatives=(("real", "imag"), ("magnitude", "phase_deg")),
        )
        name = table["file"]
        hz = cols["hz"]
        if "real" in cols:
            H = cols["real"] + 1j * cols["imag"]
            amp, phase = np.abs(H), np.degrees(np.angle(H))
            label = "real/imag"
        else:
            amp, phase = cols["magnitude"], cols["phase_deg"]
            label = "magnitude"
        check_positive(where, name, {"hz": hz, label: amp})
        keep = in_range(table, "hz_range", where, hz, "Hz", name, "lines")
        if keep is not None:
            hz, amp, phase = hz[keep], amp[keep], phase[keep]
        rel = relative_sigma(table, where)
        sph = phase_sigma(table, where)
        return [
            TransferFunction(
                self.name,
                table["name"],
                name,
                inp,
                out,
                quantity,
                rpm,
                hz,
                amp,
                phase,
                np.full(hz.shape, rel),
                sph,
                f"{100 * rel:g} %, {sph:g} deg",
            )
        ]

    def describe(self, m):
        (ai, di), (ao, do) = m.input, m.output
        return f"FRF {m.quantity} {do} at z = {ao:g} m / force {di} at z = {ai:g} m, {m.rpm:g} rpm, {m.points} lines"


KIND = FrequencyResponse()
