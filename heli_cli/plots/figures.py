"""Figure 2 layout for one run or several overlaid: x1 with reference and envelope, z1 with -ka
and kb, controller output u0, applied input u; pitch left, yaw right. Every panel has its own
letter, down the pitch column first: (a)-(d) pitch, (e)-(h) yaw.

In the paper style of ``heli_cli.plots.style``: built at print size (``width`` =
``single`` 3.5 in or ``double`` 7 in), fonts >= 8 pt, the envelope and the barrier
bounds -ka < z1 < kb (eq. 20) shaded, one legend for the figure above the panels, up to
``LEGEND_RUNS`` runs in distinct colours and line styles; more runs are coloured by their
swept value (or their order) with a colour bar instead of a legend entry each. The time
axis is broken at t = 1 s: the first second, where the transient and the saturation
happen, takes the left 40 % of every panel (runs longer than ``BREAK_FROM``), and the
break carries the usual diagonal marks on both spines.

Builds matplotlib figures only (Agg backend, no display); ``heli_cli.sinks.figures``
writes them.
"""

from __future__ import annotations

import re

import numpy as np

from heli_cli.plots import style

AXES = (("pitch", r"\theta = x_{11}"), ("yaw", r"\psi = x_{12}"))
CHANNELS = ("V_p", "V_y")
#: (signal, row name) of the Figure 2 rows; the letters (a), (b), ... follow the order.
ROWS = (("x1", "tracking"), ("z1", "tracking error"), ("u0", "controller output"), ("u", "applied input"))
#: Time shown zoomed at the left of every panel [s], and the share of the width it takes.
ZOOM_END = 1.0
ZOOM_SHARE = 0.4
#: Runs longer than this [s] get the broken time axis; shorter ones a linear one.
BREAK_FROM = 5.0
#: The most runs the legend names one by one; more are coloured by a colour bar (``style.RUN_CMAP``).
LEGEND_RUNS = 8
#: The ``gid`` of the diagonal marks at the time axis' break.
BREAK_MARK = "time-axis-break"
#: Panel height [in] per preset, and the height of the title and legend above the panels.
ROW_HEIGHT = {"single": 1.3, "double": 1.55}
HEADER = 0.45


def ylabel(signal: str, i: int) -> str:
    """Quantity and unit of a panel's y axis; ``i`` = 0 pitch, 1 yaw."""
    return {"x1": f"${AXES[i][1]}$ [rad]", "z1": f"$z_{{1{i + 1}}}$ [rad]",
            "u0": f"$u_{{0,{i + 1}}}$ [V]", "u": f"$u_{i + 1} = {CHANNELS[i]}$ [V]"}[signal]


