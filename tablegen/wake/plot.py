"""Wake geometry plots: from above and from the side with the tip-path plane (like seed Fig. 2.21, 4.57).

matplotlib (extra ``plot``) is imported inside the functions (:func:`tablegen.plotting.pyplot`), never at module import.
"""

from __future__ import annotations

import math

import numpy as np


# 85 lines, 16 of them its docstring (each argument with its units): one figure, panel after panel.
def plot_wake(condition, path, options=None, report=None, title=None):
    """Draw the quasi-steady tip-vortex wake of a table point and save it to ``path`` (PNG).

    Left: top view of the TPP (x aft to the right, y starboard up; the rotor turns counter-clockwise,
    advancing side up), filaments coloured by height above the TPP, BVI crossings on the outer half span
    marked. Right: side view (x aft, z up) with the TPP and the free-stream direction.

    Parameters
    ----------
    condition : tablegen.rotor.tpp.TPPCondition
    path : str or Path
        Output file.
    options : tablegen.wake.loads.WakeOptions, optional
    report : tablegen.wake.interactions.WakeReport, optional
        Crossings to mark (computed if omitted).
    title : str, optional
    """
    from tablegen.plotting import pyplot

    plt = pyplot()
    from matplotlib.collections import LineCollection

    from tablegen.wake.interactions import wake_report
    from tablegen.wake.loads import WakeOptions, wake_filaments

    options = WakeOptions() if options is None else options
    report = wake_report(condition, options) if report is None else report
    r = condition.rotor.radius
    chord = condition.rotor.chord
    nodes, _, _ = wake_filaments(condition, np.array([0.0]), options)
    nodes = nodes[0] / r  # (n_blades, n_nodes, 3), blade 0 at psi = 0
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(11, 9.5), gridspec_kw={"height_ratios": [1.3, 1.0]})
    zc = nodes[..., 2] * r / chord  # height above the TPP in chords
    norm = plt.Normalize(-3.0, 3.0)
    for k in range(nodes.shape[0]):
        pts = nodes[k]
        segs = np.stack([pts[:-1, :2], pts[1:, :2]], axis=1)
        lc = LineCollection(segs, cmap="coolwarm", norm=norm, linewidths=1.3)
        lc.set_array(0.5 * (zc[k, :-1] + zc[k, 1:]))
        ax1.add_collection(lc)
        ax2.plot(pts[:, 0], pts[:, 2] * r / chord, lw=1.1, label=f"tip vortex of blade {k}")
    t = np.linspace(0, 2 * math.pi, 361)
    ax1.plot(np.cos(t), np.sin(t), "k-", lw=1.0)
    ax1.plot(0.5 * np.cos(t), 0.5 * np.sin(t), "k:", lw=0.8)
    nb = nodes.shape[0]
    for k in range(nb):
        a = 2 * math.pi * k / nb
        ax1.plot([0, math.cos(a)], [0, math.sin(a)], "k-", lw=3)
    c = report.crossings
    if c.psi.size:
        close = np.abs(c.miss) < 1.0 * chord
        ax1.scatter(c.x[~close] * np.cos(c.psi[~close]), c.x[~close] * np.sin(c.psi[~close]), s=2, c="0.6",
                    label="blade/vortex crossings (|h| >= 1 c)")
        ax1.scatter(c.x[close] * np.cos(c.psi[close]), c.x[close] * np.sin(c.psi[close]), s=5, c="k",
                    label="crossings with |h| < 1 c")
    cb = fig.colorbar(ax1.collections[0], ax=ax1, shrink=0.9, pad=0.01)
    cb.set_label("height above TPP z/c [chords] (clipped at +-3)")
    ax1.set_xlim(-1.3, max(1.3, float(nodes[..., 0].max()) + 0.1))
    ax1.set_ylim(-1.3, 1.3)
    ax1.set_aspect("equal", adjustable="box")
    ax1.set_ylabel("y/R (starboard, advancing side) [-]")
    ax1.set_title("Top view of the TPP (flight direction to the left; dotted: r = R/2)", fontsize=10)
    ax1.legend(loc="lower left", fontsize=7)
    ax2.axhline(0.0, color="k", lw=2)
    ax2.plot([-1, 1], [0, 0], "k-", lw=4, label="tip-path plane")
    a = float(condition.alpha_tpp)
    ax2.text(0.99, 0.97, f"free stream from ahead, {math.degrees(a):+.2f} deg from below the TPP",
             transform=ax2.transAxes, ha="right", va="top", fontsize=8)
    ax2.set_xlabel("x/R (aft) [-]   <- flight direction")
    ax2.set_ylabel("height above TPP z/c [chords]")
    ax2.set_xlim(ax1.get_xlim())
    ax2.set_title("Side view (vertical scale in chords)", fontsize=10)
    ax2.legend(loc="lower left", fontsize=7)
    ax2.grid(alpha=0.3)
    miss = report.miss_distance
    head = title or (
        f"mu = {float(condition.mu):.3f}, alpha_TPP = {math.degrees(float(condition.alpha_tpp)):.2f} deg, "
        f"C_T = {float(condition.ct):.5f}, lambda_TPP = {float(condition.lambda_tpp):.4f}\n"
        f"closest miss distance over the outer half span {miss / chord:+.2f} chords; {options.turns:g} wake turns"
    )
    fig.suptitle(head, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# 92 lines, 18 of them its docstring (each argument with its units): one figure, panel after panel.
def plot_maneuver_wake(result, path, aircraft, title=None, max_panels=6):
    """Wake side views at several instants and the miss-distance history of a manoeuvre (seed Fig. 5.16, 4.56).

    Top: side views (x aft, z up) in TPP axes at the snapshots of ``result`` (every 5 revolutions by default,
    like seed Fig. 5.16), time-integrated wake (seed eq. 3.44) solid, quasi-steady wake of the instantaneous
    state (eqs. 3.52-3.54) dashed; the vertical scale is in chords so that the miss distance is visible.
    Bottom: closest miss distance over the outer half span and mean advancing-side vortex height above the
    TPP per report interval, both wake models, with alpha_TPP.

    Parameters
    ----------
    result : tablegen.wake.maneuver.ManeuverWake
    path : str or Path
        Output PNG.
    aircraft : tablegen.aircraft.Aircraft
    title : str, optional
    max_panels : int
        At most this many snapshots are drawn (evenly picked, first and last kept).
    """
    from tablegen.plotting import pyplot

    plt = pyplot()

    r, chord = aircraft.rotor.radius, aircraft.rotor.chord
    snaps = result.snapshots
    if len(snaps) > max_panels:
        pick = np.unique(np.round(np.linspace(0, len(snaps) - 1, max_panels)).astype(int))
        snaps = [snaps[i] for i in pick]
    n = len(snaps)
    fig = plt.figure(figsize=(max(11.0, 2.6 * n), 9.5))
    gs = fig.add_gridspec(3, n, height_ratios=[1.25, 1.0, 1.0])
    zlim = 0.0
    axes = []
    for i, s in enumerate(snaps):
        ax = fig.add_subplot(gs[0, i], sharey=axes[0] if axes else None)
        axes.append(ax)
        for k in range(s.nodes.shape[0]):
            ax.plot(s.nodes_qs[k, :, 0] / r, s.nodes_qs[k, :, 2] / chord, "--", color="0.55", lw=0.9,
                    label="quasi-steady" if k == 0 else None)
            ax.plot(s.nodes[k, :, 0] / r, s.nodes[k, :, 2] / chord, "-", color=f"C{k}", lw=1.1,
                    label=f"time-integrated, blade {k}")
        ax.plot([-1, 1], [0, 0], "k-", lw=3.5)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xlim(-1.2, 3.0)
        near = np.abs(s.nodes[..., 0]) <= 3.0 * r
        zlim = max(zlim, float(np.abs(s.nodes[..., 2][near]).max()) / chord, float(
            np.abs(s.nodes_qs[..., 2][np.abs(s.nodes_qs[..., 0]) <= 3.0 * r]).max()) / chord)
        ax.set_title(f"rev {s.revolution:.1f}, t = {s.t:.2f} s\n\u03b1_TPP {math.degrees(s.alpha_tpp):+.1f}\u00b0, "
                     f"TPP pitch {math.degrees(s.tpp_pitch):+.1f}\u00b0", fontsize=8)
        ax.set_xlabel("x/R (aft) [-]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        if i == 0:
            ax.set_ylabel("height above TPP z/c [chords]", fontsize=8)
            ax.legend(loc="lower left", fontsize=6)
        else:
            plt.setp(ax.get_yticklabels(), visible=False)
    zl = min(max(zlim * 1.05, 2.0), 12.0)
    axes[0].set_ylim(-zl, zl)
    t = result.t_mid
    ax = fig.add_subplot(gs[1, :])
    ax.plot(t, result.miss("ti") / chord, "-o", ms=2.5, label="time-integrated wake (eq. 3.44)")
    ax.plot(t, result.miss("qs") / chord, "--s", ms=2.5, color="0.45", label="quasi-steady wake (eqs. 3.52-3.54)")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_ylabel("closest miss distance\n(outer half span) [chords]", fontsize=8)
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    ax.tick_params(labelsize=7)
    ax2 = fig.add_subplot(gs[2, :], sharex=ax)
    ax2.plot(t, result.mean_adv("ti", "tpp") / chord, "-o", ms=2.5, label="time-integrated")
    ax2.plot(t, result.mean_adv("qs", "tpp") / chord, "--s", ms=2.5, color="0.45", label="quasi-steady")
    ax2.axhline(0.0, color="k", lw=0.6)
    ax2.set_ylabel("advancing-side mean vortex\nheight above TPP [chords]", fontsize=8)
    ax2.set_xlabel("time [s]   (report interval "
                   f"{result.interval_revs:g} rev; vertical lines: snapshots)", fontsize=8)
    ax2.grid(alpha=0.3)
    ax2.tick_params(labelsize=7)
    tw = ax2.twinx()
    tw.plot(t, np.degrees(result.alpha_tpp), ":", color="C3", label="alpha_TPP")
    tw.set_ylabel("alpha_TPP [deg]", color="C3", fontsize=8)
    tw.tick_params(labelsize=7, colors="C3")
    h1, l1 = ax2.get_legend_handles_labels()
    h2, l2 = tw.get_legend_handles_labels()
    ax2.legend(h1 + h2, l1 + l2, fontsize=7, loc="best")
    for s in snaps:
        for a in (ax, ax2):
            a.axvline(s.t, color="0.8", lw=0.8, zorder=0)
    fig.suptitle(title or "tip-vortex wake through the manoeuvre", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
