"""The spectral family: natural frequencies, critical speeds, run-up peaks (and their
amplitudes), one number each, from the modes, critical speeds and run-up curves of the model.

Each kind is a `SpectralKind` (`_base`) in its own module; `KINDS` lists them. A list of
measurements is laid out once (`layout`: per computation, the positions of its measurements
and the kind's static part); `spectra` runs every computation once for all its measurements
(batched, `jax.vmap`); `predict` selects each measurement's value from them with the pairing
arrays, which `pair` decides once, on the starting model, and which are then kept fixed so
that the residuals are smooth functions of the parameters (each kind's module says how it
pairs).

Adding a spectral kind: its module (a dataclass deriving from `Measurement`, its
`SpectralKind` and a constructor) and one line in `KINDS`; export the constructor from
`rotorjax.identify`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ...model import Rotor
from . import critical_speed, natural_frequency, response_peak
from ._base import Measurement, PairingError, SpectralKind

#: the spectral kinds; the first of a key runs its computation for every kind that shares it
KINDS = (natural_frequency.KIND, critical_speed.KIND, response_peak.KIND, response_peak.AMPLITUDE_KIND)
_BY_NAME = {k.name: k for k in KINDS}
_RUNS = {}
for _k in KINDS:
    _RUNS.setdefault(_k.key, _k)


def spectral_kind(m) -> SpectralKind | None:
    """The `SpectralKind` of a measurement (None for another family's)."""
    return _BY_NAME.get(m.kind)


@dataclasses.dataclass(frozen=True)
class Layout:
    """The static structure of a list of spectral measurements (hashable; fixes what is
    compiled).

    Fields:
        size: number of measurements.
        parts: ((key, index, part), ...) per computation, in the order of `KINDS`: index: the
            positions (in the measurement list) of its measurements; part: its kind's static
            description (`SpectralKind.part`: `natural_frequency.Modes`,
            `critical_speed.Criticals`, `response_peak.Peaks`).

    A part's fields read as the layout's own where that computation is present
    (`lay.speeds`, `lay.count`, `lay.orders`, `lay.peak_specs`, ...).
    """

    size: int
    parts: tuple = ()

    def part(self, key: str):
        """The part of computation `key` ("freq", "crit", "peak", ...), or None."""
        return next((p for k, _, p in self.parts if k == key), None)

    def index(self, key: str) -> tuple:
        """The positions of the measurements of computation `key` (empty when none)."""
        return next((i for k, i, _ in self.parts if k == key), ())

    @property
    def pairs(self) -> bool:
        """Whether any of its measurements is paired on the starting model (`pair` needs the
        spectra); False for response peaks alone."""
        return any(_RUNS[k].pairs for k, _, _ in self.parts)

    def __getattr__(self, name):
        if name.startswith("_"):  # copy, pickle and dataclasses look for dunder names
            raise AttributeError(name)
        for _, _, p in self.__dict__.get("parts", ()):
            if hasattr(p, name):
                return getattr(p, name)
        raise AttributeError(f"{type(self).__name__} has no attribute {name!r} (nor has any of its parts)")


def layout(measurements: Sequence[Measurement], n_dof: int) -> Layout:
    """The `Layout` of `measurements` for a model with `n_dof` degrees of freedom."""
    ms = tuple(measurements)
    parts = []
    for key, kind in _RUNS.items():
        index = tuple(i for i, m in enumerate(ms) if m.kind in _BY_NAME and _BY_NAME[m.kind].key == key)
        if index:
            parts.append((key, index, kind.part([ms[i] for i in index], n_dof)))
    return Layout(size=len(ms), parts=tuple(parts))


def spectra(rotor: Rotor, lay: Layout, unbalance: Any = None, reduction: Any = "full") -> dict:
    """Every computation of the layout, once for all its measurements: "freq" the modes at
    the distinct speeds (frequency Hz, whirl, shape), "crit" the critical speeds (Hz of
    rotation, whirl) at the distinct orders, each in one batched call (`jax.vmap`); "peak" the
    response peaks (Hz of rotation, amplitude, position in the window, whirl), `peak_speeds`
    of the distinct peaks (one locating basis for all, one vmapped evaluation per curve). A
    peak driven by the study's unbalances uses `unbalance` = (kg_m (U,), phase_deg (U,)) when
    given (traced welcome). `reduction`: "full", a basis size for the modes and critical
    speeds (the basis is built from the model at hand, so it follows the fit's iterate), or a
    `rotorjax.reduction.FrozenBasis` the modes are projected on (critical speeds then rebuild
    a basis of its `size`)."""
    return {key: _RUNS[key].compute(rotor, part, unbalance, reduction) for key, _, part in lay.parts}


def predict(
    rotor: Rotor,
    lay: Layout,
    pairing: dict,
    unbalance: Any = None,
    reduction: Any = "full",
    *,
    with_whirl: bool = False,
) -> tuple:
    """Predicted values (Hz; a response amplitude in its unit) of the paired modes, and their
    0-based positions.

    Arguments:
        rotor: the model (traced values welcome).
        lay: the measurements' `Layout` (static).
        pairing: arrays from `pair` (traced welcome): "reference" (Mf, N) mode shapes,
            "freq_mode" (Mf,) fixed 0-based positions or -1 (track by MAC), "crit_rank"
            (Mc,) rank among the critical speeds of the measurement's whirl; {} for response
            peaks alone.
        unbalance: (kg_m, phase_deg) of the study's unbalances, for the response peaks they
            drive (None: the values in the measurements).

    Positions: in the ascending list of modes at the measurement's speed (natural
    frequencies), of the finite critical speeds of that order (critical speeds) or of the
    peaks of the run-up curve in the search window (response peaks; hz is NaN when the
    window has none).
    No Python loop over speeds or modes; jit, vmap and jacfwd work.

    Returns:
        (hz, position), arrays of shape (number of measurements,); with `with_whirl` also the
        whirl code (+1 forward, -1 backward, 0 none) of each paired mode, critical speed or
        peak: (hz, position, whirl).
    """
    sp = spectra(rotor, lay, unbalance, reduction)
    hz = jnp.zeros(lay.size)
    pos = jnp.zeros(lay.size, jnp.int32)
    whirl = jnp.zeros(lay.size, jnp.int32)
    for key, index, part in lay.parts:
        v, p, w = _RUNS[key].select(sp[key], part, pairing)
        ii = np.asarray(index)
        hz = hz.at[ii].set(v)
        pos = pos.at[ii].set(p)
        whirl = whirl.at[ii].set(w)
    return (hz, pos, whirl) if with_whirl else (hz, pos)


def nearest(sp: dict, lay: Layout, measurements: Sequence[Measurement], measured: Any) -> jax.Array:
    """Predicted values with every measurement paired on the model of `sp` itself (no pairing
    data): a named `mode` by its position, otherwise the nearest natural frequency or critical
    speed (of the named whirl; not one-to-one, NaN where there is none); response peaks as
    always. `measured`: the measured values (len(measurements),)."""
    ms = tuple(measurements)
    measured = jnp.asarray(measured)
    hz = jnp.zeros(lay.size)
    for key, index, part in lay.parts:
        ii = np.asarray(index)
        hz = hz.at[ii].set(_RUNS[key].nearest(sp[key], part, [ms[i] for i in index], measured[ii]))
    return hz


def pair(sp: dict, measurements: Sequence[Measurement], lay: Layout) -> tuple:
    """Pair every measurement with a predicted mode, given the starting model's spectra.

    Arguments:
        sp: `spectra(starting_rotor, lay)` (concrete; compute it with the rotor the fit
            traces, so that the solver path is the same).
        measurements: the measurements.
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
    start = [0] * len(ms)
    pairing = {}
    for key, index, part in lay.parts:
        entries, positions = _RUNS[key].pair(sp[key], [ms[i] for i in index], part)
        pairing.update(entries)
        for i, s in zip(index, positions):
            start[i] = int(s)
    return pairing, tuple(start)


def check_measurements(measurements: Sequence[Any], rotor: Rotor) -> None:
    """Model-dependent checks (a probe or unbalance off the shaft or between nodes).

    Raises:
        AnalysisError: one line naming the measurement, the field and the value.
    """
    positions = np.asarray(rotor.node_positions())
    for m in measurements:
        kind = spectral_kind(m)
        if kind is not None:
            kind.check(m, positions)


__all__ = [
    "KINDS",
    "Layout",
    "Measurement",
    "PairingError",
    "SpectralKind",
    "check_measurements",
    "layout",
    "nearest",
    "pair",
    "predict",
    "spectra",
    "spectral_kind",
]
