"""Figures of the studies: the paper's Figures 2-4 for Cases 1-3, and the stress study's
minimum envelope margin against severity.

Builds matplotlib figures only (Agg backend); ``heli_cli.sinks.figures`` writes them.
"""

from __future__ import annotations

import numpy as np

from heli_cli.plots import style
from heli_cli.plots.figures import ROWS, figure2

#: Case -> (file stem, title) of the paper's figure for it (Section 4).
CASE_FIGURES = {
    "1": ("figure2", "Figure 2 layout: Case 1, full controller"),
    "2": ("figure3", "Figure 3 layout: Case 2, without the output constraint"),
    "3": ("figure4", "Figure 4 layout: Case 3, without saturation handling (u = u0)"),
}
#: The rows of Figure 4: Case 3 runs without saturation, so u = u0 and row (c) is the input.
CASE3_ROWS = (("x1", "tracking"), ("z1", "tracking error"), ("u", "control input"))


def case_figure(case: str, traj, limits, width: str = "double"):
    """The paper's figure for ``case``: Figures 2 and 3 have rows x1, z1, u0, u (panels (a)-(d) pitch, (e)-(h) yaw);
    Figure 4 (Case 3, no saturation, so u = u0) has rows x1, z1, u ((a)-(c) pitch, (d)-(f) yaw)."""
    stem, title = CASE_FIGURES[case]
    return figure2([(f"Case {case}", traj)], limits=limits, title=title, width=width,
                   rows=CASE3_ROWS if case == "3" else ROWS,
                   limits_label="limits of Cases 1-2 (not applied)" if case == "3" else "saturation limits")


def margin_figure(points, severity_label: str, frontiers=None, width: str = "double"):
    """Minimum envelope margin [rad] against severity, one line per variant.

    ``points``: DataFrame with columns ``variant``, ``severity``, ``margin``, ``failed``, ``status``.
    A run that ended with ``barrier_crossed`` stops at its crossing (margin ~ 0) and is
    drawn with an x; a failed run that went on (no barrier) with a filled marker below 0.
    ``frontiers``: optional DataFrame from ``heli_cli.studies.stress.frontier`` (thin vertical
    lines at each variant's first failing severity). In the paper style (``heli_cli.plots.style``).
    """
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    fig_width = style.width_inches(width)
    with style.paper_style():
        fig, ax = plt.subplots(figsize=(fig_width, 0.5 * fig_width + 0.3), layout="constrained")
        handles = []
        for k, (variant, group) in enumerate(points.groupby("variant", sort=False)):
            group = group.sort_values("severity")
            line = style.run_style(k)
            handles += ax.plot(group["severity"], group["margin"], marker="o", ms=3, label=str(variant), **line)
            crossed = group[group["status"] == "barrier_crossed"]
            if len(crossed):
                ax.plot(crossed["severity"], crossed["margin"], "x", color=line["color"], ms=7, mew=1.5)
            if frontiers is not None:
                row = frontiers[frontiers["variant"] == variant]
                if len(row) and np.isfinite(row["first_failure"].iloc[0]):
                    ax.axvline(row["first_failure"].iloc[0], color=line["color"], ls=":", lw=0.8)
        ax.axhline(0.0, **style.LIMIT)
        handles.append(Line2D([], [], label="envelope bound (margin 0)", **style.LIMIT))
        if (points["status"] == "barrier_crossed").any():
            handles.append(Line2D([], [], ls="none", marker="x", color="0.2", ms=7, mew=1.5,
                                  label="barrier crossed (run stopped)"))
        if frontiers is not None:
            handles.append(Line2D([], [], color="0.2", ls=":", lw=0.8, label="first failing severity"))
        ax.set_xlabel(severity_label)
        # a variant that left keeps running and falls far below 0: symlog keeps the margins near 0 readable
        ax.set_yscale("symlog", linthresh=0.01)
        ax.set_ylabel("min. envelope margin [rad]\n(linear within $\\pm$0.01)")
        fig.legend(handles=handles, loc="outside upper center", ncols=2 if width == "single" else 3,
                   title="Envelope stress: min over t and axes of (x1 - lower, upper - x1)")
    return fig
