"""Figures: Campbell diagrams, mode shapes, unbalance response and orbits (matplotlib).

The module leaves matplotlib's backend alone (inline in a notebook, a window on a desktop, Agg
on a headless machine); the `rotorjax` command line draws with Agg. Functions given a `path`
save the figure there and close it; without one they return it open.

Over 600 lines because it is a flat list of independent figure functions, one or two per
analysis, sharing only `_save` and the whirl colours: a reader finds one by its name, and a
split would sort them into groups no caller needs.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .analyses import (
    CAMPBELL_COLORS,
    WHIRL_LABELS,
    Campbell,
    CriticalSpeeds,
    Modes,
    Peaks,
    Sensitivity,
    UnbalanceResponse,
    log_decrement,
)
from .assembly import node_dofs
from .model import Rotor

#: colour of each whirl code (labels: `rotorjax.analyses.WHIRL_LABELS`)
WHIRL_COLOURS = {1: "tab:blue", -1: "tab:red", 0: "tab:gray"}


def _log_dec_branches(ax, rpm, f, ld):
    """Branches as line collections coloured by log decrement (centred on 0, unstable red)."""
    from matplotlib.collections import LineCollection
    from matplotlib.colors import TwoSlopeNorm

    finite = ld[np.isfinite(ld)]
    lo = min(float(finite.min()) if finite.size else -1.0, -1e-3)
    hi = max(float(finite.max()) if finite.size else 1.0, 1e-3)
    norm = TwoSlopeNorm(vcenter=0.0, vmin=lo, vmax=hi)
    for j in range(f.shape[1]):
        pts = np.stack([rpm, f[:, j]], axis=1)
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        lc = LineCollection(segs, cmap="RdYlBu", norm=norm, lw=2.2)
        lc.set_array(0.5 * (ld[:-1, j] + ld[1:, j]))
        ax.add_collection(lc)
    if f.shape[0] > 1:
        ax.figure.colorbar(lc, ax=ax, label="log decrement (< 0: unstable)")


def plot_campbell(
    campbell: Campbell,
    critical: CriticalSpeeds | None = None,
    path: str | None = None,
    *,
    title: str = "",
    ax: Axes | None = None,
    order: float = 1.0,
    color: str = "whirl",
) -> Figure:
    """Campbell diagram: branches coloured by whirl (or by log decrement), the `order`X line,
    critical speeds marked.

    Arguments:
        campbell: a `rotorjax.Campbell`.
        critical: optional `rotorjax.CriticalSpeeds` to mark.
        path: PNG file to write (optional).
        ax: matplotlib axes to draw into (optional).
        color: "whirl" (forward blue, backward red) or "log_dec": each branch coloured along
            its length by its log decrement (diverging map centred on 0; unstable, < 0, red).

    Returns:
        The matplotlib figure.
    """
    if color not in CAMPBELL_COLORS:
        raise ValueError(f"color: must be one of {', '.join(CAMPBELL_COLORS)}, got {color!r}")
    rpm = np.asarray(campbell.rpm)
    f = np.asarray(campbell.frequency_hz)
    bw = np.asarray(campbell.branch_whirl)
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 5.5), dpi=110)
    else:
        fig = ax.figure
    seen = set()
    if color == "log_dec":
        _log_dec_branches(ax, rpm, f, np.asarray(log_decrement(campbell.damping_ratio)))
    else:
        for j in range(f.shape[1]):
            w = int(bw[j])
            ax.plot(rpm, f[:, j], color=WHIRL_COLOURS[w], lw=1.6, label=None if w in seen else WHIRL_LABELS[w])
            seen.add(w)
    ax.plot(rpm, order * rpm / 60.0, "k--", lw=1, label=f"{order:g}X")
    if critical is not None:
        cr = np.asarray(critical.rpm)[np.asarray(critical.valid)]
        cw = np.asarray(critical.whirl)[np.asarray(critical.valid)]
        for r, w in zip(cr, cw):
            if rpm[0] <= r <= rpm[-1]:
                ax.plot([r], [order * r / 60.0], "o", mfc="none", mec=WHIRL_COLOURS[int(w)], ms=9, mew=1.8)
        if len(cr):
            ax.plot([], [], "o", mfc="none", mec="k", label="critical speeds")
    ax.set_xlabel("rotor speed [rpm]")
    ax.set_ylabel("natural frequency [Hz]")
    ax.set_xlim(rpm[0], rpm[-1])
    ax.set_ylim(0, max(1.0, 1.05 * float(np.nanmax(f))))
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    ax.set_title(title or f"Campbell diagram (solver: {campbell.solver})")
    if path:
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
    return fig


def _stations(rotor, n_nodes: int, max_stations: int = 13):
    """Node indices for orbit stations: evenly spread, plus every disk and bearing node."""
    even = np.linspace(0, n_nodes - 1, min(n_nodes, max_stations)).round().astype(int)
    extra = [d.node for d in rotor.disks] + [b.node for b in rotor.bearings]
    return np.unique(np.concatenate([even, np.asarray(extra, dtype=int)]))


def _orbit_shape(rotor, shape):
    """(ux, uy) of a complex mode shape, scaled so that the largest orbit's major semi-axis
    is 1 and rotated so that that node's x motion peaks at theta = 0."""
    ux, uy, _, _ = (np.asarray(a) for a in node_dofs(rotor, np.asarray(shape)))
    F = 0.5 * (ux + 1j * uy)
    B = 0.5 * np.conj(ux - 1j * uy)
    major = np.abs(F) + np.abs(B)
    k = int(np.argmax(major))
    scale = major[k] if major[k] > 0 else 1.0
    ref = ux[k] if abs(ux[k]) > 1e-12 * scale else uy[k]
    rot = np.conj(ref) / abs(ref) if abs(ref) > 0 else 1.0
    return ux * rot / scale, uy * rot / scale


