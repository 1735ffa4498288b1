"""Measurements and their predictions: natural frequencies at a speed, critical speeds.

Predictions use the library's analyses (`rotorjax.modes`, `rotorjax.critical_speeds`), all
speeds of one kind in one vmapped call.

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
  speeds of that whirl (a static index into the ascending, `inf`-padded array).

Pairings are one-to-one within one speed (or one excitation order).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import RotorjaxError
from ..analyses import critical_speeds, modes
from ._fit import batch_map

KINDS = ("natural_frequency", "critical_speed")
WHIRLS = {"forward": 1, "backward": -1}
WHIRL_NAMES = {1: "forward", -1: "backward", 0: "none"}


class PairingError(RotorjaxError):
    """A measurement has no predicted mode or critical speed to pair with."""


@dataclasses.dataclass(frozen=True)
class Measurement:
    """One measured resonance.

    Arguments:
        kind: "natural_frequency" (a damped natural frequency at `rpm`) or "critical_speed"
            (the rotation frequency, in Hz, at which `order` x rotation meets a natural
            frequency).
        hz: measured value (Hz; for a critical speed: rpm / 60).
        sigma_hz: its standard deviation (Hz), > 0.
        name: label for reports.
        rpm: speed of the test (natural frequencies only), rpm.
        order: excitation order (critical speeds only; 1 = 1X unbalance).
        whirl: "forward", "backward" or None (any).
        mode: 1-based position in the ascending list of modes at `rpm` (natural
            frequencies only); None to pair automatically.
    """

    kind: str
    hz: float
    sigma_hz: float
    name: str = ""
    rpm: float = 0.0
    order: float = 1.0
    whirl: str | None = None
    mode: int | None = None

    def describe(self) -> str:
        w = f", {self.whirl}" if self.whirl else ""
        if self.kind == "critical_speed":
            return f"{self.order:g}X critical speed{w}"
        m = f", mode {self.mode}" if self.mode else ""
        return f"natural frequency at {self.rpm:g} rpm{w}{m}"


def natural_frequency(hz, sigma_hz, *, rpm=0.0, whirl=None, mode=None, name="") -> Measurement:
    """A measured natural frequency (Hz) at `rpm`, with std `sigma_hz`."""
    return Measurement("natural_frequency", float(hz), float(sigma_hz), name, rpm=float(rpm), whirl=whirl, mode=mode)


def critical_speed(hz, sigma_hz, *, order=1.0, whirl=None, name="") -> Measurement:
    """A measured critical speed as rotation frequency (Hz = rpm / 60), with std `sigma_hz`."""
    return Measurement("critical_speed", float(hz), float(sigma_hz), name, order=float(order), whirl=whirl)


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


def layout(measurements, n_dof: int) -> Layout:
    """The `Layout` of `measurements` for a model with `n_dof` degrees of freedom."""
    ms = tuple(measurements)
    freq_i = tuple(i for i, m in enumerate(ms) if m.kind == "natural_frequency")
    crit_i = tuple(i for i, m in enumerate(ms) if m.kind == "critical_speed")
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
    )


def mode_count(measurements, n_dof: int) -> int:
    """How many modes to compute per speed: enough margin to track the paired ones."""
    freq = [m for m in measurements if m.kind == "natural_frequency"]
    top = max([m.mode or 0 for m in freq] + [0])
    return int(min(n_dof, max(8, 2 * len(freq) + 6, top + 4)))


def spectra(rotor, lay: Layout):
    """All predicted modes at the distinct speeds (frequency Hz, whirl, shape) and critical
    speeds (Hz of rotation, whirl) at the distinct orders, each kind in one batched call
    (`batch_map`: vmap, or lax.map where batched LAPACK can deadlock)."""
    out = {}
    if lay.speeds:
        # the full model: exact values for the fit (the models are small)
        m = batch_map(lambda r: modes(rotor, r, count=lay.count, reduction="full"), jnp.asarray(lay.speeds, dtype=float))
        out["freq"] = (m.frequency_hz, m.whirl, m.shape)
    if lay.orders:
        c = batch_map(lambda n: critical_speeds(rotor, n, reduction="full"), jnp.asarray(lay.orders, dtype=float))
        out["crit"] = (c.rpm / 60.0, c.whirl)
    return out


def _mac(reference, shapes):
    """Modal assurance criterion |a^H b|^2 / (|a|^2 |b|^2): reference (M, N), shapes (M, K, N)."""
    num = jnp.abs(jnp.einsum("mn,mkn->mk", jnp.conj(reference), shapes)) ** 2
    den = jnp.sum(jnp.abs(reference) ** 2, -1)[:, None] * jnp.sum(jnp.abs(shapes) ** 2, -1)
    return num / den


def predict(rotor, lay: Layout, pairing: dict):
    """Predicted values (Hz) of the paired modes, and their 0-based positions.

    Arguments:
        rotor: the model (traced values welcome).
        lay: the measurements' `Layout` (static).
        pairing: arrays from `pair` (traced welcome): "reference" (Mf, N) mode shapes,
            "freq_mode" (Mf,) fixed 0-based positions or -1 (track by MAC), "crit_rank"
            (Mc,) rank among the critical speeds of the measurement's whirl.

    Positions: in the ascending list of modes at the measurement's speed (natural
    frequencies) or of the finite critical speeds of that order (critical speeds).
    No Python loop over speeds or modes; jit, vmap and jacfwd work.

    Returns:
        (hz, position), arrays of shape (number of measurements,).
    """
    M = len(lay.freq_index) + len(lay.crit_index)
    sp = spectra(rotor, lay)
    hz = jnp.zeros(M)
    pos = jnp.zeros(M, jnp.int32)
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
    return hz, pos


def _greedy(cost):
    """One-to-one assignment rows -> columns by increasing cost (inf = not allowed)."""
    cost = np.array(cost, dtype=float)
    out = [-1] * cost.shape[0]
    while np.isfinite(cost).any():
        r, c = np.unravel_index(np.argmin(cost), cost.shape)
        out[r] = int(c)
        cost[r, :] = np.inf
        cost[:, c] = np.inf
    return out


def pair(sp, measurements, lay: Layout) -> tuple:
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
            the named whirl, a `mode` beyond the computed ones).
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
            for a, j in enumerate(rows):
                m = ms[lay.freq_index[j]]
                if m.mode is not None:
                    if m.mode > count:
                        raise PairingError(f"measurement {m.name!r}: mode {m.mode} is beyond the {count} modes computed")
                    cost[a, m.mode - 1] = -1.0  # fixed: assigned first
                    continue
                ok = (lay.freq_whirl[j] == 0) | (w[gi] == lay.freq_whirl[j])
                cost[a] = np.where(ok, np.abs(f[gi] - m.hz), np.inf)
            for j, c in zip(rows, _greedy(cost)):
                if c < 0:
                    m = ms[lay.freq_index[j]]
                    raise PairingError(
                        f"measurement {m.name!r}: no predicted {m.whirl + ' ' if m.whirl else ''}mode at "
                        f"{m.rpm:g} rpm left to pair with (each mode pairs with one measurement)"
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
    pairing = {
        "reference": np.array(reference) if reference else np.zeros((0, 1), complex),
        "freq_mode": np.array(freq_mode, dtype=np.int32),
        "crit_rank": np.array(crit_rank, dtype=np.int32),
    }
    return pairing, tuple(start)


def describe_pairing(measurement: Measurement, position: int, whirl_code: int | None = None) -> str:
    """'mode 3 (forward) at 1800 rpm' / 'critical speed 2 (backward), 1X' for reports."""
    w = f" ({WHIRL_NAMES[int(whirl_code)]})" if whirl_code is not None else ""
    if measurement.kind == "natural_frequency":
        return f"mode {position + 1}{w} at {measurement.rpm:g} rpm"
    return f"critical speed {position + 1}{w}, {measurement.order:g}X"


__all__ = [
    "KINDS",
    "Measurement",
    "Layout",
    "PairingError",
    "critical_speed",
    "describe_pairing",
    "natural_frequency",
    "layout",
    "pair",
    "spectra",
    "predict",
]
