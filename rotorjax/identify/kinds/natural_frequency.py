"""kind = "natural_frequency": a damped natural frequency (Hz) at a speed (rpm).

Predicted by `rotorjax.modes` at every distinct speed of the list, all speeds in one vmapped
call (a speed of 0 on its own: the rest path). Pairing: the `mode` named in the measurement
(1-based position in the ascending list `rotorjax modes` prints), else the nearest predicted
frequency (of the named whirl) on the starting model; its mode shape there becomes the
reference, and at every later evaluation the predicted mode with the largest MAC against that
reference is used, so a mode keeps its identity when frequencies cross during the fit.

Pairings are one-to-one within one speed, and automatic pairing is one-to-one in distinct
frequencies: the two modes of a degenerate pair (the x and y modes of an isotropic rotor at
rest, equal to `DEGENERATE` relative) are one physical frequency, so two measurements are never
paired with the same pair unless their `mode`s say so.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from ...analyses import WHIRL_LABELS, modes
from ...eigen import choose_solver
from ...reduction import FrozenBasis, frozen_basis
from .._tables import ConfigError, integer, num, string
from ._base import WHIRLS, Measurement, PairingError, SpectralKind, greedy

#: relative frequency difference below which two modes are one degenerate pair
DEGENERATE = 1e-7


@dataclasses.dataclass(frozen=True)
class NaturalFrequency(Measurement):
    """A measured damped natural frequency.

    Fields:
        hz: the frequency (Hz); sigma_hz: its standard deviation (Hz), > 0.
        name: label for reports.
        rpm: rotor speed of the test (rpm).
        whirl: "forward", "backward" or None (any).
        mode: 1-based position in the ascending list of modes at `rpm`; None to pair
            automatically.
    """

    hz: float
    sigma_hz: float
    name: str = ""
    rpm: float = 0.0
    whirl: str | None = None
    mode: int | None = None

    kind = "natural_frequency"

    def describe(self) -> str:
        return KIND.describe(self)


def natural_frequency(
    hz: float,
    sigma_hz: float,
    *,
    rpm: float = 0.0,
    whirl: str | None = None,
    mode: int | None = None,
    name: str = "",
) -> NaturalFrequency:
    """A measured natural frequency (Hz) at `rpm`, with std `sigma_hz` (Hz)."""
    return NaturalFrequency(float(hz), float(sigma_hz), name, rpm=float(rpm), whirl=whirl, mode=mode)


@dataclasses.dataclass(frozen=True)
class Modes:
    """What the natural frequencies of a list compute (static).

    Fields:
        count: modes computed at each speed (`mode_count`).
        speeds: distinct speeds (rpm), ascending.
        freq_group: per measurement, its index into `speeds`.
        freq_whirl: per measurement, +1 / -1, or 0 for any.
    """

    count: int
    speeds: tuple
    freq_group: tuple
    freq_whirl: tuple


def mode_count(measurements, n_dof: int) -> int:
    """How many modes to compute per speed: enough margin to track the paired ones (named
    modes need 4 above the highest; modes paired automatically twice their number at one
    speed, plus 6)."""
    top = max([m.mode or 0 for m in measurements] + [0])
    per_speed = {}
    for m in measurements:
        per_speed[m.rpm] = per_speed.get(m.rpm, 0) + (m.mode is None)
    auto = max(per_speed.values(), default=0)
    return int(min(n_dof, max(8, 2 * auto + 6 if auto else 0, top + 4)))


def _mac(reference, shapes):
    """Modal assurance criterion |a^H b|^2 / (|a|^2 |b|^2): reference (M, N), shapes (M, K, N)."""
    num_ = jnp.abs(jnp.einsum("mn,mkn->mk", jnp.conj(reference), shapes)) ** 2
    den = jnp.sum(jnp.abs(reference) ** 2, -1)[:, None] * jnp.sum(jnp.abs(shapes) ** 2, -1)
    return num_ / den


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


class NaturalFrequencyKind(SpectralKind):
    name = "natural_frequency"
    unit = "Hz"
    keys = ("hz", "sigma_hz", "rpm", "whirl", "mode")
    key = "freq"

    def from_table(self, table, where, ctx):
        hz = num(table, "hz", where, required=True, positive=True)
        sigma = num(table, "sigma_hz", where, required=True, positive=True)
        whirl = string(table, "whirl", where, choices=tuple(WHIRLS))
        rpm = num(table, "rpm", where, default=0.0, nonnegative=True)
        mode = integer(table, "mode", where, default=None)
        if whirl is not None and rpm == 0.0:
            raise ConfigError(f"{where}.whirl: a mode at rest (rpm = 0) has no whirl direction, got {whirl!r}")
        return [NaturalFrequency(hz, sigma, table["name"], rpm=rpm, whirl=whirl, mode=mode)]

    def describe(self, m):
        w = f", {m.whirl}" if m.whirl else ""
        mode = f", mode {m.mode}" if m.mode else ""
        return f"natural frequency at {m.rpm:g} rpm{w}{mode}"

    def describe_pairing(self, m, position, whirl_code=None):
        w = f" ({WHIRL_LABELS[int(whirl_code)]})" if whirl_code is not None else ""
        return f"mode {position + 1}{w} at {m.rpm:g} rpm"

    def campbell_point(self, m):
        return m.rpm, m.hz

    def part(self, ms, n_dof):
        speeds = tuple(sorted({float(m.rpm) for m in ms}))
        return Modes(
            count=mode_count(ms, n_dof),
            speeds=speeds,
            freq_group=tuple(speeds.index(float(m.rpm)) for m in ms),
            freq_whirl=tuple(WHIRLS.get(m.whirl, 0) for m in ms),
        )

    def compute(self, rotor, part, unbalance, reduction):
        """(frequency Hz (S, K), whirl (S, K), shape (S, K, N)) of the modes at the speeds. A
        basis size: one basis for every speed, built from the model at rest (or at its tables'
        reference speed), the same at each speed, so it is built once (`frozen_basis`)."""
        if reduction != "full" and not isinstance(reduction, FrozenBasis):
            reduction = frozen_basis(rotor, choose_solver(rotor, None), reduction)
        # a speed of 0 is passed as a number, so that `modes` can take its rest path (the real
        # pencil K q = w^2 M q on an undamped rotor); the others in one vmapped call
        moving = [s for s in part.speeds if s != 0.0]
        parts = []
        if 0.0 in part.speeds:
            m0 = modes(rotor, 0.0, count=part.count, reduction=reduction)
            parts.append(jax.tree_util.tree_map(lambda a: a[None], (m0.frequency_hz, m0.whirl, m0.shape)))
        if moving:
            m = jax.vmap(lambda r: modes(rotor, r, count=part.count, reduction=reduction))(
                jnp.asarray(moving, dtype=float)
            )
            parts.append((m.frequency_hz, m.whirl, m.shape))
        # back to the order of part.speeds (ascending): 0 sits among the others by its sign
        where = ([part.speeds.index(0.0)] if 0.0 in part.speeds else []) + [part.speeds.index(s) for s in moving]
        order = np.argsort(where)
        return tuple(jnp.concatenate([p[i] for p in parts], axis=0)[order] for i in range(3))

    def select(self, sp, part, pairing):
        """The mode at the fixed position `pairing["freq_mode"]` (>= 0), else the one of the
        allowed whirl with the largest MAC against `pairing["reference"]`."""
        f, w, shp = sp  # (S, K), (S, K), (S, K, N)
        g = np.asarray(part.freq_group)
        fw = jnp.asarray(part.freq_whirl)[:, None]
        fixed = jnp.asarray(pairing["freq_mode"])[:, None]
        mac = _mac(jnp.asarray(pairing["reference"]), shp[g])  # (Mf, K)
        allowed = (fw == 0) | (w[g] == fw)
        k = jnp.arange(f.shape[1])[None, :]
        by_mac = jnp.where(allowed, mac, -1.0)
        by_position = jnp.where(k == fixed, 1.0, -1.0)
        idx = jnp.argmax(jnp.where(fixed >= 0, by_position, by_mac), axis=1)
        sel = jnp.take_along_axis(f[g], idx[:, None], axis=1)[:, 0]
        whirl = jnp.take_along_axis(w[g], idx[:, None], axis=1)[:, 0]
        return sel, idx.astype(jnp.int32), whirl.astype(jnp.int32)

    def pair(self, sp, ms, part):
        """A named `mode` by its position (two measurements cannot name one mode); the others
        one-to-one to the nearest frequency of their whirl, a degenerate pair counting once.

        Raises:
            PairingError: a `mode` beyond the computed ones or named twice, or no mode (or
                degenerate pair) left."""
        f, w, shp = sp
        count = part.count
        chosen = {}
        for gi in range(len(part.speeds)):
            rows = [j for j, g in enumerate(part.freq_group) if g == gi]
            cost = np.full((len(rows), count), np.inf)
            fixed = {}
            for a, j in enumerate(rows):
                m = ms[j]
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
                ok = (part.freq_whirl[j] == 0) | (w[gi] == part.freq_whirl[j])
                cost[a] = np.where(ok, np.abs(f[gi] - m.hz), np.inf)
            # a named mode is the user's choice (both modes of a pair may be named); it takes
            # its whole degenerate pair away from the automatic pairing
            groups = _degenerate_groups(f[gi])
            taken = np.isin(groups, [groups[c] for c in fixed.values()])
            cost[:, taken] = np.inf
            for j, c in zip(rows, greedy(cost, groups)):
                if j in fixed:
                    chosen[j] = fixed[j]
                    continue
                if c < 0:
                    m = ms[j]
                    raise PairingError(
                        f"measurement {m.name!r}: no predicted {m.whirl + ' ' if m.whirl else ''}mode at "
                        f"{m.rpm:g} rpm left to pair with (each mode, or degenerate pair, pairs with one "
                        f"measurement; name the mode to pair two with one pair)"
                    )
                chosen[j] = c
        pairing = {
            "reference": np.array([shp[part.freq_group[j], chosen[j]] for j in range(len(ms))]),
            "freq_mode": np.array([m.mode - 1 if m.mode is not None else -1 for m in ms], dtype=np.int32),
        }
        return pairing, [chosen[j] for j in range(len(ms))]

    def nearest(self, sp, part, ms, measured):
        """A named `mode` by its position, otherwise the nearest frequency of the named whirl
        (not one-to-one); NaN where there is none."""
        f, w, _ = sp
        g = np.asarray(part.freq_group)
        fixed = jnp.asarray(np.array([min(m.mode or 0, f.shape[1]) - 1 for m in ms], dtype=np.int32))
        fw = jnp.asarray(part.freq_whirl)[:, None]
        allowed = (fw == 0) | (w[g] == fw)
        dist = jnp.where(allowed, jnp.abs(f[g] - measured[:, None]), jnp.inf)
        idx = jnp.where(fixed >= 0, fixed, jnp.argmin(dist, axis=1))
        sel = jnp.take_along_axis(f[g], idx[:, None], axis=1)[:, 0]
        return jnp.where(jnp.any(allowed, axis=1) | (fixed >= 0), sel, jnp.nan)


KIND = NaturalFrequencyKind()