def plot_mode_shapes(
    rotor: Rotor, modes: Modes, path: str | None = None, *, max_modes: int = 6, stations: int = 13, phases: int = 4
) -> Figure:
    """Mode shapes in the style of Fig. 9 of the ACWW 1000 paper: one row per mode, with a 3D orbit view
    and the x-z and y-z projections of the deflected shaft.

    The 3D view draws the undeflected axis, the deflected shaft line at theta = 0 and, at up
    to `stations` axial stations (and every disk and bearing node), the orbit traced over
    one whirl period theta = 0..2 pi of q(theta) = Re(shape e^{i theta}); a dot marks
    theta = 0 and a thick segment the first eighth of the period, so the sense of whirl
    (forward: with the spin, about +z) can be read. The projections show the shaft line at
    `phases` equally spaced instants of half a period (boldest at theta = 0) and the
    envelope (dashed).
    Shapes are scaled so that the largest orbit's major semi-axis is 1. Colours: forward
    blue, backward red, none (at rest or planar) grey.

    The paper: Zachwieja, "Numerical analysis of vertical rotor dynamics of ACWW 1000
    centrifuge", where the embedded `rotorjax.examples.acww1000` model comes from.

    Arguments:
        rotor: the model the modes belong to.
        modes: a `rotorjax.Modes` (e.g. `rotorjax.modes(rotor, 1800.0)`).
        path: PNG file to write (optional).
        max_modes: most modes drawn (the lowest).
        stations: number of evenly spaced orbit stations in the 3D view.
        phases: number of instants (over half a period) drawn in the projections.

    Returns:
        The matplotlib figure.
    """
    z = np.asarray(rotor.node_positions())
    freqs = np.asarray(modes.frequency_hz)
    whirls = np.asarray(modes.whirl)
    labels = modes.whirl_labels()
    n = min(max_modes, len(freqs))
    shapes = np.asarray(modes.shape)
    height = 2.9 * n + 0.8
    fig = plt.figure(figsize=(13, height), dpi=100)
    grid = fig.add_gridspec(n, 3, width_ratios=[1.25, 1, 1], hspace=0.42, wspace=0.22)
    st = _stations(rotor, len(z), stations)
    theta = np.linspace(0.0, 2 * np.pi, 97)
    inst = np.arange(phases) * np.pi / phases
    disk_nodes = [d.node for d in rotor.disks]
    bearing_nodes = [b.node for b in rotor.bearings]
    for i in range(n):
        X, Y = _orbit_shape(rotor, shapes[i])
        colour = WHIRL_COLOURS[int(whirls[i])]
        title = f"mode {i + 1}: {freqs[i]:.2f} Hz, {labels[i]}"

        ax = fig.add_subplot(grid[i, 0], projection="3d", computed_zorder=False)
        ax.plot(z, np.zeros_like(z), np.zeros_like(z), color="0.5", lw=0.8, ls="--")
        ax.plot(z, X.real, Y.real, color=colour, lw=2.0)
        for k in st:
            ox, oy = np.real(X[k] * np.exp(1j * theta)), np.real(Y[k] * np.exp(1j * theta))
            ax.plot(np.full_like(theta, z[k]), ox, oy, color=colour, lw=0.9, alpha=0.8)
            ax.plot(np.full(13, z[k]), ox[:13], oy[:13], color=colour, lw=2.6)
            ax.plot([z[k]], [ox[0]], [oy[0]], "o", color=colour, ms=3)
        k = int(np.argmax(np.abs(X) ** 2 + np.abs(Y) ** 2))  # arrow: direction of motion at theta = 0
        ax.quiver(
            z[k],
            X[k].real,
            Y[k].real,
            0.0,
            -X[k].imag,
            -Y[k].imag,
            length=0.6,
            color="k",
            lw=1.8,
            arrow_length_ratio=0.45,
        )
        for k in disk_nodes:
            ax.plot([z[k]], [X[k].real], [Y[k].real], "s", color="k", ms=8, mfc="0.75", zorder=10)
        for k in bearing_nodes:
            ax.plot([z[k]], [0.0], [-1.15], "^", color="k", ms=7)
        ax.set_xlabel("z [m]", labelpad=2)
        ax.set_ylabel("x", labelpad=-4)
        ax.set_zlabel("y", labelpad=-4)
        ax.set_xlim(z[0] - 0.03 * (z[-1] - z[0]), z[-1] + 0.03 * (z[-1] - z[0]))
        ax.set_ylim(-1.15, 1.15)
        ax.set_zlim(-1.15, 1.15)
        ax.set_proj_type("ortho")
        ax.set_box_aspect((2.2, 1, 1), zoom=1.25)
        ax.view_init(elev=22, azim=-38)
        ax.set_yticks([-1.0, 0.0, 1.0])
        ax.set_zticks([-1.0, 0.0, 1.0])
        ax.tick_params(labelsize=7, pad=0)
        ax.set_title(title, fontsize=10, color=colour)

        for j, (comp, name) in enumerate(((X, "x"), (Y, "y"))):
            a2 = fig.add_subplot(grid[i, 1 + j])
            for m, t in enumerate(inst):
                a2.plot(
                    z,
                    np.real(comp * np.exp(1j * t)),
                    color=colour,
                    lw=1.6 if m == 0 else 0.8,
                    alpha=1.0 if m == 0 else 0.2 + 0.5 * (phases - m) / phases,
                )
            env = np.abs(comp)
            a2.plot(z, env, "k--", lw=0.7)
            a2.plot(z, -env, "k--", lw=0.7)
            a2.axhline(0.0, color="0.5", lw=0.6)
            for k in disk_nodes:
                a2.axvline(z[k], color="0.6", lw=4, alpha=0.35)
            for k in bearing_nodes:
                a2.plot([z[k]], [0.0], "k^", ms=8)
            a2.set_ylim(-1.15, 1.15)
            a2.set_xlim(z[0], z[-1])
            a2.grid(alpha=0.3)
            a2.tick_params(labelsize=8)
            a2.set_title(f"{name}-z projection", fontsize=9)
            a2.set_ylabel(f"u{name} (scaled)", fontsize=8)
            if i == n - 1:
                a2.set_xlabel("axial position z [m]", fontsize=9)
    fig.suptitle(
        f"mode shapes at {float(modes.rpm):g} rpm (spin +z; forward whirl turns with the spin; dot: theta = 0)",
        fontsize=11,
        y=1 - 0.12 / height,
    )
    fig.subplots_adjust(left=0.0, right=0.985, top=1 - 0.6 / height, bottom=0.55 / height)
    if path:
        fig.savefig(path)
        plt.close(fig)
    return fig


