"""kind = "response_peak": the rotation frequency (Hz = rpm / 60) of a peak of the run-up
(steady-state unbalance response) curve at a probe, optionally with the curve's value there
(`amplitude`, zero-to-peak in the quantity's unit: a second measurement of kind
"response_amplitude").

The curve: `quantity` = "displacement" (default, m), "velocity" (m/s: |Omega X|, what a
velocity pickup and vibration-severity practice measure) or "acceleration" (m/s^2), of the
orbit's major semi-axis or the x or y amplitude (`of`). `band_hz = [low, high]` (Hz of
rotation, optional): the measured peaks of one curve that name the same band must be the
curve's largest peaks in it, each at least a tenth of the largest ("clearly marked";
`rotorjax.identify.band_check`); checked after the fit on a fine grid (a fit whose peaks are
reached but fail this is not converged; the report lists the band's peaks).

The unbalance is the table's own `unbalance = [{at, kg_m, phase_deg}, ...]`, or, when the
table has none, the study's `[[unbalance]]` entries (whose amounts and phases can be fitted).
The method is described in `rotorjax.identify._peaks`."""

from __future__ import annotations

from ...analyses import WHIRL_LABELS
from .._measurements import AMPLITUDE, Measurement, peak_amplitude
from .._peaks import DEFAULT_WINDOW, OFS, QUANTITIES
from .._tables import ConfigError, keys, num, number_pair, on_node, string
from ._base import Kind

_UNBALANCE = ("at", "kg_m", "phase_deg")


class ResponsePeak(Kind):
    name = "response_peak"
    unit = "Hz"
    keys = (
        "hz",
        "sigma_hz",
        "unbalance",
        "probe",
        "of",
        "quantity",
        "window_hz",
        "band_hz",
        "amplitude",
        "sigma_amplitude",
    )

    def from_table(self, table, where, ctx):
        if "whirl" in table:
            raise ConfigError(
                f'{where}.whirl: not for kind = "response_peak" (the peak '
                f"nearest hz in window_hz is used), got {table['whirl']!r}"
            )
        hz = num(table, "hz", where, required=True, positive=True)
        sigma = num(table, "sigma_hz", where, required=True, positive=True)
        positions = ctx.rotor.node_positions()
        study_unbalance = False
        if "unbalance" not in table:
            if not ctx.unbalances:
                raise ConfigError(
                    f'{where}.unbalance: missing required key (kind = "response_peak" needs at least one '
                    f"{{at = m, kg_m = kg m, phase_deg = deg}}, or the study's [[unbalance]])"
                )
            unbalance = tuple((u[1], u[2], u[3]) for u in ctx.unbalances)
            study_unbalance = True
        else:
            ub = table["unbalance"]
            if isinstance(ub, dict):
                ub = [ub]
            if not isinstance(ub, list) or not ub:
                raise ConfigError(
                    f"{where}.unbalance: expected a list of tables {{at, kg_m[, phase_deg]}} (at least one), got {ub!r}"
                )
            out = []
            for j, u in enumerate(ub):
                w = f"{where}.unbalance[{j}]"
                keys(u, _UNBALANCE, w)
                at = num(u, "at", w, required=True)
                on_node(positions, at, f"{w}.at")
                kg = num(u, "kg_m", w, required=True, positive=True)
                ph = num(u, "phase_deg", w, default=0.0)
                out.append((at, kg, ph))
            unbalance = tuple(out)
        probe = num(table, "probe", where, required=True)
        on_node(positions, probe, f"{where}.probe")
        of = string(table, "of", where, choices=OFS, default="major")
        win = number_pair(table, "window_hz", where, "Hz of rotation")
        if win is not None:
            lo, hi = win
            if not 0 < lo < hz < hi:
                raise ConfigError(f"{where}.window_hz: must satisfy 0 < low < hz ({hz:g}) < high, got [{lo:g}, {hi:g}]")
        else:
            lo, hi = hz * (1.0 - DEFAULT_WINDOW), hz * (1.0 + DEFAULT_WINDOW)
        quantity = string(table, "quantity", where, choices=tuple(QUANTITIES), default="displacement")
        band = number_pair(table, "band_hz", where, "Hz of rotation")
        if band is not None and not 0 < band[0] <= hz <= band[1]:
            raise ConfigError(
                f"{where}.band_hz: must satisfy 0 < low <= hz ({hz:g}) <= high, got [{band[0]:g}, {band[1]:g}]"
            )
        peak = Measurement(
            self.name,
            hz,
            sigma,
            table["name"],
            unbalance=unbalance,
            probe=probe,
            of=of,
            window_hz=(lo, hi),
            study_unbalance=study_unbalance,
            quantity=quantity,
            band_hz=band,
        )
        amp = num(table, "amplitude", where, positive=True)
        sig = num(table, "sigma_amplitude", where, positive=True)
        if (amp is None) != (sig is None):
            have, need = ("amplitude", "sigma_amplitude") if sig is None else ("sigma_amplitude", "amplitude")
            raise ConfigError(f"{where}.{need}: missing required key (given {have} = {table[have]!r}; both or neither)")
        if amp is None:
            return [peak]
        return [peak, peak_amplitude(peak, amp, sig)]

    def describe(self, m):
        what = "" if m.quantity == "displacement" else f"{m.quantity} "
        return f"response peak ({what}{m.of} at z = {m.probe:g} m)"

    def describe_pairing(self, m, position, whirl_code=None):
        w = f" ({WHIRL_LABELS[int(whirl_code)]})" if whirl_code is not None else ""
        lo, hi = m.window_hz
        return f"response peak {position + 1}{w} in {lo:.4g}..{hi:.4g} Hz"


class ResponseAmplitude(ResponsePeak):
    """The run-up curve's value at a response peak (made by kind = "response_peak" with
    `amplitude`, or `peak_amplitude`); metres, zero-to-peak."""

    name = AMPLITUDE
    unit = "m"  # of a displacement curve (`Measurement.unit` gives the quantity's)
    loadable = False

    def describe(self, m):
        what = "" if m.quantity == "displacement" else f"{m.quantity} "
        return f"response peak amplitude ({what}{m.of} at z = {m.probe:g} m)"


KIND = ResponsePeak()
AMPLITUDE_KIND = ResponseAmplitude()
