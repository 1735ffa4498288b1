"""Measurements and their predictions: natural frequencies at a speed, critical speeds,
run-up (unbalance response) peaks.

Predictions use the library's analyses (`rotorjax.modes`, `rotorjax.critical_speeds`, all
speeds of one kind in one vmapped call; `rotorjax.unbalance_response` and `find_peaks` for
response peaks, refined by differentiable Newton steps: see `rotorjax.identify._peaks`).

Pairing (which predicted mode a measurement is compared with) is decided once, on the
starting model, and then kept fixed so that the residuals are smooth functions of the
parameters:

* natural frequency: the `mode` named in the measurement (1-based position in the ascending
  list `rotorjax modes` prints), else the nearest predicted frequency (of the named whirl);
  its mode shape at the starting model becomes the reference, and at every later
  evaluation the predicted mode with the largest MAC against that reference is used, so a
  mode keeps its identity when frequencies cross during the fit;
* critical speed: the nearest valid (finite) critical speed of the named whirl (any whirl
  if none is named) at the starting model; the fit then keeps its rank among the critical
  speeds of that whirl (a static index into the ascending, `inf`-padded array);
* response peak (and its amplitude): at every evaluation, the peak of the run-up curve in
  the measurement's search window nearest the measured speed (the pairing only checks that
  the starting model has one).

Pairings are one-to-one within one speed (or one excitation order). Automatic pairing of
natural frequencies is one-to-one in distinct frequencies: the two modes of a degenerate
pair (the x and y modes of an isotropic rotor at rest, equal to `DEGENERATE` relative) are
one physical frequency, so two measurements are never paired with the same pair unless
their `mode`s say so.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import AnalysisError, RotorjaxError
from ..analyses import WHIRL_LABELS, critical_speeds, modes, node_index
from ..eigen import choose_solver
from ..model import Rotor
from ..reduction import FrozenBasis, frozen_basis
from ._peaks import DEFAULT_WINDOW, OFS, QUANTITIES, PeakSpec, peak_speeds

#: the amplitude of a response peak (made by `peak_amplitude`, or `amplitude` in a config)
AMPLITUDE = "response_amplitude"
PEAK_KINDS = ("response_peak", AMPLITUDE)
#: relative frequency difference below which two modes are one degenerate pair
DEGENERATE = 1e-7
#: the whirl a measurement may name, and its code (the labels: `WHIRL_LABELS`)
WHIRLS = {label: code for code, label in WHIRL_LABELS.items() if code}


class PairingError(RotorjaxError):
    """A measurement has no predicted mode or critical speed to pair with."""


@dataclasses.dataclass(frozen=True)
class Measurement:
    """One measured resonance.

    Arguments:
        kind: "natural_frequency" (a damped natural frequency at `rpm`), "critical_speed"
            (the rotation frequency, in Hz, at which `order` x rotation meets a natural
            frequency) or "response_peak" (the rotation frequency, in Hz, of a peak of the
            steady-state unbalance response at `probe`); "response_amplitude" (the run-up
            curve's value at that peak: `peak_amplitude`).
        hz: measured value (Hz; for a critical speed or response peak: rpm / 60; for a
            response amplitude: metres, zero-to-peak).
        sigma_hz: its standard deviation (Hz), > 0.
        name: label for reports.
        rpm: speed of the test (natural frequencies only), rpm.
        order: excitation order (critical speeds only; 1 = 1X unbalance).
        whirl: "forward", "backward" or None (any).
        mode: 1-based position in the ascending list of modes at `rpm` (natural
            frequencies only); None to pair automatically.
        unbalance: response peaks only: ((at m, kg_m kg m, phase_deg), ...), one or more.
        probe: response peaks only: axial position of the probed node (m).
        of: response peaks only: "major" (orbit major semi-axis), "x" or "y" amplitude.
        window_hz: response peaks only: (low, high) search window, Hz of rotation.
        peak_hz: response amplitudes only: the measured speed of their peak (Hz).
        study_unbalance: response peaks only: `unbalance` is the study's `[[unbalance]]`
            (its amounts and phases follow the fitted values).
        quantity: response peaks only: the run-up curve's quantity, "displacement",
            "velocity" or "acceleration" (an amplitude is then in m, m/s or m/s^2).
        band_hz: response peaks only: (low, high) Hz of rotation, or None: after the fit,
            the measured peaks that share this band (and curve) must be the curve's
            largest peaks in it, each at least a tenth of the largest
            (`rotorjax.identify.band_check`).

    `value` and `sigma` name the measured number and its std in its `unit` (`hz` and
    `sigma_hz` are the same numbers under their historical names: a response amplitude holds
    metres there).
    """

    kind: str
    hz: float
    sigma_hz: float
    name: str = ""
    rpm: float = 0.0
    order: float = 1.0
    whirl: str | None = None
    mode: int | None = None
    unbalance: tuple = ()
    probe: float | None = None
    of: str = "major"
    window_hz: tuple | None = None
    peak_hz: float | None = None
    study_unbalance: bool = False
    quantity: str = "displacement"
    band_hz: tuple | None = None

    @property
    def value(self) -> float:
        return self.hz

    @property
    def sigma(self) -> float:
        return self.sigma_hz

    @property
    def size(self) -> int:
        return 1

    @property
    def unit(self) -> str:
        if self.kind == AMPLITUDE:
            return QUANTITIES[self.quantity][0]
        from .kinds import kind_of

        return kind_of(self).unit

    def describe(self) -> str:
        from .kinds import kind_of

        return kind_of(self).describe(self)


def natural_frequency(
    hz: float,
    sigma_hz: float,
    *,
    rpm: float = 0.0,
    whirl: str | None = None,
    mode: int | None = None,
    name: str = "",
) -> Measurement:
    """A measured natural frequency (Hz) at `rpm`, with std `sigma_hz`."""
    return Measurement("natural_frequency", float(hz), float(sigma_hz), name, rpm=float(rpm), whirl=whirl, mode=mode)


def critical_speed(
    hz: float, sigma_hz: float, *, order: float = 1.0, whirl: str | None = None, name: str = ""
) -> Measurement:
    """A measured critical speed as rotation frequency (Hz = rpm / 60), with std `sigma_hz`."""
    return Measurement("critical_speed", float(hz), float(sigma_hz), name, order=float(order), whirl=whirl)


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
) -> Measurement:
    """A measured run-up peak: the rotation frequency (Hz = rpm / 60) of a peak of the
    steady-state unbalance response at the node at `probe` (m), with std `sigma_hz`.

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
    return Measurement(
        "response_peak",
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
    peak: Measurement, amplitude: float, sigma_amplitude: float, *, name: str | None = None
) -> Measurement:
    """The measured value of the run-up curve at the response peak `peak` (from
    `response_peak`): `amplitude` (m, zero-to-peak; of the orbit's major semi-axis, or of x or
    y, as `peak.of`) with std `sigma_amplitude` (m). Sees the damping and the unbalance where
    the peak speed hardly does. Name: `name`, default "<peak name> amplitude".

    Raises:
        AnalysisError: one line naming the argument and value.
    """
    if not isinstance(peak, Measurement) or peak.kind != "response_peak":
        raise AnalysisError(f"peak: expected a response_peak measurement, got {peak!r}")
    a, s = float(amplitude), float(sigma_amplitude)
    who = f"peak_amplitude of {peak.name!r}"
    if not (math.isfinite(a) and a > 0):
        raise AnalysisError(f"{who}: amplitude must be a finite number > 0 (m), got {amplitude!r}")
    if not (math.isfinite(s) and s > 0):
        raise AnalysisError(f"{who}: sigma_amplitude must be a finite number > 0 (m), got {sigma_amplitude!r}")
    return dataclasses.replace(
        peak,
        kind=AMPLITUDE,
        hz=a,
        sigma_hz=s,
        name=name if name is not None else f"{peak.name} amplitude".strip(),
        peak_hz=peak.hz,
    )


def check_measurements(measurements: Sequence[Measurement], rotor: Rotor) -> None:
    """Model-dependent checks (a probe or unbalance off the shaft or between nodes).

    Raises:
        AnalysisError: one line naming the measurement, the field and the value.
    """
    positions = np.asarray(rotor.node_positions())
    for m in measurements:
        if m.kind not in PEAK_KINDS:
            continue
        node_index(positions, m.probe, f"measurement {m.name!r}: probe")
        for i, u in enumerate(m.unbalance):
            node_index(positions, u[0], f"measurement {m.name!r}: unbalance[{i}].at")


def peak_spec(m: Measurement) -> PeakSpec:
    near = m.hz if m.kind == "response_peak" else m.peak_hz
    return PeakSpec(
        unbalance=m.unbalance,
        probe=m.probe,
        of=m.of,
        window_hz=m.window_hz,
        near_hz=float(near),
        study_unbalance=m.study_unbalance,
        quantity=m.quantity,
    )


@dataclasses.dataclass(frozen=True)
class Layout:
    """The static structure of a list of measurements (hashable; fixes what is compiled).

    Fields:
        count: modes computed at each speed.
        speeds: distinct speeds (rpm) of the natural-frequency measurements.
        orders: distinct excitation orders of the critical-speed measurements.
        freq_index, crit_index: positions (in the measurement list) of each kind.
        freq_group, crit_group: index into `speeds` / `orders` per measurement.
        freq_whirl, crit_whirl: +1 / -1, or 0 for any.
        peak_index: positions of the response peaks and amplitudes; peak_specs: the distinct
            `PeakSpec`s; peak_group: index into `peak_specs` per such measurement;
            peak_amplitude: True for an amplitude.
    """

    count: int
    speeds: tuple
    orders: tuple
    freq_index: tuple
    crit_index: tuple
    freq_group: tuple
    crit_group: tuple
    freq_whirl: tuple
    crit_whirl: tuple
    peak_index: tuple = ()
    peak_specs: tuple = ()
    peak_group: tuple = ()
    peak_amplitude: tuple = ()


def layout(measurements: Sequence[Measurement], n_dof: int) -> Layout:
    """The `Layout` of `measurements` for a model with `n_dof` degrees of freedom."""
    ms = tuple(measurements)
    freq_i = tuple(i for i, m in enumerate(ms) if m.kind == "natural_frequency")
    crit_i = tuple(i for i, m in enumerate(ms) if m.kind == "critical_speed")
    peak_i = tuple(i for i, m in enumerate(ms) if m.kind in PEAK_KINDS)
    specs = tuple(peak_spec(ms[i]) for i in peak_i)
    distinct = tuple(dict.fromkeys(specs))
    speeds = tuple(sorted({float(ms[i].rpm) for i in freq_i}))
    orders = tuple(sorted({float(ms[i].order) for i in crit_i}))
    return Layout(
        count=mode_count(ms, n_dof),
        speeds=speeds,
        orders=orders,
        freq_index=freq_i,
        crit_index=crit_i,
        freq_group=tuple(speeds.index(float(ms[i].rpm)) for i in freq_i),
        crit_group=tuple(orders.index(float(ms[i].order)) for i in crit_i),
        freq_whirl=tuple(WHIRLS.get(ms[i].whirl, 0) for i in freq_i),
        crit_whirl=tuple(WHIRLS.get(ms[i].whirl, 0) for i in crit_i),
        peak_index=peak_i,
        peak_specs=distinct,
        peak_group=tuple(distinct.index(sp) for sp in specs),
        peak_amplitude=tuple(ms[i].kind == AMPLITUDE for i in peak_i),
    )


def mode_count(measurements, n_dof: int) -> int:
    """How many modes to compute per speed: enough margin to track the paired ones (named
    modes need 4 above the highest; modes paired automatically twice their number at one
    speed, plus 6)."""
    freq = [m for m in measurements if m.kind == "natural_frequency"]
    top = max([m.mode or 0 for m in freq] + [0])
    per_speed = {}
    for m in freq:
        per_speed[m.rpm] = per_speed.get(m.rpm, 0) + (m.mode is None)
    auto = max(per_speed.values(), default=0)
    return int(min(n_dof, max(8, 2 * auto + 6 if auto else 0, top + 4)))


def spectra(rotor: Rotor, lay: Layout, unbalance: Any = None, reduction: Any = "full") -> dict:
    """All predicted modes at the distinct speeds (frequency Hz, whirl, shape) and critical
    speeds (Hz of rotation, whirl) at the distinct orders, each kind in one batched call
    (`jax.vmap`); the response peaks (Hz of rotation, amplitude, position in the window,
    whirl), `peak_speeds` of the distinct peaks (one locating basis for all, one vmapped
    evaluation per curve); a peak driven by the study's unbalances uses `unbalance` =
    (kg_m (U,), phase_deg (U,)) when given (traced welcome). `reduction`: "full", a basis size for the modes and
    critical speeds (the basis is built from the model at hand, so it follows the fit's
    iterate), or a `rotorjax.reduction.FrozenBasis` the modes are projected on (critical
    speeds then rebuild a basis of its `size`)."""
    out = {}
    if lay.speeds and reduction != "full" and not isinstance(reduction, FrozenBasis):
        # one basis for every speed: it is built from the model at rest (or at its tables'
        # reference speed), the same at each speed, so it is built once (`frozen_basis`)
        reduction = frozen_basis(rotor, choose_solver(rotor, None), reduction)
    if lay.speeds:
        # a speed of 0 is passed as a number, so that `modes` can take its rest path (the real
        # pencil K q = w^2 M q on an undamped rotor); the others in one vmapped call
        moving = [s for s in lay.speeds if s != 0.0]
        parts = []
        if 0.0 in lay.speeds:
            m0 = modes(rotor, 0.0, count=lay.count, reduction=reduction)
            parts.append(jax.tree_util.tree_map(lambda a: a[None], (m0.frequency_hz, m0.whirl, m0.shape)))
        if moving:
            m = jax.vmap(lambda r: modes(rotor, r, count=lay.count, reduction=reduction))(
                jnp.asarray(moving, dtype=float)
            )
            parts.append((m.frequency_hz, m.whirl, m.shape))
        # back to the order of lay.speeds (ascending): 0 sits among the others by its sign
        where = ([lay.speeds.index(0.0)] if 0.0 in lay.speeds else []) + [lay.speeds.index(s) for s in moving]
        order = np.argsort(where)
        out["freq"] = tuple(jnp.concatenate([p[i] for p in parts], axis=0)[order] for i in range(3))
    if lay.orders:
        # critical speeds have no frozen-basis path: they rebuild the basis of that size
        crit_reduction = reduction.size if isinstance(reduction, FrozenBasis) else reduction
        c = jax.vmap(lambda n: critical_speeds(rotor, order=n, reduction=crit_reduction))(
            jnp.asarray(lay.orders, dtype=float)
        )
        out["crit"] = (c.rpm / 60.0, c.whirl)
    if lay.peak_specs:
        out["peak"] = peak_speeds(rotor, lay.peak_specs, unbalance)
    return out


def _mac(reference, shapes):
    """Modal assurance criterion |a^H b|^2 / (|a|^2 |b|^2): reference (M, N), shapes (M, K, N)."""
    num = jnp.abs(jnp.einsum("mn,mkn->mk", jnp.conj(reference), shapes)) ** 2
    den = jnp.sum(jnp.abs(reference) ** 2, -1)[:, None] * jnp.sum(jnp.abs(shapes) ** 2, -1)
    return num / den


def predict(
    rotor: Rotor,
    lay: Layout,
    pairing: dict,
    unbalance: Any = None,
    reduction: Any = "full",
    *,
    with_whirl: bool = False,
) -> tuple:
    """Predicted values (Hz) of the paired modes, and their 0-based positions.

    Arguments:
        rotor: the model (traced values welcome).
        lay: the measurements' `Layout` (static).
        pairing: arrays from `pair` (traced welcome): "reference" (Mf, N) mode shapes,
            "freq_mode" (Mf,) fixed 0-based positions or -1 (track by MAC), "crit_rank"
            (Mc,) rank among the critical speeds of the measurement's whirl.
        unbalance: (kg_m, phase_deg) of the study's unbalances, for the response peaks they
            drive (None: the values in the measurements).

    Positions: in the ascending list of modes at the measurement's speed (natural
    frequencies), of the finite critical speeds of that order (critical speeds) or of the
    peaks of the run-up curve in the search window (response peaks; hz is NaN when the
    window has none; a response amplitude is in metres).
    No Python loop over speeds or modes; jit, vmap and jacfwd work.

    Returns:
        (hz, position), arrays of shape (number of measurements,); with `with_whirl` also the
        whirl code (+1 forward, -1 backward, 0 none) of each paired mode, critical speed or
        peak: (hz, position, whirl).
    """
    M = len(lay.freq_index) + len(lay.crit_index) + len(lay.peak_index)
    sp = spectra(rotor, lay, unbalance, reduction)
    hz = jnp.zeros(M)
    pos = jnp.zeros(M, jnp.int32)
    whirl = jnp.zeros(M, jnp.int32)
    if lay.freq_index:
        f, w, shp = sp["freq"]  # (S, K), (S, K), (S, K, N)
        g = np.asarray(lay.freq_group)
        fw = jnp.asarray(lay.freq_whirl)[:, None]
        fixed = jnp.asarray(pairing["freq_mode"])[:, None]
        mac = _mac(jnp.asarray(pairing["reference"]), shp[g])  # (Mf, K)
        allowed = (fw == 0) | (w[g] == fw)
        k = jnp.arange(f.shape[1])[None, :]
        by_mac = jnp.where(allowed, mac, -1.0)
        by_position = jnp.where(k == fixed, 1.0, -1.0)
        idx = jnp.argmax(jnp.where(fixed >= 0, by_position, by_mac), axis=1)
        sel = jnp.take_along_axis(f[g], idx[:, None], axis=1)[:, 0]
        ii = np.asarray(lay.freq_index)
        hz = hz.at[ii].set(sel)
        pos = pos.at[ii].set(idx.astype(jnp.int32))
        whirl = whirl.at[ii].set(jnp.take_along_axis(w[g], idx[:, None], axis=1)[:, 0].astype(jnp.int32))
    if lay.crit_index:
        c, cw = sp["crit"]  # (O, C)
        g = np.asarray(lay.crit_group)
        want = jnp.asarray(lay.crit_whirl)[:, None]
        allowed = (want == 0) | (cw[g] == want)
        vals = jnp.sort(jnp.where(allowed, c[g], jnp.inf), axis=1)
        rank = jnp.asarray(pairing["crit_rank"])
        sel = jnp.take_along_axis(vals, rank[:, None], axis=1)[:, 0]
        position = jnp.sum(jnp.isfinite(c[g]) & (c[g] < sel[:, None]), axis=1)
        ii = np.asarray(lay.crit_index)
        hz = hz.at[ii].set(sel)
        pos = pos.at[ii].set(position.astype(jnp.int32))
        at = jnp.argmin(jnp.where(allowed & jnp.isfinite(c[g]), jnp.abs(c[g] - sel[:, None]), jnp.inf), axis=1)
        whirl = whirl.at[ii].set(jnp.take_along_axis(cw[g], at[:, None], axis=1)[:, 0].astype(jnp.int32))
    if lay.peak_index:
        ph, pa, ppos, pw = sp["peak"]
        g = np.asarray(lay.peak_group)
        ii = np.asarray(lay.peak_index)
        hz = hz.at[ii].set(jnp.where(jnp.asarray(lay.peak_amplitude), pa[g], ph[g]))
        pos = pos.at[ii].set(ppos[g])
        whirl = whirl.at[ii].set(pw[g].astype(jnp.int32))
    return (hz, pos, whirl) if with_whirl else (hz, pos)


def _greedy(cost, groups=None):
    """One-to-one assignment rows -> columns by increasing cost (inf = not allowed).

    `groups` (one label per column): assigning a column takes every column with its label
    (a degenerate pair is one frequency); None: every column is its own group."""
    cost = np.array(cost, dtype=float)
    groups = np.arange(cost.shape[1]) if groups is None else np.asarray(groups)
    out = [-1] * cost.shape[0]
    while np.isfinite(cost).any():
        r, c = np.unravel_index(np.argmin(cost), cost.shape)
        out[r] = int(c)
        cost[r, :] = np.inf
        cost[:, groups == groups[c]] = np.inf
    return out


def _degenerate_groups(f):
    """A label per mode: modes whose frequencies (ascending) agree to `DEGENERATE` relative
    share one (the x/y pair of an isotropic rotor at rest)."""
    f = np.asarray(f, dtype=float)
    labels = np.zeros(f.shape[0], dtype=int)
    scale = max(float(np.max(np.abs(f))) if f.size else 0.0, 1e-300)
    for k in range(1, f.shape[0]):
        same = abs(f[k] - f[k - 1]) <= DEGENERATE * max(abs(f[k]), abs(f[k - 1]), 1e-12 * scale)
        labels[k] = labels[k - 1] if same else labels[k - 1] + 1
    return labels


def no_peak_error(m: Measurement) -> PairingError:
    """The `PairingError` of a response peak the starting model lacks in its search window."""
    lo, hi = m.window_hz
    return PairingError(
        f"measurement {m.name!r}: the starting model has no peak of the unbalance response "
        f"({m.of} at z = {m.probe:g} m) in the search window {lo:.6g}..{hi:.6g} Hz (window_hz)"
    )


def pair(sp: dict, measurements: Sequence[Measurement], lay: Layout) -> tuple:
    """Pair every measurement with a predicted mode, given the starting model's spectra.

    Arguments:
        sp: `spectra(starting_rotor, lay)` (concrete; compute it with the rotor the fit
            traces, so that the solver path is the same).
        measurements: the `Measurement`s.
        lay: their `Layout`.

    Returns:
        (pairing, start_position): the arrays `predict` takes, and the 0-based position
        of each paired mode at the starting model.

    Raises:
        PairingError: when a measurement has nothing to pair with (no critical speed of
            the named whirl, a `mode` beyond the computed ones or named twice, no mode or
            degenerate pair left, no response peak in the search window).
    """
    ms = tuple(measurements)
    sp = jax.tree_util.tree_map(np.asarray, sp)
    count = lay.count
    start = [0] * len(ms)
    freq_mode, reference = [], []
    if lay.freq_index:
        f, w, shp = sp["freq"]
        chosen = {}
        for gi in range(len(lay.speeds)):
            rows = [j for j, g in enumerate(lay.freq_group) if g == gi]
            cost = np.full((len(rows), count), np.inf)
            fixed = {}
            for a, j in enumerate(rows):
                m = ms[lay.freq_index[j]]
                if m.mode is not None:
                    if m.mode > count:
                        raise PairingError(
                            f"measurement {m.name!r}: mode {m.mode} is beyond the {count} modes computed"
                        )
                    if m.mode - 1 in fixed.values():
                        raise PairingError(
                            f"measurement {m.name!r}: mode {m.mode} is already "
                            f"named by another measurement at {m.rpm:g} rpm"
                        )
                    fixed[j] = m.mode - 1
                    continue
                ok = (lay.freq_whirl[j] == 0) | (w[gi] == lay.freq_whirl[j])
                cost[a] = np.where(ok, np.abs(f[gi] - m.hz), np.inf)
            # a named mode is the user's choice (both modes of a pair may be named); it takes
            # its whole degenerate pair away from the automatic pairing
            groups = _degenerate_groups(f[gi])
            taken = np.isin(groups, [groups[c] for c in fixed.values()])
            cost[:, taken] = np.inf
            for j, c in zip(rows, _greedy(cost, groups)):
                if j in fixed:
                    chosen[j] = fixed[j]
                    continue
                if c < 0:
                    m = ms[lay.freq_index[j]]
                    raise PairingError(
                        f"measurement {m.name!r}: no predicted {m.whirl + ' ' if m.whirl else ''}mode at "
                        f"{m.rpm:g} rpm left to pair with (each mode, or degenerate pair, pairs with one "
                        f"measurement; name the mode to pair two with one pair)"
                    )
                chosen[j] = c
        for j, i in enumerate(lay.freq_index):
            m = ms[i]
            freq_mode.append(m.mode - 1 if m.mode is not None else -1)
            reference.append(shp[lay.freq_group[j], chosen[j]])
            start[i] = chosen[j]
    crit_rank = []
    if lay.crit_index:
        c, cw = sp["crit"]
        ranks = {}
        for gi in range(len(lay.orders)):
            rows = [j for j, g in enumerate(lay.crit_group) if g == gi]
            cost = np.full((len(rows), c.shape[1]), np.inf)
            for a, j in enumerate(rows):
                ok = np.isfinite(c[gi]) & ((lay.crit_whirl[j] == 0) | (cw[gi] == lay.crit_whirl[j]))
                cost[a] = np.where(ok, np.abs(c[gi] - ms[lay.crit_index[j]].hz), np.inf)
            for j, col in zip(rows, _greedy(cost)):
                m = ms[lay.crit_index[j]]
                if col < 0:
                    raise PairingError(
                        f"measurement {m.name!r}: the starting model has no {m.whirl + ' ' if m.whirl else ''}"
                        f"{m.order:g}X critical speed left to pair with"
                    )
                same = np.isfinite(c[gi]) & ((lay.crit_whirl[j] == 0) | (cw[gi] == lay.crit_whirl[j]))
                ranks[j] = int(np.sum(same & (c[gi] < c[gi, col])))
                start[lay.crit_index[j]] = int(np.sum(np.isfinite(c[gi]) & (c[gi] < c[gi, col])))
        crit_rank = [ranks[j] for j in range(len(lay.crit_index))]
    if lay.peak_index:
        ph, _, ppos, _ = sp["peak"]
        for j, i in enumerate(lay.peak_index):
            m = ms[i]
            g = lay.peak_group[j]
            if not np.isfinite(ph[g]):
                raise no_peak_error(m)
            start[i] = int(ppos[g])
    pairing = empty_pairing()
    if reference:
        pairing["reference"] = np.array(reference)
    pairing["freq_mode"] = np.array(freq_mode, dtype=np.int32)
    pairing["crit_rank"] = np.array(crit_rank, dtype=np.int32)
    return pairing, tuple(start)


def empty_pairing() -> dict:
    """The pairing arrays (`pair`) of a layout without natural frequencies and critical speeds
    (response peaks alone are searched in their windows at every iterate: nothing to pair)."""
    return {
        "reference": np.zeros((0, 1), complex),
        "freq_mode": np.zeros(0, dtype=np.int32),
        "crit_rank": np.zeros(0, dtype=np.int32),
    }


def describe_pairing(measurement: Measurement, position: int, whirl_code: int | None = None) -> str:
    """'mode 3 (forward) at 1800 rpm' / 'critical speed 2 (backward), 1X' for reports."""
    from .kinds import kind_of

    return kind_of(measurement).describe_pairing(measurement, position, whirl_code)


__all__ = [
    "AMPLITUDE",
    "Layout",
    "Measurement",
    "PairingError",
    "check_measurements",
    "critical_speed",
    "describe_pairing",
    "empty_pairing",
    "layout",
    "natural_frequency",
    "no_peak_error",
    "pair",
    "peak_amplitude",
    "predict",
    "response_peak",
    "spectra",
]
