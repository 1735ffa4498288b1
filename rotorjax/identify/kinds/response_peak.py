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

Prediction (`peak_speeds`: one locating basis for all peaks, one vmapped evaluation per curve)
and pairing: at every evaluation, the peak of the run-up curve in the measurement's search
window nearest the measured speed (the pairing only checks that the starting model has one);
an amplitude is the curve's value at its peak. The method is described in
`rotorjax.identify._peaks`."""

from __future__ import annotations

import dataclasses
import math
import operator
from collections.abc import Sequence
from typing import Any

import jax.numpy as jnp
import numpy as np

from ..._errors import AnalysisError
from ...analyses import WHIRL_LABELS, node_index
from .._peaks import DEFAULT_WINDOW, OFS, QUANTITIES, PeakSpec, peak_speeds
from .._tables import ConfigError, keys, num, number_pair, on_node, string
from ._base import Measurement, PairingError, SpectralKind

#: the kind of a response peak's amplitude (made by `peak_amplitude`, or `amplitude` in a config)
AMPLITUDE = "response_amplitude"
_UNBALANCE = ("at", "kg_m", "phase_deg")


@dataclasses.dataclass(frozen=True)
class ResponsePeak(Measurement):
    """A measured run-up peak.

    Fields:
        hz: the rotation frequency (Hz = rpm / 60) of the peak; sigma_hz: its standard
            deviation (Hz), > 0.
        name: label for reports.
        unbalance: ((at m, kg_m kg m, phase_deg degrees), ...), one or more.
        probe: axial position of the probed node (m).
        of: "major" (orbit major semi-axis), "x" or "y" amplitude.
        window_hz: (low, high) search window, Hz of rotation.
        study_unbalance: `unbalance` is the study's `[[unbalance]]` (its amounts and phases
            follow the fitted values).
        quantity: the run-up curve's quantity, "displacement" (m), "velocity" (m/s) or
            "acceleration" (m/s^2).
        band_hz: (low, high) Hz of rotation, or None: after the fit, the measured peaks that
            share this band (and curve) must be the curve's largest peaks in it, each at least
            a tenth of the largest (`rotorjax.identify.band_check`).
    """

    hz: float
    sigma_hz: float
    name: str = ""
    unbalance: tuple = ()
    probe: float | None = None
    of: str = "major"
    window_hz: tuple | None = None
    study_unbalance: bool = False
    quantity: str = "displacement"
    band_hz: tuple | None = None

    kind = "response_peak"

    def describe(self) -> str:
        return KIND.describe(self)


@dataclasses.dataclass(frozen=True)
class ResponseAmplitude(Measurement):
    """The measured value of the run-up curve at a response peak.

    Fields:
        amplitude: zero-to-peak, in the unit of the peak's quantity (m, m/s or m/s^2; of the
            orbit's major semi-axis, or of x or y, as the peak's `of`); sigma_amplitude: its
            standard deviation (same unit), > 0.
        name: label for reports.
        peak: the `ResponsePeak` whose curve and peak it is read at.

    `hz` and `sigma_hz` are `amplitude` and `sigma_amplitude` under the historical names
    (not Hz); `peak_hz` is the measured speed of its peak (Hz).
    """

    amplitude: float
    sigma_amplitude: float
    name: str
    peak: ResponsePeak

    kind = AMPLITUDE
    # the measured number and its std under the names every spectral measurement has
    hz = property(operator.attrgetter("amplitude"))
    sigma_hz = property(operator.attrgetter("sigma_amplitude"))
    peak_hz = property(operator.attrgetter("peak.hz"))

    @property
    def unit(self) -> str:
        return QUANTITIES[self.peak.quantity][0]

    def describe(self) -> str:
        return AMPLITUDE_KIND.describe(self)


def response_peak(
    hz: float,
    sigma_hz: float,
    *,
    unbalance: Any,
    probe: float,
    of: str = "major",
    window_hz: Sequence[float] | None = None,
    quantity: str = "displacement",
    band_hz: Sequence[float] | None = None,
    name: str = "",
) -> ResponsePeak:
    """A measured run-up peak: the rotation frequency (Hz = rpm / 60) of a peak of the
    steady-state unbalance response at the node at `probe` (m), with std `sigma_hz` (Hz).

    Arguments:
        unbalance: (at, kg_m[, phase_deg]) or a list of them (m, kg m, degrees).
        probe: axial position of the probed node (m).
        of: "major" (orbit major semi-axis, default), "x" or "y" amplitude.
        window_hz: (low, high) speeds searched (Hz of rotation); default
            hz x (1 -+ 0.25).
        quantity: the curve: "displacement" (default), "velocity" (|Omega X|, what a
            velocity pickup and vibration-severity practice measure) or "acceleration".
        band_hz: (low, high) Hz of rotation: the measured peaks sharing it must be the
            curve's largest there (checked after the fit); None: no such condition.

    Raises:
        AnalysisError: one line naming the argument and value.
    """
    hz, sigma_hz = float(hz), float(sigma_hz)
    who = f"response_peak {name!r}" if name else "response_peak"
    if not (math.isfinite(hz) and hz > 0):
        raise AnalysisError(f"{who}: hz must be a finite number > 0, got {hz!r}")
    if not (math.isfinite(sigma_hz) and sigma_hz > 0):
        raise AnalysisError(f"{who}: sigma_hz must be a finite number > 0, got {sigma_hz!r}")
    if unbalance is None or (isinstance(unbalance, (tuple, list)) and len(unbalance) == 0):
        raise AnalysisError(f"{who}: unbalance: at least one (at, kg_m[, phase_deg]) is needed, got {unbalance!r}")
    items = list(unbalance)
    if items and not isinstance(items[0], (tuple, list)):
        items = [tuple(items)]
    out = []
    for i, u in enumerate(items):
        if not isinstance(u, (tuple, list)) or len(u) not in (2, 3):
            raise AnalysisError(f"{who}: unbalance[{i}]: expected (at, kg_m[, phase_deg]), got {u!r}")
        at, kg = float(u[0]), float(u[1])
        ph = float(u[2]) if len(u) == 3 else 0.0
        if not math.isfinite(at):
            raise AnalysisError(f"{who}: unbalance[{i}].at: must be a finite axial position (m), got {u[0]!r}")
        if not (math.isfinite(kg) and kg > 0):
            raise AnalysisError(f"{who}: unbalance[{i}].kg_m: must be a finite number > 0 (kg m), got {u[1]!r}")
        if not math.isfinite(ph):
            raise AnalysisError(f"{who}: unbalance[{i}].phase_deg: must be finite (degrees), got {ph!r}")
        out.append((at, kg, ph))
    if probe is None or isinstance(probe, bool) or not isinstance(probe, (int, float)) or not math.isfinite(probe):
        raise AnalysisError(f"{who}: probe: expected a finite axial position (m), got {probe!r}")
    if of not in OFS:
        raise AnalysisError(f"{who}: of: must be one of {', '.join(OFS)}, got {of!r}")
    if window_hz is None:
        window_hz = (hz * (1.0 - DEFAULT_WINDOW), hz * (1.0 + DEFAULT_WINDOW))
    try:
        lo, hi = (float(v) for v in window_hz)
    except (TypeError, ValueError):
        raise AnalysisError(f"{who}: window_hz: expected [low, high] (Hz), got {window_hz!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hz < hi):
        raise AnalysisError(f"{who}: window_hz: must satisfy 0 < low < hz ({hz:g}) < high, got [{lo:g}, {hi:g}]")
    if quantity not in QUANTITIES:
        raise AnalysisError(f"{who}: quantity: must be one of {', '.join(QUANTITIES)}, got {quantity!r}")
    band = None
    if band_hz is not None:
        try:
            band = tuple(float(v) for v in band_hz)
        except (TypeError, ValueError):
            raise AnalysisError(f"{who}: band_hz: expected [low, high] (Hz), got {band_hz!r}") from None
        if len(band) != 2 or not (all(math.isfinite(v) for v in band) and 0 < band[0] <= hz <= band[1]):
            raise AnalysisError(f"{who}: band_hz: must satisfy 0 < low <= hz ({hz:g}) <= high, got {band_hz!r}")
    return ResponsePeak(
        hz,
        sigma_hz,
        name,
        unbalance=tuple(out),
        probe=float(probe),
        of=of,
        window_hz=(lo, hi),
        quantity=quantity,
        band_hz=band,
    )


def peak_amplitude(
    peak: ResponsePeak, amplitude: float, sigma_amplitude: float, *, name: str | None = None
) -> ResponseAmplitude:
    """The measured value of the run-up curve at the response peak `peak` (from
    `response_peak`): `amplitude` (zero-to-peak in the unit of the peak's quantity: m, m/s or
    m/s^2; of the orbit's major semi-axis, or of x or y, as `peak.of`) with std
    `sigma_amplitude` (same unit). Sees the damping and the unbalance where the peak speed
    hardly does. Name: `name`, default "<peak name> amplitude".

    Raises:
        AnalysisError: one line naming the argument and value.
    """
    if not isinstance(peak, ResponsePeak):
        raise AnalysisError(f"peak: expected a response_peak measurement, got {peak!r}")
    a, s = float(amplitude), float(sigma_amplitude)
    who = f"peak_amplitude of {peak.name!r}"
    if not (math.isfinite(a) and a > 0):
        raise AnalysisError(f"{who}: amplitude must be a finite number > 0 (m), got {amplitude!r}")
    if not (math.isfinite(s) and s > 0):
        raise AnalysisError(f"{who}: sigma_amplitude must be a finite number > 0 (m), got {sigma_amplitude!r}")
    return ResponseAmplitude(a, s, name if name is not None else f"{peak.name} amplitude".strip(), peak)


def peak_spec(m: ResponsePeak | ResponseAmplitude) -> PeakSpec:
    """The `PeakSpec` of a response peak, or of the peak of a response amplitude."""
    p = m.peak if isinstance(m, ResponseAmplitude) else m
    return PeakSpec(
        unbalance=p.unbalance,
        probe=p.probe,
        of=p.of,
        window_hz=p.window_hz,
        near_hz=float(p.hz),
        study_unbalance=p.study_unbalance,
        quantity=p.quantity,
    )


@dataclasses.dataclass(frozen=True)
class Peaks:
    """What the response peaks and amplitudes of a list compute (static).

    Fields:
        peak_specs: the distinct `PeakSpec`s (a peak and its amplitude share one).
        peak_group: per measurement, its index into `peak_specs`.
        peak_amplitude: per measurement, True for an amplitude.
    """

    peak_specs: tuple
    peak_group: tuple
    peak_amplitude: tuple


class ResponsePeakKind(SpectralKind):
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
    key = "peak"
    pairs = False
    needs_damping = True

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
        peak = ResponsePeak(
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
        lo, hi = peak_spec(m).window_hz
        return f"response peak {position + 1}{w} in {lo:.4g}..{hi:.4g} Hz"

    def campbell_point(self, m):
        return 60.0 * m.hz, m.hz

    def part(self, ms, n_dof):
        specs = tuple(peak_spec(m) for m in ms)
        distinct = tuple(dict.fromkeys(specs))
        return Peaks(
            peak_specs=distinct,
            peak_group=tuple(distinct.index(sp) for sp in specs),
            peak_amplitude=tuple(isinstance(m, ResponseAmplitude) for m in ms),
        )

    def compute(self, rotor, part, unbalance, reduction):
        """`peak_speeds` of the distinct peaks: (Hz of rotation, amplitude, position in the
        window, whirl), (P,) each; NaN Hz where a window has no peak."""
        return peak_speeds(rotor, part.peak_specs, unbalance)

    def select(self, sp, part, pairing):
        ph, pa, ppos, pw = sp
        g = np.asarray(part.peak_group)
        value = jnp.where(jnp.asarray(part.peak_amplitude), pa[g], ph[g])
        return value, ppos[g].astype(jnp.int32), pw[g].astype(jnp.int32)

    def pair(self, sp, ms, part):
        """Nothing to pair (each peak is searched in its window at every evaluation).

        Raises:
            PairingError: the starting model has no peak in a window."""
        ph, _, ppos, _ = sp
        for m, g in zip(ms, part.peak_group):
            if not np.isfinite(ph[g]):
                raise self.missing(m)
        return {}, [int(ppos[g]) for g in part.peak_group]

    def check(self, m, positions):
        sp = peak_spec(m)
        node_index(positions, sp.probe, f"measurement {m.name!r}: probe")
        for i, u in enumerate(sp.unbalance):
            node_index(positions, u[0], f"measurement {m.name!r}: unbalance[{i}].at")

    def missing(self, m):
        """The `PairingError` of a response peak (or amplitude) the model lacks in its window."""
        sp = peak_spec(m)
        lo, hi = sp.window_hz
        return PairingError(
            f"measurement {m.name!r}: the starting model has no peak of the unbalance response "
            f"({sp.of} at z = {sp.probe:g} m) in the search window {lo:.6g}..{hi:.6g} Hz (window_hz)"
        )


class ResponseAmplitudeKind(ResponsePeakKind):
    """The run-up curve's value at a response peak (made by kind = "response_peak" with
    `amplitude`, or `peak_amplitude`); zero-to-peak, in the quantity's unit."""

    name = AMPLITUDE
    unit = "m"  # of a displacement curve (`ResponseAmplitude.unit` gives the quantity's)
    loadable = False

    def describe(self, m):
        p = m.peak
        what = "" if p.quantity == "displacement" else f"{p.quantity} "
        return f"response peak amplitude ({what}{p.of} at z = {p.probe:g} m)"

    def campbell_point(self, m):
        return None


KIND = ResponsePeakKind()
AMPLITUDE_KIND = ResponseAmplitudeKind()