def plot_response(
    response: UnbalanceResponse,
    at: float,
    path: str | None = None,
    *,
    critical: CriticalSpeeds | None = None,
    kind: str = "displacement",
    title: str = "",
    peaks: Peaks | None = None,
    margins: Any = None,
) -> Figure:
    """Run-up curve at the node at `at` (m): amplitudes and phases against speed.

    Top: zero-to-peak amplitude of x and y and the orbit's major semi-axis (um, mm/s or
    m/s^2 by `kind`), the peaks of the major semi-axis marked and labelled; critical speeds
    (a `rotorjax.CriticalSpeeds`, optional) as dotted lines coloured by whirl. Bottom: phase
    of x and y (degrees, unwrapped; x(t) = |X| cos(Omega t + phase)). A top axis gives the
    rotation frequency in Hz.

    Arguments:
        response: a `rotorjax.UnbalanceResponse`.
        at: probe position (m), on a node.
        path: PNG file to write (optional).
        critical: optional critical speeds to mark.
        kind: "displacement", "velocity" or "acceleration".
        peaks: a `rotorjax.Peaks` to mark (default: `response.peaks(at, kind=kind)`).
        margins: a `rotorjax.SeparationMargins` (displacement) to draw: the operating range
            shaded, each peak's half-power band and its required separation margin (hatched,
            from Nc towards the operating range), labelled with AF and actual / required SM.

    Returns:
        The matplotlib figure.
    """
    unit, scale = {"displacement": ("um", 1e6), "velocity": ("mm/s", 1e3), "acceleration": ("m/s^2", 1.0)}[kind]
    rpm = np.asarray(response.rpm)
    ax_ = np.asarray(response.amplitude(at, "x", kind=kind)) * scale
    ay_ = np.asarray(response.amplitude(at, "y", kind=kind)) * scale
    major = np.asarray(response.orbit(at, kind=kind).major) * scale

    def phase(direction, amp):  # undefined where the amplitude is zero (at rest)
        p = np.radians(np.asarray(response.phase_deg(at, direction, kind=kind)))
        ok = amp > 0
        out = np.full_like(p, np.nan)
        out[ok] = np.unwrap(p[ok])
        return out

    px, py = phase("x", ax_), phase("y", ay_)
    peaks = response.peaks(at, kind=kind) if peaks is None else peaks
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8.5, 6.8), dpi=110, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    a1.plot(rpm, major, color="k", lw=2.0, label="orbit major semi-axis")
    a1.plot(rpm, ax_, color="tab:blue", lw=1.2, label="|x|")
    a1.plot(rpm, ay_, color="tab:orange", lw=1.2, ls="--", label="|y|")
    for r, a in peaks.listed():
        a1.plot([r], [a * scale], "v", color="tab:green", ms=8)
        a1.annotate(
            f"{r:.0f} rpm\n({r / 60:.2f} Hz)",
            (r, a * scale),
            textcoords="offset points",
            xytext=(6, -4),
            fontsize=8,
            va="top",
        )
    if critical is not None:
        seen = set()
        for r, w in zip(np.asarray(critical.rpm), np.asarray(critical.whirl)):
            if np.isfinite(r) and rpm[0] <= r <= rpm[-1]:
                w = int(w)
                for a in (a1, a2):
                    a.axvline(r, color=WHIRL_COLOURS[w], ls=":", lw=1.2)
                if w not in seen:
                    a1.plot([], [], ":", color=WHIRL_COLOURS[w], label=f"{WHIRL_LABELS[w]} critical speed")
                    seen.add(w)
    if margins is not None:
        _draw_margins(a1, a2, margins, scale)
    a1.set_ylabel(f"{kind} amplitude [{unit}]")
    a1.set_ylim(bottom=0)
    a1.grid(alpha=0.3)
    a1.legend(loc="upper right", fontsize=8)
    top = a1.secondary_xaxis("top", functions=(lambda r: r / 60.0, lambda f: f * 60.0))
    top.set_xlabel("rotation frequency [Hz]")
    a2.plot(rpm, np.degrees(px), color="tab:blue", lw=1.2, label="x")
    a2.plot(rpm, np.degrees(py), color="tab:orange", lw=1.2, ls="--", label="y")
    a2.set_ylabel("phase [deg]")
    a2.set_xlabel("rotor speed [rpm]")
    a2.set_xlim(rpm[0], rpm[-1])
    a2.grid(alpha=0.3)
    a2.legend(loc="lower left", fontsize=8)
    a1.set_title(title or f"unbalance response at z = {float(at):g} m")
    fig.tight_layout()
    if path:
        fig.savefig(path)
        plt.close(fig)
    return fig


