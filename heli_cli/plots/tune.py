"""Figure of the tuning study: every trial in the (tracking RMSE, control energy) plane and its Pareto front.

In the paper style of ``heli_cli.plots.style`` (single column 3.5 in, fonts >= 8 pt).
Builds matplotlib figures only (Agg backend); ``heli_cli.sinks.figures`` writes them.
"""

from __future__ import annotations

from heli_cli.plots import style


def pareto_front_figure(trials, front, chosen, grid=None, grid_chosen=None, labels=("objective 1", "objective 2"),
                        width: str = "single"):
    """The feasible trials (grey dots), the front (a step line through its points), the chosen point (a star),
    and the rig_gains grid's points (open squares) with its chosen one (a filled square), when given.

    ``trials``, ``front``, ``grid``: arrays (n, 2) of feasible points [objective 1, objective 2];
    ``chosen``, ``grid_chosen``: one point each (or None); ``labels``: the axes' labels with units.
    """
    import matplotlib.pyplot as plt
    import numpy as np

    fig_width = style.width_inches(width)
    with style.paper_style():
        fig, ax = plt.subplots(figsize=(fig_width, 0.8 * fig_width), layout="constrained")
        trials = np.asarray(trials, float).reshape(-1, 2)
        ax.plot(trials[:, 0], trials[:, 1], ls="none", marker="o", ms=2.5, color="0.65", label="trial (feasible)")
        front = np.asarray(front, float).reshape(-1, 2)
        order = np.argsort(front[:, 0])
        ax.step(front[order, 0], front[order, 1], where="post", color=style.RUN_COLOURS[0], lw=1.0,
                marker="o", ms=3.5, label="Pareto front")
        if grid is not None and len(grid):
            grid = np.asarray(grid, float).reshape(-1, 2)
            ax.plot(grid[:, 0], grid[:, 1], ls="none", marker="s", ms=4, mfc="none", color=style.RUN_COLOURS[1],
                    label="rig_gains grid")
        if grid_chosen is not None:
            ax.plot(*grid_chosen, ls="none", marker="s", ms=5, color=style.RUN_COLOURS[1], label="grid's choice")
        if chosen is not None:
            ax.plot(*chosen, ls="none", marker="*", ms=10, color=style.RUN_COLOURS[2], zorder=5, label="chosen (knee)")
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        fig.legend(loc="outside upper center", ncol=2)
    return fig
