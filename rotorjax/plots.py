"""Figures: Campbell diagrams and mode shapes (matplotlib, non-interactive backend)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .assembly import node_dofs  # noqa: E402

WHIRL_COLOURS = {1: "tab:blue", -1: "tab:red", 0: "tab:gray"}
WHIRL_LABELS = {1: "forward", -1: "backward", 0: "planar"}


def plot_campbell(campbell, critical=None, path=None, *, title="", ax=None, order=1.0):
    """Campbell diagram: branches coloured by whirl, the `order`X line, critical speeds marked.

    Arguments:
        campbell: a `rotorjax.Campbell`.
        critical: optional `rotorjax.CriticalSpeeds` to mark.
        path: PNG file to write (optional).
        ax: matplotlib axes to draw into (optional).

    Returns:
        The matplotlib figure.
    """
    rpm = np.asarray(campbell.rpm)
    f = np.asarray(campbell.frequency_hz)
    bw = np.asarray(campbell.branch_whirl)
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 5.5), dpi=110)
    else:
        fig = ax.figure
    seen = set()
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


def plot_mode_shapes(rotor, modes, path=None, *, max_modes=6):
    """Deflected shapes along the shaft: x and y projections of each mode (paper's Fig. 9 style).

    Each mode's complex shape is drawn at the phase of its largest displacement; the
    amplitude envelope |u| is dashed. Titles give frequency and whirl.
    """
    z = np.asarray(rotor.node_positions())
    n = min(max_modes, len(np.asarray(modes.frequency_hz)))
    fig, axes = plt.subplots(n, 1, figsize=(8, 1.9 * n + 0.6), dpi=110, sharex=True, squeeze=False)
    shapes = np.asarray(modes.shape)
    for i in range(n):
        ux, uy, _, _ = (np.asarray(a) for a in node_dofs(rotor, shapes[i]))
        ax = axes[i, 0]
        ax.plot(z, ux.real, "tab:blue", label="x")
        ax.plot(z, uy.real, "tab:orange", label="y")
        env = np.sqrt(np.abs(ux) ** 2 + np.abs(uy) ** 2)
        ax.plot(z, env, "k--", lw=0.8, label="|orbit|")
        ax.plot(z, -env, "k--", lw=0.8)
        for d in rotor.disks:
            ax.axvline(z[d.node], color="0.6", lw=3, alpha=0.4)
        for b in rotor.bearings:
            ax.plot([z[b.node]], [0], "k^", ms=8)
        w = modes.whirl_labels()[i]
        ax.set_title(f"mode {i + 1}: {float(modes.frequency_hz[i]):.3f} Hz, {w}", fontsize=9)
        ax.set_ylabel("deflection")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper left", fontsize=8)
    axes[-1, 0].set_xlabel("axial position z [m]")
    fig.suptitle(f"mode shapes at {float(modes.rpm):g} rpm")
    fig.tight_layout()
    if path:
        fig.savefig(path)
        plt.close(fig)
    return fig
