"""Figures of the studies: the paper's Figures 2-4 for Cases 1-3, and the stress study's
minimum envelope margin against severity.

Builds matplotlib figures only (Agg backend); ``heli_cli.sinks.figures`` writes them.
"""

from __future__ import annotations

import numpy as np

from heli_cli.plots.figures import figure2

#: Case -> (file stem, title) of the paper's figure for it (Section 4).
CASE_FIGURES = {
    "1": ("figure2", "Figure 2 layout: Case 1, full controller"),
    "2": ("figure3", "Figure 3 layout: Case 2, without the output constraint"),
    "3": ("figure4", "Figure 4 layout: Case 3, without saturation handling (u = u0; lines at the Case 1-2 limits)"),
}
_ROW_C = 2  # (c) controller output u0


def case_figure(case: str, traj, limits):
    """The paper's figure for ``case``: Figures 2 and 3 have panels (a) x1, (b) z1, (c) u0, (d) u;
    Figure 4 (Case 3, no saturation, so u = u0) has (a) x1, (b) z1, (c) u."""
    stem, title = CASE_FIGURES[case]
    fig = figure2([(f"Case {case}", traj)], limits=limits, title=title)
    if case == "3":
        _drop_controller_output_row(fig)
    return fig


def _drop_controller_output_row(fig) -> None:
    """Remove row (c) of a Figure 2 layout and close the gap: the paper's Figure 4 has three rows."""
    axes = np.array(fig.axes).reshape(4, 2)
    for a in axes[_ROW_C]:
        fig.delaxes(a)
    grid = fig.add_gridspec(3, 2)
    for k, row in enumerate(r for r in range(4) if r != _ROW_C):
        for i in (0, 1):
            axes[row, i].set_subplotspec(grid[k, i])
    for a in axes[3]:
        a.set_title(a.get_title().replace("(d) applied input", "(c) control input"))
        a.tick_params(labelbottom=True)
    fig.set_size_inches(11, 8.5)


def margin_figure(points, severity_label: str, frontiers=None):
    """Minimum envelope margin [rad] against severity, one line per variant.

    ``points``: DataFrame with columns ``variant``, ``severity``, ``margin``, ``failed``, ``status``.
    A run that ended with ``barrier_crossed`` stops at its crossing (margin ~ 0) and is
    drawn with an x; a failed run that went on (no barrier) with a filled marker below 0.
    ``frontiers``: optional DataFrame from ``heli_cli.studies.stress.frontier`` (dashed lines).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5), constrained_layout=True)
    for k, (variant, group) in enumerate(points.groupby("variant", sort=False)):
        group = group.sort_values("severity")
        colour = f"C{k % 10}"
        ax.plot(group["severity"], group["margin"], "-o", color=colour, ms=4, lw=1.2, label=str(variant))
        crossed = group[group["status"] == "barrier_crossed"]
        if len(crossed):
            ax.plot(crossed["severity"], crossed["margin"], "x", color=colour, ms=9, mew=2,
                    label=f"{variant}: barrier crossed (run stopped)")
        if frontiers is not None:
            row = frontiers[frontiers["variant"] == variant]
            if len(row) and np.isfinite(row["first_failure"].iloc[0]):
                ax.axvline(row["first_failure"].iloc[0], color=colour, ls="--", lw=0.8)
    ax.axhline(0.0, color="tab:red", lw=0.9, label="envelope bound")
    ax.set_xlabel(severity_label)
    # a variant that left keeps running and falls far below 0: symlog keeps the margins near 0 readable
    ax.set_yscale("symlog", linthresh=0.01)
    ax.set_ylabel("minimum envelope margin [rad] (linear within +-0.01)")
    ax.set_title("Envelope stress: min over t and axes of (x1 - lower, upper - x1)")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    return fig