def figure2(runs: list[tuple[str, object]], limits=None, title: str | None = None, width: str = "double",
            rows=ROWS, limits_label: str = "saturation limits", swept: tuple[str, list[float]] | None = None):
    """A len(rows) x 2 figure; ``runs`` = [(legend label, Trajectory), ...], envelope and reference of the first run.

    ``limits`` = (low, high) [V] draws the saturation limits (``limits_label``) in the input rows; ``title``
    is one line above the legend (what the runs share); ``width`` a preset of ``style.WIDTHS``.
    ``swept`` = (key, one value per run): with more than ``LEGEND_RUNS`` runs, the runs are coloured by that
    value on a colour bar (without it, by their order).
    """
    import matplotlib.pyplot as plt

    fig_width = style.width_inches(width)
    many = len(runs) > LEGEND_RUNS
    colours = _value_colours(runs, swept) if many else None
    handles = _legend_handles([] if many else runs,
                              limits_label if limits is not None and any(s in ("u0", "u") for s, _ in rows) else None)
    ncols = _columns(handles, fig_width)
    title = style.wrap(title, fig_width) if title else None
    # the legend and its title grow the figure, not shrink the panels (0.16 in a line at 8 pt)
    header = 0.2 + 0.16 * (-(-len(handles) // ncols) + (title.count("\n") + 1 if title else 0))
    with style.paper_style():
        fig, ax = plt.subplots(len(rows), 2, figsize=(fig_width, header + ROW_HEIGHT[width] * len(rows)),
                               sharex=True, squeeze=False, layout="constrained")
        _, first = runs[0]
        t_end = max((float(traj.t[-1]) for _, traj in runs if len(traj.t)), default=1.0)
        broken = t_end > BREAK_FROM
        for i, (axis, _) in enumerate(AXES):
            for r, (signal, name) in enumerate(rows):
                a = ax[r, i]
                _bounds(a, signal, first, i)
                for k, (label, traj) in enumerate(runs):
                    line = style.run_style(k) if colours is None else dict(color=colours.colour(k), ls="-", lw=0.8)
                    a.plot(traj.t, traj[signal][:, i], label=label, zorder=3, **line)
                if signal == "x1":
                    a.plot(first.t, first["xd"][:, i], label="reference $x_d$", **style.REFERENCE)
                if signal == "z1":
                    _bounds_limits(a, runs, first, i)
                if signal in ("u0", "u") and limits is not None:
                    a.axhline(limits[0][i], **style.LIMIT)
                    a.axhline(limits[1][i], **style.LIMIT)
                # a single column has room for the axis only: the y label names the quantity
                a.set_title(f"({_letter(i * len(rows) + r)}) " + (f"{name}: {axis}" if width == "double" else axis),
                            loc="left")
                a.set_ylabel(ylabel(signal, i))
            ax[-1, i].set_xlabel("t [s]" + (f" (0-{ZOOM_END:g} s expanded)" if broken else ""))
        for a in ax.flat:
            if broken:
                _break_time_axis(a, t_end, late_ticks=4 if width == "double" else 2)
            else:
                a.set_xlim(0.0, t_end)
        # the shared line is the legend's title: a suptitle would sit on top of an outside legend
        fig.legend(handles=handles, loc="outside upper center", ncols=ncols, title=title)
        if colours is not None:
            bar = fig.colorbar(colours.mappable, ax=ax, location="right", shrink=0.6, aspect=30, pad=0.01)
            bar.set_label(colours.label)
    return fig


def _letter(k: int) -> str:
    """The panel letter of the k-th panel (from 0): a, b, ..., z, then aa, ab, ..."""
    letters = "abcdefghijklmnopqrstuvwxyz"
    return letters[k] if k < len(letters) else _letter(k // len(letters) - 1) + letters[k % len(letters)]


class _ValueColours:
    """Run k's colour from its swept value (or its order) on ``style.RUN_CMAP``, and the colour bar's mappable."""

    def __init__(self, values, label: str):
        import matplotlib as mpl

        values = np.asarray(values, dtype=float)
        low, high = float(values.min()), float(values.max())
        self.norm = mpl.colors.Normalize(low, high if high > low else low + 1.0)
        self.cmap = mpl.colormaps[style.RUN_CMAP]
        self.values, self.label = values, label
        self.mappable = mpl.cm.ScalarMappable(norm=self.norm, cmap=self.cmap)

    def colour(self, k: int):
        return self.cmap(self.norm(self.values[k]))


def _value_colours(runs, swept) -> _ValueColours:
    """The colours of many runs: by the swept value when there is one per run, else by the run's order."""
    if swept is not None and len(swept[1]) == len(runs):
        return _ValueColours(swept[1], swept[0])
    return _ValueColours(np.arange(1, len(runs) + 1), "run (sweep order)")


def _legend_handles(runs, limits_label: str | None) -> list:
    """One legend for the figure: the runs, the reference, the shaded bounds, the limits."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Line2D([], [], label=label, **style.run_style(k)) for k, (label, _) in enumerate(runs)]
    handles.append(Line2D([], [], label="reference $x_d$", **style.REFERENCE))
    handles.append(Patch(facecolor=style.BAND["color"], edgecolor=style.BOUND["color"], lw=style.BOUND["lw"],
                         label="envelope, $(-k_a, k_b)$"))
    if limits_label:
        handles.append(Line2D([], [], label=limits_label, **style.LIMIT))
    return handles


def _bounds(a, signal: str, traj, i: int) -> None:
    """The shaded band a signal must stay in: the envelope for x1, (-ka, kb) for z1."""
    low, high = {"x1": ("lower", "upper"), "z1": ("ka", "kb")}.get(signal, (None, None))
    if low is None:
        return
    lo = -traj[low][:, i] if signal == "z1" else traj[low][:, i]
    hi = traj[high][:, i]
    a.fill_between(traj.t, lo, hi, zorder=1, **style.BAND)
    a.plot(traj.t, lo, zorder=2, **style.BOUND)
    a.plot(traj.t, hi, zorder=2, **style.BOUND)


def _bounds_limits(a, runs, first, i: int) -> None:
    """y limits of panel (b) from -ka and kb, so the bounds stay whole; a z1 beyond them
    widens the panel up to 3 times the bounds' span (a diverged run leaves it visibly)."""
    lo, hi = _finite_range(-first["ka"][:, i]), _finite_range(first["kb"][:, i])
    if lo is None or hi is None:
        return
    low, high = lo[0], hi[1]
    span = high - low
    for _, traj in runs:
        z = _finite_range(traj["z1"][:, i])
        if z is not None:
            low, high = min(low, max(z[0], low - span)), max(high, min(z[1], high + span))
    pad = 0.05 * (high - low) if high > low else 1.0
    a.set_ylim(low - pad, high + pad)


def _finite_range(values):
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return (float(values.min()), float(values.max())) if values.size else None


def _break_time_axis(a, t_end: float, late_ticks: int) -> None:
    """Show [0, ZOOM_END] s on the left ZOOM_SHARE of the panel and the rest of the run on
    the right (a piecewise linear time scale), with a faint dotted line at the break and a pair
    of diagonal break marks (//) on the bottom and top spines (``BREAK_MARK``)."""
    slow = (1 - ZOOM_SHARE) / (t_end - ZOOM_END)
    fast = ZOOM_SHARE / ZOOM_END

    def forward(t):
        t = np.asarray(t, dtype=float)
        return np.where(t <= ZOOM_END, t * fast, ZOOM_SHARE + (t - ZOOM_END) * slow)

    def inverse(x):
        x = np.asarray(x, dtype=float)
        return np.where(x <= ZOOM_SHARE, x / fast, ZOOM_END + (x - ZOOM_SHARE) / slow)

    from matplotlib.ticker import FuncFormatter

    a.set_xscale("function", functions=(forward, inverse))
    a.set_xlim(0.0, t_end)
    a.set_xticks(_break_ticks(t_end, late_ticks))
    a.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    a.axvline(ZOOM_END, color="0.6", lw=0.5, ls=":", zorder=2)
    _break_marks(a, ZOOM_SHARE)


def _break_marks(a, x: float, gap: float = 0.012) -> None:
    """Two parallel diagonal strokes across each horizontal spine at ``x`` (axes fraction), on a white patch
    that cuts the spine, as a broken axis is marked in print."""
    from matplotlib.patches import Rectangle

    for y in (0.0, 1.0):
        a.add_patch(Rectangle((x - gap, y - 0.02), 2 * gap, 0.04, transform=a.transAxes, facecolor="white",
                              edgecolor="none", clip_on=False, zorder=5, gid=BREAK_MARK))
        for dx in (-gap, gap):
            a.plot([x + dx - 0.008, x + dx + 0.008], [y - 0.03, y + 0.03], transform=a.transAxes, color="black",
                   lw=0.7, clip_on=False, zorder=6, gid=BREAK_MARK)


def _break_ticks(t_end: float, late_ticks: int) -> list[float]:
    """0, 0.5, 1 s in the zoom; up to ``late_ticks`` round times in the rest, none crowding the 1 s tick."""
    from matplotlib.ticker import MaxNLocator

    late = [float(v) for v in MaxNLocator(late_ticks, steps=[1, 2, 2.5, 5, 10]).tick_values(ZOOM_END, t_end)]
    late = [v for v in late if ZOOM_END + 0.15 * (t_end - ZOOM_END) <= v <= t_end]
    return [0.0, 0.5 * ZOOM_END, ZOOM_END, *late]


def _columns(handles, fig_width: float) -> int:
    """Legend columns that fit the width: about 0.062 in a character at 8 pt plus the line sample."""
    longest = max(len(re.sub(r"[$\\{}_^]", "", h.get_label())) for h in handles)
    return max(1, min(len(handles), int(fig_width / (0.062 * longest + 0.45))))
