"""Figure 2 layout for one run or several overlaid: (a) x1 with reference and envelope,
(b) z1 with -ka and kb, (c) controller output u0, (d) applied input u; pitch left, yaw right.

Builds matplotlib figures only (Agg backend, no display); ``heli_cli.sinks.figures``
writes them.
"""

from __future__ import annotations

import math

import numpy as np

AXES = (("pitch", "θ = x_{11}"), ("yaw", "ψ = x_{12}"))
CHANNELS = ("V_p = u_1", "V_y = u_2")
ROWS = ("(a) tracking", "(b) tracking error", "(c) controller output", "(d) applied input")
BOUND = dict(color="tab:red", lw=0.9)
REFERENCE = dict(color="tab:orange", lw=1.2, ls="--", zorder=3)


def figure2(runs: list[tuple[str, object]], limits=None, title: str | None = None):
    """A 4 x 2 figure; ``runs`` = [(label, Trajectory), ...], envelope and reference of the first run.

    ``limits`` = (low, high) [V] draws the saturation limits in (c) and (d).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(4, 2, figsize=(11, 11), sharex=True, constrained_layout=True)
    _, first = runs[0]
    t0 = first.t
    single = len(runs) == 1
    for i, (axis, symbol) in enumerate(AXES):
        ax[0, i].plot(t0, first["xd"][:, i], label="reference $x_d$", **REFERENCE)
        ax[0, i].plot(t0, first["lower"][:, i], label="bounds", **BOUND)
        ax[0, i].plot(t0, first["upper"][:, i], **BOUND)
        ax[1, i].plot(t0, -first["ka"][:, i], label="$-k_a$, $k_b$", **BOUND)
        ax[1, i].plot(t0, first["kb"][:, i], **BOUND)
        for k, (label, traj) in enumerate(runs):
            style = dict(color="tab:blue" if single else f"C{(k + 0) % 10}", lw=1.4, label=label if not single else None)
            ax[0, i].plot(traj.t, traj["x1"][:, i], **(style | ({"label": f"${symbol}$"} if single else {})))
            ax[1, i].plot(traj.t, traj["z1"][:, i], **(style | ({"label": f"$z_{{1{i + 1}}}$"} if single else {})))
            ax[2, i].plot(traj.t, traj["u0"][:, i], **(style | ({"label": "$u_0$"} if single else {})))
            ax[3, i].plot(traj.t, traj["u"][:, i], **(style | ({"label": "$u$"} if single else {})))
        ax[0, i].set_title(f"{ROWS[0]}: {axis}")
        ax[0, i].set_ylabel(f"${symbol}$ [rad]")
        ax[1, i].set_title(f"{ROWS[1]}: {axis}")
        ax[1, i].set_ylabel(f"$z_{{1{i + 1}}}$ [rad]")
        for row in (2, 3):
            ax[row, i].set_title(f"{ROWS[row]}: ${CHANNELS[i]}$")
            ax[row, i].set_ylabel("[V]")
            if limits is not None:
                ax[row, i].axhline(limits[0][i], **BOUND, label="limits")
                ax[row, i].axhline(limits[1][i], **BOUND)
        _zoom_error_panel(ax[1, i], runs, i)
        ax[3, i].set_xlabel("t [s]")
    for a in ax.flat:
        a.grid(True, lw=0.3)
        a.legend(fontsize=7, loc="upper right")
    if title:
        fig.suptitle(title)
    return fig


def _zoom_error_panel(ax, runs, i) -> None:
    """The bounds (up to kb ~ 3 rad) would flatten z1: show z1 with some room for the nearer bound."""
    z = np.concatenate([traj["z1"][:, i] for _, traj in runs])
    span = float(np.nanmax(np.abs(z))) if z.size else 1.0
    if math.isfinite(span) and span > 0:
        ax.set_ylim(-1.5 * span, 1.5 * span)


def panel_titles(fig) -> list[str]:
    return [a.get_title() for a in fig.axes]
