"""Figures: the roll-pitch-yaw plots of the paper's Figs. 7-9."""

from pathlib import Path

import numpy as np


def NewFigure(**kwargs):
    """A matplotlib Figure without pyplot: it renders headless and leaves
    the user's backend (e.g. a notebook's inline one) alone."""
    from matplotlib.figure import Figure
    return Figure(**kwargs)


def PlotRpy(t, rpy, path, title: str = "", pushes=(), commands=(),
            x=None, terrain_height=None):
    """Roll, pitch and yaw (degrees) against time, like Figs. 7-9.

    Args:
        t: Times (n,).
        rpy: Roll, pitch, yaw in radians, (3, n).
        pushes: (start, end) intervals to shade.
        commands: (time, label) run-time changes to mark.
        x, terrain_height: Optional forward position and the terrain height
            under the body, (n,) each, drawn in a fourth panel.

    Returns:
        The matplotlib Figure (display it in a notebook).
    """
    panels = 4 if x is not None else 3
    fig = NewFigure(figsize=(9, 1.9 * panels + 0.6))
    axes = fig.subplots(panels, 1, sharex=True)
    names = ("roll", "pitch", "yaw")
    for ax, name, series in zip(axes, names, np.degrees(rpy)):
        ax.plot(t, series, lw=1.0)
        ax.set_ylabel(f"{name} (deg)")
        ax.grid(alpha=0.3)
    for ax in axes:
        for start, end in pushes:
            ax.axvspan(start, end, color="tab:red", alpha=0.25, lw=0)
        for time, _ in commands:
            ax.axvline(time, color="0.4", ls="--", lw=0.8)
    if commands:
        for time, label in commands:
            axes[0].annotate(label, (time, 1.0), xycoords=("data",
                                                          "axes fraction"),
                             fontsize=7, va="bottom", ha="left")
    if x is not None:
        ax = axes[3]
        ax.plot(t, x, lw=1.0, label="x (m)")
        if terrain_height is not None:
            ax.plot(t, terrain_height, lw=1.0, label="terrain z under "
                                                      "body (m)")
        ax.legend(fontsize=7, loc="upper left")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
    return fig


def PlotPerturbation(runs, metrics, path, config=None):
    """A figure like Fig. 3: each case's outputs against the unperturbed run.

    Returns the matplotlib Figure (and saves it to ``path`` if given).
    """
    import matplotlib

    from cpg_drake.cpg.gaits import LEGS, NUM_LEGS
    from cpg_drake.cpg.perturbation import PerturbationConfig

    config = config or PerturbationConfig()
    t, ref, _, _ = runs["unperturbed"]
    rows = len(metrics["cases"])
    fig = NewFigure(figsize=(10, 2.1 * rows))
    axes = fig.subplots(rows, 1, sharex=True)
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, case_metrics in zip(axes, metrics["cases"]):
        case = case_metrics["name"]
        tc, y, _, u = runs[case]
        for i in range(NUM_LEGS):
            ax.plot(t, ref[i], "--", color=colors[i], lw=0.8, alpha=0.7)
            ax.plot(tc, y[i], color=colors[i], lw=1.2,
                    label=f"θ{i + 1} ({LEGS[i]})")
        active = np.any(u != 0, axis=0)
        if np.any(active):
            ax.axvspan(tc[active][0], tc[active][-1] + config.sample_dt,
                       color="0.85", zorder=0)
        ax.set_ylabel("knee (rad)")
        ax.set_title(f"{case}: recovered {case_metrics['recovery_time_s']:.2f}"
                     f" s after the input "
                     f"({case_metrics['recovery_periods']:.2f} T)",
                     fontsize=9, loc="left")
    axes[0].legend(ncol=4, fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("CPG outputs under neuron perturbations (solid) vs. "
                 "unperturbed (dashed); grey: input active", fontsize=10)
    fig.tight_layout()
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
    return fig