def _draw_margins(a1, a2, margins, scale):
    lo, hi = (float(v) for v in np.asarray(margins.operating_rpm))
    for a in (a1, a2):
        a.axvspan(lo, hi, color="tab:green", alpha=0.12, lw=0)
    a1.plot([], [], "s", color="tab:green", alpha=0.3, label="operating range")
    for p in margins.listed():
        nc, amp = p["rpm"], p["amplitude_m"] * scale
        a1.plot([p["n1_rpm"], p["n2_rpm"]], [amp / np.sqrt(2.0)] * 2, "|-", color="tab:purple", lw=1.2, ms=8)
        req = p["required_margin_pct"] / 100.0
        if req > 0:
            band = (nc, nc * (1 + req)) if p["position"] == "below" else (nc * (1 - req), nc)
            a1.axvspan(*band, ymax=0.9, facecolor="none", edgecolor="tab:purple", hatch="//", lw=0.0, alpha=0.5)
        verdict = "ok" if p["passes"] else "FAILS"
        sm = f"SM {p['actual_margin_pct']:.3g}% (req. {p['required_margin_pct']:.3g}%) {verdict}"
        a1.annotate(
            f"AF {p['amplification_factor']:.3g}\n{sm}",
            (nc, amp),
            textcoords="offset points",
            xytext=(6, 14),
            fontsize=7.5,
            color="tab:purple" if p["passes"] else "tab:red",
        )
    a1.plot([], [], "|-", color="tab:purple", label="half-power band (API 684)")
    a1.margins(y=0.3)  # room for the labels above the peaks


