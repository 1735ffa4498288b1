"""kind = "response_curve": a measured 1X run-up (or coast-down) curve at a probe, read from
a CSV file: `rpm,amplitude[,phase_deg]`, the zero-to-peak amplitude in the SI unit of the
quantity (m, m/s or m/s^2) and the phase in the convention of `rotorjax response`
(x(t) = |X| cos(Omega t + phase)).

Residuals, per point: the complex logarithm of predicted / measured,

    log(P / Y) = ln|P| - ln|Y|  +  i (arg P - arg Y),

its real part (the log-amplitude ratio) divided by the relative amplitude error `sigma_rel`,
its imaginary part (the phase difference, wrapped into (-pi, pi]) divided by `sigma_phase_deg`
(in radians). Why this form:

* it is smooth across a phase wrap: only the difference of the phases is wrapped, and it
  reaches +-180 degrees only for a model that is half a cycle off, far from any optimum
  (the raw phase jumps by 360 degrees wherever it crosses 180, often at a resonance);
* it is smooth across resonance and weights every point alike: the relative error of a
  velocity pickup or a proximity probe is what a calibration states, a resonance peak and the
  flanks a decade lower count the same, and an amplitude difference would let the peak alone
  decide;
* it is exactly the noise model of a sensor with a relative gain error and a timing (phase)
  error, so the chi-square and the Laplace intervals mean what they say;
* for small errors it equals the relative complex error (P - Y) / Y, linear in the unbalance,
  which lets the fit eliminate the unbalance by linear least squares (variable projection,
  `rotorjax.identify.kinds._response`).

An absolute amplitude error `sigma` (in the quantity's unit) becomes sigma / |Y| per point.
Direction "major" (the orbit's major semi-axis) has no phase. The curve is predicted with
every `[[unbalance]]` of the study acting at once.

A run with a trial weight (influence-coefficient practice): `trial_weight = {at = m, kg_m = kg m,
phase_deg = deg}` adds that known unbalance to the study's unbalances for this measurement only
(the run was made with the weight attached); its amount and phase are not fitted.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._peaks import QUANTITIES
from .._tables import ConfigError, num, on_node, string
from ._base import Kind
from ._csv import read_columns
from ._curve import CurveRows, check_positive, in_range, phase_sigma, relative_sigma

DIRECTIONS = ("x", "y", "major")


@dataclasses.dataclass(frozen=True, eq=False)
class Curve(CurveRows):
    """A measured response curve (one of the response family: see
    `rotorjax.identify.kinds._response`).

    Fields:
        kind, name, file: as in the config.
        probe: axial position of the probed node (m); direction: "x", "y" or "major".
        quantity: "displacement", "velocity" or "acceleration".
        rpm: rotor speeds (rpm), (S,); amplitude: measured zero-to-peak amplitudes (SI unit
            of the quantity), (S,); phase_deg: measured phases (degrees) or None.
        sigma_log: std of ln(amplitude) per point (sigma_rel, or sigma / amplitude).
        sigma_phase_deg: std of the phase (degrees).
        trial: (at m, kg_m kg m, phase_deg) of a trial weight added to the study's unbalances
            in this run, or None.
    """

    kind: str
    name: str
    file: str
    probe: float
    direction: str
    quantity: str
    rpm: np.ndarray
    amplitude: np.ndarray
    phase_deg: np.ndarray | None
    sigma_log: np.ndarray
    sigma_phase_deg: float
    sigma_text: str = ""
    trial: tuple | None = None  # (at m, kg_m, phase_deg) of the run's trial weight, or None

    excitation = "unbalance"
    QUANTITIES = QUANTITIES

    @property
    def omega(self) -> np.ndarray:
        """Rotor speeds (rad/s) = excitation frequencies of the 1X unbalance response."""
        return self.rpm * (math.pi / 30.0)

    def describe(self) -> str:
        return KIND.describe(self)


class ResponseCurve(Kind):
    name = "response_curve"
    unit = "ln ratio"
    keys = (
        "file", "probe", "direction", "quantity", "sigma_rel", "sigma", "sigma_phase_deg", "rpm_range", "trial_weight",
    )  # fmt: skip
    family = "response"

    def from_table(self, table, where, ctx):
        if not ctx.unbalances:
            raise ConfigError(
                f'{where}.kind: "response_curve" needs the study\'s [[unbalance]] (name, at, kg_m, phase_deg), '
                "which drives it; none is given"
            )
        if "file" not in table:
            raise ConfigError(f"{where}.file: missing required key (a CSV file rpm,amplitude[,phase_deg])")
        probe = num(table, "probe", where, required=True)
        on_node(ctx.rotor.node_positions(), probe, f"{where}.probe")
        direction = string(table, "direction", where, choices=DIRECTIONS, required=True)
        quantity = string(table, "quantity", where, choices=tuple(QUANTITIES), default="displacement")
        cols = read_columns(ctx.base, table["file"], where, required=("rpm", "amplitude"), optional=("phase_deg",))
        name = table["file"]
        rpm, amp = cols["rpm"], cols["amplitude"]
        phase = cols.get("phase_deg")
        if phase is not None and direction == "major":
            raise ConfigError(
                f'{where}.direction: "major" (the orbit\'s major semi-axis) has no phase, but {name!r} has a '
                'phase_deg column; use direction = "x" or "y", or drop the column'
            )
        check_positive(where, name, {"rpm": rpm, "amplitude": amp})
        keep = in_range(table, "rpm_range", where, rpm, "rpm", name, "points")
        if keep is not None:
            rpm, amp = rpm[keep], amp[keep]
            phase = phase[keep] if phase is not None else None
        if "sigma_rel" in table and "sigma" in table:
            raise ConfigError(
                f"{where}.sigma: give sigma_rel (relative) or sigma (absolute), not both, got {table['sigma']!r}"
            )
        sigma = num(table, "sigma", where, positive=True)
        if sigma is not None:
            sigma_log = sigma / amp
            text = f"{sigma:g} {QUANTITIES[quantity][0]}"
        else:
            rel = relative_sigma(table, where)
            sigma_log = np.full(rpm.shape, rel)
            text = f"{100 * rel:g} %"
        sph = phase_sigma(table, where)
        if phase is None and "sigma_phase_deg" in table:
            raise ConfigError(f"{where}.sigma_phase_deg: {name!r} has no phase_deg column, got {sph:g}")
        if phase is not None:
            text += f", {sph:g} deg"
        trial = trial_weight(table, where, ctx)
        return [
            Curve(
                self.name,
                table["name"],
                name,
                probe,
                direction,
                quantity,
                rpm,
                amp,
                phase,
                sigma_log,
                sph,
                text,
                trial,
            )
        ]

    def describe(self, m):
        ph = " and phase" if m.phase_deg is not None else ""
        t = m.trial
        tw = "" if t is None else f", trial weight {t[1]:g} kg m at z = {t[0]:g} m, {t[2]:g} deg"
        return f"run-up {m.quantity} {m.direction}{ph} at z = {m.probe:g} m, {m.points} points{tw}"


#: the keys of a trial weight's table
TRIAL_KEYS = ("at", "kg_m", "phase_deg")


def trial_weight(table, where, ctx):
    """(at, kg_m, phase_deg) of `table`'s `trial_weight = {at, kg_m, phase_deg}`, or None."""
    if "trial_weight" not in table:
        return None
    t = table["trial_weight"]
    w = f"{where}.trial_weight"
    if not isinstance(t, dict):
        raise ConfigError(f"{w}: expected a table {{at = m, kg_m = kg m, phase_deg = deg}}, got {t!r}")
    extra = sorted(set(t) - set(TRIAL_KEYS))
    if extra:
        raise ConfigError(f"{w}.{extra[0]}: unknown key (a trial weight has {', '.join(TRIAL_KEYS)}), got {extra[0]!r}")
    at = num(t, "at", w, required=True)
    on_node(ctx.rotor.node_positions(), at, f"{w}.at")
    kg = num(t, "kg_m", w, required=True, positive=True)
    phase = num(t, "phase_deg", w, default=0.0)
    return (float(at), float(kg), float(phase))


KIND = ResponseCurve()
