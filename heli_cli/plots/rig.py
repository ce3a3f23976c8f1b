"""Figure of the rig study: minimum envelope margin against the controller's sample time.

In the paper style of ``heli_cli.plots.style`` (print width 7 in, fonts >= 8 pt).
Builds matplotlib figures only (Agg backend); ``heli_cli.sinks.figures`` writes them.
"""

from __future__ import annotations

from heli_cli.plots import style

MARGIN_LABEL = "min. envelope margin [rad]\n(linear within $\\pm$0.01)"


def _margin_axes(ax, xlabel: str, sample_times) -> None:
    """Log T_s axis ticked at the swept sample times [s] (shown in ms), symlog margin axis."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    ax.axhline(0.0, **style.LIMIT)
    ax.set_xscale("log")
    ax.xaxis.set_major_locator(FixedLocator(sorted({1e3 * float(t) for t in sample_times})))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.set_yscale("symlog", linthresh=0.01)
    ax.set_xlabel(xlabel)


def margin_vs_sample_time(points, width: str = "double"):
    """One panel per sensor setting, one line per controller: margin [rad] against T_s [ms] (log axis).

    ``points``: DataFrame with ``controller``, ``sensors``, ``sample_time`` [s], ``margin`` [rad],
    ``status``. A run stopped by its barrier (``barrier_crossed``) is marked with an x.
    """
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    settings = list(dict.fromkeys(points["sensors"]))
    controllers = list(dict.fromkeys(points["controller"]))
    fig_width = style.width_inches(width)
    with style.paper_style():
        fig, axes = plt.subplots(1, len(settings), figsize=(fig_width, 0.42 * fig_width + 0.4), sharey=True,
                                 layout="constrained", squeeze=False)
        for ax, setting in zip(axes[0], settings):
            for k, name in enumerate(controllers):
                group = points[(points["sensors"] == setting) & (points["controller"] == name)].sort_values("sample_time")
                if not len(group):
                    continue
                line = style.run_style(k)
                ax.plot(1e3 * group["sample_time"], group["margin"], marker="o", ms=3, **line)
                crossed = group[group["status"] == "barrier_crossed"]
                ax.plot(1e3 * crossed["sample_time"], crossed["margin"], "x", color=line["color"], ms=7, mew=1.5)
            _margin_axes(ax, "sample time $T_s$ [ms]", points["sample_time"])
            ax.set_title(f"sensors={setting}", loc="left")
        axes[0][0].set_ylabel(MARGIN_LABEL)
        handles = [Line2D([], [], marker="o", ms=3, label=name, **style.run_style(k)) for k, name in enumerate(controllers)]
        handles += [Line2D([], [], label="envelope bound", **style.LIMIT),
                    Line2D([], [], ls="none", marker="x", color="0.2", ms=7, mew=1.5, label="barrier crossed (run stopped)")]
        fig.legend(handles=handles, loc="outside upper center", ncols=min(len(handles), 3 if width == "single" else 6),
                   title="Quanser rig: min over t and axes of (x1 - lower, upper - x1)")
    return fig


def margin_printed_vs_tuned(points, width: str = "double"):
    """One panel per controller: minimum envelope margin [rad] against T_s [ms] (log axis), the
    printed gains solid and the tuned gains (heli_cli.studies.rig_gains) dashed.

    ``points``: DataFrame with ``controller``, ``gains`` (printed / tuned), ``sample_time`` [s],
    ``margin`` [rad], ``status``, ``failed``. A failed run is ringed."""
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    controllers = list(dict.fromkeys(points["controller"]))
    fig_width = style.width_inches(width)
    gains_style = {"printed": dict(marker="o", **style.run_style(0)), "tuned": dict(marker="s", **style.run_style(1))}
    with style.paper_style():
        fig, axes = plt.subplots(1, len(controllers), figsize=(fig_width, 0.4 * fig_width + 0.4), sharey=True,
                                 layout="constrained", squeeze=False)
        for ax, name in zip(axes[0], controllers):
            for gains, line in gains_style.items():
                group = points[(points["controller"] == name) & (points["gains"] == gains)].sort_values("sample_time")
                if not len(group):
                    continue
                ax.plot(1e3 * group["sample_time"], group["margin"], ms=3, **line)
                bad = group[group["failed"].astype(bool)]
                ax.plot(1e3 * bad["sample_time"], bad["margin"], "o", mfc="none", mec="0.1", ms=7, mew=1.0)
            _margin_axes(ax, "$T_s$ [ms]", points["sample_time"])
            ax.set_title(name, loc="left")
        axes[0][0].set_ylabel(MARGIN_LABEL)
        handles = [Line2D([], [], ms=3, label=f"{gains} gains", **line) for gains, line in gains_style.items()]
        handles += [Line2D([], [], label="envelope bound", **style.LIMIT),
                    Line2D([], [], ls="none", marker="o", mfc="none", mec="0.1", ms=7, mew=1.0,
                           label="failed: left the envelope or crossed its barrier")]
        fig.legend(handles=handles, loc="outside upper center", ncols=1 if width == "single" else 2,
                   title="Quanser rig, encoders: printed vs tuned gains")
    return fig