def plot_orbit(
    response: UnbalanceResponse,
    at: float,
    rpm: float | Sequence[float],
    path: str | None = None,
    *,
    kind: str = "displacement",
    title: str = "",
    ax: Axes | None = None,
) -> Figure:
    """Orbits of the node at `at` (m) at the grid speeds nearest to each of `rpm`.

    Each orbit is drawn over one revolution with a dot at t = 0 and an arrow in the sense
    of motion; the legend gives the grid speed actually drawn, the whirl and the semi-axes.

    Returns:
        The matplotlib figure.
    """
    unit, scale = {"displacement": ("um", 1e6), "velocity": ("mm/s", 1e3), "acceleration": ("m/s^2", 1.0)}[kind]
    grid = np.asarray(response.rpm)
    picks = [int(np.argmin(np.abs(grid - r))) for r in np.atleast_1d(rpm)]
    x, y = (np.asarray(a) * scale for a in response.orbit_points(at, 145, kind=kind))
    orb = response.orbit(at, kind=kind)
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.2, 6.2), dpi=110)
    else:
        fig = ax.figure
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for n, k in enumerate(picks):
        c = colours[n % len(colours)]
        w = WHIRL_LABELS[int(np.asarray(orb.whirl)[k])]
        label = f"{grid[k]:.0f} rpm: {w}, {float(orb.major[k]) * scale:.3g} x {float(orb.minor[k]) * scale:.3g} {unit}"
        ax.plot(x[k], y[k], color=c, lw=1.5, label=label)
        ax.plot([x[k, 0]], [y[k, 0]], "o", color=c, ms=5)
        ax.annotate(
            "", xy=(x[k, 12], y[k, 12]), xytext=(x[k, 8], y[k, 8]), arrowprops=dict(arrowstyle="-|>", color=c, lw=1.5)
        )
    ax.axhline(0, color="0.6", lw=0.6)
    ax.axvline(0, color="0.6", lw=0.6)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"x [{unit}]")
    ax.set_ylabel(f"y [{unit}]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or f"orbits at z = {float(at):g} m (spin counter-clockwise)")
    if path:
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
    return fig


def plot_tornado(sensitivity: Sensitivity, path: str | None = None, *, top: int = 8, title: str = "") -> Figure:
    """Tornado plot per mode: the `top` largest normalised sensitivities d ln f / d ln p."""
    f = np.asarray(sensitivity.frequency_hz)
    n = len(f)
    cols = min(3, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 0.34 * top * rows + 1.4 * rows), dpi=110, squeeze=False)
    names = {code: label[0].upper() if code else "" for code, label in WHIRL_LABELS.items()}
    for i in range(rows * cols):
        ax = axes[i // cols, i % cols]
        if i >= n:
            ax.axis("off")
            continue
        ranked = [r for r in sensitivity.ranked(i, top=top) if r[1] is not None]
        labels = [r[0] for r in ranked][::-1]
        vals = [r[1] for r in ranked][::-1]
        ax.barh(labels, vals, color=["tab:blue" if v >= 0 else "tab:red" for v in vals])
        ax.axvline(0, color="k", lw=0.8)
        ax.set_title(f"mode {i + 1}: {f[i]:.3f} Hz {names[int(sensitivity.whirl[i])]}", fontsize=9)
        ax.tick_params(axis="y", labelsize=7)
        ax.set_xlabel("d ln f / d ln p", fontsize=8)
        ax.grid(alpha=0.3, axis="x")
    fig.suptitle(title or f"sensitivities at {float(sensitivity.rpm):g} rpm")
    fig.tight_layout()
    if path:
        fig.savefig(path)
        plt.close(fig)
    return fig


def plot_montecarlo(
    frequency_hz: Any, critical_rpm: Any, max_rpm: float, path: str | None = None, *, title: str = ""
) -> Figure:
    """Histograms of Monte Carlo frequencies (per mode) and critical speeds below `max_rpm`."""
    f = np.asarray(frequency_hz)
    c = np.asarray(critical_rpm)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    for i in range(f.shape[1]):
        a1.hist(f[:, i], bins=60, alpha=0.6, label=f"mode {i + 1}")
    a1.set_xlabel("natural frequency [Hz]")
    a1.set_ylabel("samples")
    a1.legend(fontsize=7)
    for k in range(c.shape[1]):
        v = c[:, k][c[:, k] <= max_rpm]
        if v.size:
            a2.hist(v, bins=60, alpha=0.6, label=f"critical {k + 1}")
    a2.set_xlabel("critical speed [rpm]")
    a2.legend(fontsize=7)
    for a in (a1, a2):
        a.grid(alpha=0.3)
    fig.suptitle(title or "Monte Carlo")
    fig.tight_layout()
    if path:
        fig.savefig(path)
        plt.close(fig)
    return fig


def _save(fig, path):
    if path:
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
    return fig


def plot_frf(frf: Any, path: str | None = None, *, title: str = "") -> Figure:
    """Bode plot of receptances: magnitude (m/N, log scale) and phase (degrees) against
    excitation frequency, one line per output / input pair.

    Arguments:
        frf: a `rotorjax.FRF`.
        path: PNG file to write (optional).

    Returns:
        The matplotlib figure.
    """
    hz = np.asarray(frf.hz)
    mag, ph = np.asarray(frf.magnitude), np.asarray(frf.phase_deg)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8.5, 6.8), dpi=110, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    ins, outs = np.asarray(frf.input_at), np.asarray(frf.output_at)
    for i, (zi, di) in enumerate(zip(ins, frf.input_direction)):
        for o, (zo, do) in enumerate(zip(outs, frf.output_direction)):
            label = f"out {do} @ {zo:g} m / in {di} @ {zi:g} m"
            a1.semilogy(hz, mag[:, o, i], lw=1.4, label=label)
            a2.plot(hz, ph[:, o, i], lw=1.1)
    a1.set_ylabel("receptance |H| [m/N]")
    a1.grid(alpha=0.3, which="both")
    a1.legend(fontsize=8)
    a2.set_ylabel("phase [deg]")
    a2.set_yticks([-180, -90, 0, 90, 180])
    a2.set_xlabel("excitation frequency [Hz]")
    a2.set_xlim(hz[0], hz[-1])
    a2.grid(alpha=0.3)
    a1.set_title(title or f"frequency response at {float(frf.rpm):g} rpm")
    return _save(fig, path)


