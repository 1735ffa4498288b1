"""What every measurement kind provides (see `rotorjax.identify.kinds`), and what the kinds of
the spectral family share (`SpectralKind`, `Measurement`; the family itself:
`rotorjax.identify.kinds.spectral`)."""

from __future__ import annotations

import operator

import numpy as np

from ..._errors import RotorjaxError
from ...analyses import WHIRL_LABELS

#: keys every [[measurement]] table may have
COMMON_KEYS = ("name", "kind", "note")
#: the whirl a measurement may name, and its code (the labels: `WHIRL_LABELS`)
WHIRLS = {label: code for code, label in WHIRL_LABELS.items() if code}


class Kind:
    """One measurement kind: how it is read, described and predicted.

    Attributes:
        name: the `kind = "..."` of the config.
        unit: unit of the measured value as printed ("Hz", "m", ...).
        keys: the TOML keys it reads besides `COMMON_KEYS`.
        family: "spectral" (one number from modes, critical speeds or a run-up peak: a
            `SpectralKind`, batched with the others of its family by
            `rotorjax.identify.kinds.spectral`), "response" (curves and transfer functions
            from forced responses: `rotorjax.identify.kinds._response`) or "direct" (it
            predicts its own rows: `m.predict_rows(rotor)`).
        needs_damping: its prediction is infinite on a model without damping (a run-up peak);
            the response family always is.

    Methods:
        from_table(table, where, ctx): the measurements of one [[measurement]] table (a list;
            one-line `ConfigError`s naming the field and value).
        describe(m): a short description for reports.
        describe_pairing(m, position, whirl): what it was compared with at the fit.
        campbell_point(m): (rpm, Hz) where the Campbell figure marks it, or None.
    """

    name = ""
    unit = ""
    keys: tuple = ()
    family = "spectral"
    needs_damping = False

    def from_table(self, table, where, ctx) -> list:  # pragma: no cover - interface
        raise NotImplementedError

    def describe(self, m) -> str:  # pragma: no cover - interface
        raise NotImplementedError

    def describe_pairing(self, m, position: int, whirl_code=None) -> str:
        return self.describe(m)

    def campbell_point(self, m):
        return None


class PairingError(RotorjaxError):
    """A measurement has no predicted mode or critical speed to pair with."""


class Measurement:
    """A measurement of the spectral family: one number, `value` with standard deviation
    `sigma`, in `unit` (Hz for a frequency or a speed, rpm / 60). Each spectral kind's
    dataclass derives from it (`NaturalFrequency`, `CriticalSpeed`, `ResponsePeak`,
    `ResponseAmplitude` in `rotorjax.identify.kinds`); make them with `natural_frequency`,
    `critical_speed`, `response_peak` and `peak_amplitude`.

    `hz` and `sigma_hz` are the measured number and its standard deviation under their
    historical names (a response amplitude has them too, holding its own unit)."""

    kind = ""
    unit = "Hz"
    size = 1

    value = property(operator.attrgetter("hz"))
    sigma = property(operator.attrgetter("sigma_hz"))

    def describe(self) -> str:  # pragma: no cover - interface
        raise NotImplementedError


class SpectralKind(Kind):
    """A kind of the spectral family: one number per measurement, from one batched computation
    on the model shared by all measurements of that computation (`rotorjax.identify.spectra`).

    Attributes:
        key: the computation: its entry in the `spectra` dict and its part of a `Layout`.
            Kinds that share a key share its computation (a response amplitude reads its
            peak's); the first kind of `spectral.KINDS` with the key runs it, for all of them.
        pairs: its measurements are paired once, on the starting model (`pair`), and the
            pairing is kept fixed during a fit; False: `select` finds each one's match at every
            evaluation (`pair` only checks that the starting model has one).

    Methods (`ms`: the measurements of one list that have this key, in their order):
        part(ms, n_dof): the static description of what is computed (hashable: it fixes what
            is compiled); its fields also read as the `Layout`'s own.
        compute(rotor, part, unbalance, reduction): the model's arrays (traced welcome);
            `unbalance`: (kg_m (U,), phase_deg (U,)) of the study's unbalances or None;
            `reduction`: "full", a basis size or a `rotorjax.reduction.FrozenBasis`.
        select(sp, part, pairing): (value, position, whirl code) per measurement, each of
            shape (len(ms),), from `compute`'s arrays `sp` and the pairing arrays (traced
            welcome; no Python loop over the measurements).
        pair(sp, ms, part): (the kind's entries of the pairing dict, numpy arrays; the 0-based
            positions at the starting model, a list) on concrete arrays; `PairingError`.
        nearest(sp, part, ms, measured): values paired on the model itself (no pairing data;
            `measured` (len(ms),)): what the global screen evaluates.
        check(m, positions): model-dependent checks of one measurement (`AnalysisError`).
        missing(m): the `PairingError` of a measurement whose value is not finite (a kind
            that does not pair).
    """

    key = ""
    pairs = True

    def part(self, ms, n_dof: int):  # pragma: no cover - interface
        raise NotImplementedError

    def compute(self, rotor, part, unbalance, reduction):  # pragma: no cover - interface
        raise NotImplementedError

    def select(self, sp, part, pairing):  # pragma: no cover - interface
        raise NotImplementedError

    def pair(self, sp, ms, part):  # pragma: no cover - interface
        raise NotImplementedError

    def nearest(self, sp, part, ms, measured):
        return self.select(sp, part, None)[0]

    def check(self, m, positions) -> None:
        return None

    def missing(self, m) -> PairingError:
        return PairingError(f"measurement {m.name!r}: the model has nothing to pair with")


def greedy(cost, groups=None) -> list:
    """One-to-one assignment rows -> columns by increasing cost (inf = not allowed; -1 where a
    row gets none).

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
