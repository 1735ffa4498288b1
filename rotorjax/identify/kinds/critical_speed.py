"""kind = "critical_speed": a critical speed as rotation frequency (Hz = rpm / 60) of an
excitation order.

Predicted by `rotorjax.critical_speeds` at every distinct order of the list, all orders in one
vmapped call. Pairing: the nearest valid (finite) critical speed of the named whirl (any whirl
if none is named) at the starting model, one-to-one within an order; the fit then keeps its
rank among the critical speeds of that whirl (a static index into the ascending, `inf`-padded
array).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from ...analyses import WHIRL_LABELS, critical_speeds
from ...reduction import FrozenBasis
from .._tables import num, string
from ._base import WHIRLS, Measurement, PairingError, SpectralKind, greedy


@dataclasses.dataclass(frozen=True)
class CriticalSpeed(Measurement):
    """A measured critical speed.

    Fields:
        hz: the rotation frequency (Hz = rpm / 60) at which `order` x rotation meets a
            natural frequency; sigma_hz: its standard deviation (Hz), > 0.
        name: label for reports.
        order: excitation order (1 = 1X unbalance).
        whirl: "forward", "backward" or None (any).
    """

    hz: float
    sigma_hz: float
    name: str = ""
    order: float = 1.0
    whirl: str | None = None

    kind = "critical_speed"

    def describe(self) -> str:
        return KIND.describe(self)


def critical_speed(
    hz: float, sigma_hz: float, *, order: float = 1.0, whirl: str | None = None, name: str = ""
) -> CriticalSpeed:
    """A measured critical speed as rotation frequency (Hz = rpm / 60), with std `sigma_hz` (Hz)."""
    return CriticalSpeed(float(hz), float(sigma_hz), name, order=float(order), whirl=whirl)


@dataclasses.dataclass(frozen=True)
class Criticals:
    """What the critical speeds of a list compute (static).

    Fields:
        orders: distinct excitation orders, ascending.
        crit_group: per measurement, its index into `orders`.
        crit_whirl: per measurement, +1 / -1, or 0 for any.
    """

    orders: tuple
    crit_group: tuple
    crit_whirl: tuple


class CriticalSpeedKind(SpectralKind):
    name = "critical_speed"
    unit = "Hz"
    keys = ("hz", "sigma_hz", "order", "whirl")
    key = "crit"

    def from_table(self, table, where, ctx):
        hz = num(table, "hz", where, required=True, positive=True)
        sigma = num(table, "sigma_hz", where, required=True, positive=True)
        whirl = string(table, "whirl", where, choices=tuple(WHIRLS))
        order = num(table, "order", where, default=1.0, positive=True)
        return [CriticalSpeed(hz, sigma, table["name"], order=order, whirl=whirl)]

    def describe(self, m):
        w = f", {m.whirl}" if m.whirl else ""
        return f"{m.order:g}X critical speed{w}"

    def describe_pairing(self, m, position, whirl_code=None):
        w = f" ({WHIRL_LABELS[int(whirl_code)]})" if whirl_code is not None else ""
        return f"critical speed {position + 1}{w}, {m.order:g}X"

    def campbell_point(self, m):
        return 60.0 * m.hz, m.order * m.hz

    def part(self, ms, n_dof):
        orders = tuple(sorted({float(m.order) for m in ms}))
        return Criticals(
            orders=orders,
            crit_group=tuple(orders.index(float(m.order)) for m in ms),
            crit_whirl=tuple(WHIRLS.get(m.whirl, 0) for m in ms),
        )

    def compute(self, rotor, part, unbalance, reduction):
        """(critical speeds in Hz of rotation (O, C), whirl (O, C)) at the orders. A frozen
        basis is not used: critical speeds rebuild a basis of its size."""
        reduction = reduction.size if isinstance(reduction, FrozenBasis) else reduction
        c = jax.vmap(lambda n: critical_speeds(rotor, order=n, reduction=reduction))(
            jnp.asarray(part.orders, dtype=float)
        )
        return c.rpm / 60.0, c.whirl

    def select(self, sp, part, pairing):
        """The critical speed of rank `pairing["crit_rank"]` among those of the whirl; its
        position among all the finite ones of its order."""
        c, cw = sp  # (O, C)
        g = np.asarray(part.crit_group)
        want = jnp.asarray(part.crit_whirl)[:, None]
        allowed = (want == 0) | (cw[g] == want)
        vals = jnp.sort(jnp.where(allowed, c[g], jnp.inf), axis=1)
        rank = jnp.asarray(pairing["crit_rank"])
        sel = jnp.take_along_axis(vals, rank[:, None], axis=1)[:, 0]
        position = jnp.sum(jnp.isfinite(c[g]) & (c[g] < sel[:, None]), axis=1)
        at = jnp.argmin(jnp.where(allowed & jnp.isfinite(c[g]), jnp.abs(c[g] - sel[:, None]), jnp.inf), axis=1)
        whirl = jnp.take_along_axis(cw[g], at[:, None], axis=1)[:, 0]
        return sel, position.astype(jnp.int32), whirl.astype(jnp.int32)

    def pair(self, sp, ms, part):
        """One-to-one within an order, nearest first.

        Raises:
            PairingError: no critical speed of the named whirl left."""
        c, cw = sp
        ranks, start = {}, {}
        for gi in range(len(part.orders)):
            rows = [j for j, g in enumerate(part.crit_group) if g == gi]
            cost = np.full((len(rows), c.shape[1]), np.inf)
            for a, j in enumerate(rows):
                ok = np.isfinite(c[gi]) & ((part.crit_whirl[j] == 0) | (cw[gi] == part.crit_whirl[j]))
                cost[a] = np.where(ok, np.abs(c[gi] - ms[j].hz), np.inf)
            for j, col in zip(rows, greedy(cost)):
                m = ms[j]
                if col < 0:
                    raise PairingError(
                        f"measurement {m.name!r}: the starting model has no {m.whirl + ' ' if m.whirl else ''}"
                        f"{m.order:g}X critical speed left to pair with"
                    )
                same = np.isfinite(c[gi]) & ((part.crit_whirl[j] == 0) | (cw[gi] == part.crit_whirl[j]))
                ranks[j] = int(np.sum(same & (c[gi] < c[gi, col])))
                start[j] = int(np.sum(np.isfinite(c[gi]) & (c[gi] < c[gi, col])))
        n = len(ms)
        return {"crit_rank": np.array([ranks[j] for j in range(n)], dtype=np.int32)}, [start[j] for j in range(n)]

    def nearest(self, sp, part, ms, measured):
        """The nearest finite critical speed of the named whirl (not one-to-one); NaN where
        there is none."""
        c, cw = sp
        g = np.asarray(part.crit_group)
        want = jnp.asarray(part.crit_whirl)[:, None]
        allowed = jnp.isfinite(c[g]) & ((want == 0) | (cw[g] == want))
        dist = jnp.where(allowed, jnp.abs(c[g] - measured[:, None]), jnp.inf)
        sel = jnp.take_along_axis(c[g], jnp.argmin(dist, axis=1)[:, None], axis=1)[:, 0]
        return jnp.where(jnp.any(allowed, axis=1), sel, jnp.nan)


KIND = CriticalSpeedKind()