def bearing_stiffness_curves(rotor: Rotor, max_rpm: float, points: int = 241) -> list:
    """Each bearing's kxx and kyy against speed, for a UCS map: [(bearing, coefficient, rpm
    (P,), k N/m (P,)), ...] over 0 to `max_rpm` (a constant coefficient gives a constant k)."""
    rpm = np.linspace(0.0, float(max_rpm), points)
    out = []
    for name, b in zip(rotor.bearing_names(), rotor.bearings):
        for c in ("kxx", "kyy"):
            out.append((name, c, rpm, np.asarray(b.coefficient(c, rpm), dtype=float)))
    return out


def ucs_intersections(ucs: Any, curves: Sequence) -> list:
    """Where bearing stiffness curves k(rpm) cross the UCS branches, i.e. speeds where
    60 f_j(k(rpm)) = rpm (branch frequencies interpolated in log-log, linear between curve
    samples): [dict(bearing, coefficient, stiffness, branch, rpm, frequency_hz), ...]; only
    stiffnesses inside the map's range."""
    k = np.asarray(ucs.stiffness)
    f = np.asarray(ucs.frequency_hz)
    out = []
    if len(k) < 2:
        return out
    for name, coef, rpm, kc in curves:
        inside = (kc >= k[0]) & (kc <= k[-1])
        for j in range(f.shape[1]):
            fr = 60.0 * np.exp(np.interp(np.log(np.clip(kc, k[0], k[-1])), np.log(k), np.log(f[:, j])))
            g = fr - rpm
            for a in np.nonzero((np.sign(g[:-1]) != np.sign(g[1:])) & inside[:-1] & inside[1:])[0]:
                t = g[a] / (g[a] - g[a + 1])
                r = rpm[a] + t * (rpm[a + 1] - rpm[a])
                kk = kc[a] + t * (kc[a + 1] - kc[a])
                out.append(
                    dict(
                        bearing=name, coefficient=coef, stiffness=float(kk), branch=j, rpm=float(r), frequency_hz=r / 60
                    )
                )
    return out


def plot_ucs(ucs: Any, path: str | None = None, *, curves: Sequence = (), title: str = "") -> Figure:
    """Undamped critical speed map: natural frequencies (as rpm, log) against the isotropic
    bearing stiffness (log), one line per branch; the bearings' kxx(rpm) and kyy(rpm) drawn
    over it (stiffness against speed: a vertical line for a constant coefficient) and their
    crossings with the branches marked (API 684 style).

    Arguments:
        ucs: a `rotorjax.UCS`.
        path: PNG file to write (optional).
        curves: bearing stiffness curves, see `bearing_stiffness_curves`.

    Returns:
        The matplotlib figure.
    """
    k = np.asarray(ucs.stiffness)
    f = np.asarray(ucs.frequency_hz)
    fig, ax = plt.subplots(figsize=(8, 5.8), dpi=110)
    for j in range(f.shape[1]):
        ax.loglog(k, 60.0 * f[:, j], color="tab:blue", lw=1.6, label="UCS branches" if j == 0 else None)
    names = list(dict.fromkeys(c[0] for c in curves))
    for name, coef, rpm, kc in curves:
        col = f"C{(names.index(name) + 1) % 10}"
        ls = "-" if coef == "kxx" else "--"
        ok = rpm > 0
        ax.plot(kc[ok], rpm[ok], color=col, ls=ls, lw=1.1, label=f"{name} {coef}")
    for c in ucs_intersections(ucs, curves):
        col = f"C{(names.index(c['bearing']) + 1) % 10}"
        ax.plot([c["stiffness"]], [c["rpm"]], "o", mfc="none", mec=col, ms=8, mew=1.6)
    ax.set_xlabel("bearing stiffness [N/m]")
    ax.set_ylabel("undamped critical speed [rpm]")
    ax.set_xlim(k[0], k[-1])
    ax.set_ylim(0.8 * 60.0 * float(f.min()), 1.2 * 60.0 * float(f.max()))
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(title or "undamped critical speed map")
    return _save(fig, path)


def plot_stability(onset: Any, path: str | None = None, *, title: str = "") -> Figure:
    """Log decrements of the lowest modes against speed (dots, coloured by frequency order),
    the zero line and the onset speed of instability.

    Arguments:
        onset: a `rotorjax.Onset`.
        path: PNG file to write (optional).

    Returns:
        The matplotlib figure.
    """
    rpm = np.asarray(onset.grid_rpm)
    ld = np.asarray(onset.grid_log_dec)
    fig, ax = plt.subplots(figsize=(8, 5), dpi=110)
    for j in range(ld.shape[1]):
        ax.plot(rpm, ld[:, j], ".-", ms=3, lw=0.8, label=f"mode {j + 1} (by frequency)")
    ax.axhline(0.0, color="k", lw=1)
    if bool(onset.found):
        r = float(onset.rpm)
        ax.axvline(r, color="tab:red", ls="--", lw=1.2, label=f"onset {r:.1f} rpm ({float(onset.frequency_hz):.2f} Hz)")
    ax.set_xlabel("rotor speed [rpm]")
    ax.set_ylabel("log decrement")
    ax.set_xlim(rpm[0], rpm[-1])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or "stability: log decrement against speed")
    return _save(fig, path)


__all__ = [
    "WHIRL_COLOURS",
    "bearing_stiffness_curves",
    "plot_campbell",
    "plot_frf",
    "plot_mode_shapes",
    "plot_montecarlo",
    "plot_orbit",
    "plot_response",
    "plot_stability",
    "plot_tornado",
    "plot_ucs",
    "ucs_intersections",
]
