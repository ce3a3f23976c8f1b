"""The paper style of the figures: print size, fonts at print size, runs told apart, shaded
bounds kept whole, the first second zoomed, legends with only the overrides that differ."""

import numpy as np
import pytest
from matplotlib.collections import PolyCollection
from matplotlib.text import Text

from heli_cli.plots import style
from heli_cli.plots.figures import figure2
from heli_cli.plots.paper import case_figure, margin_figure
from heli_cli.plots.rig import margin_vs_sample_time
from heli_cli.sim.trajectory import AXIS_SIGNALS, SCALAR_SIGNALS, Trajectory

T_END = 8.0


def trajectory(shift: float = 0.0) -> Trajectory:
    """Known signals over 8 s: an envelope 1.5 -/+ 0.5 sin t around xd = sin t, so ka and kb
    swing between 1 and 2 rad; a z1 far inside them, an input spike of -100 V in the first second."""
    t = np.linspace(0.0, T_END, 801)
    col = np.column_stack
    xd = col([np.sin(t), np.cos(t)])
    ka = col([1.5 + 0.5 * np.sin(t)] * 2)
    kb = col([1.5 - 0.5 * np.sin(t)] * 2)
    z1 = col([0.3 * np.exp(-5 * t) + shift] * 2)
    signals = {name: np.zeros((t.size, 2)) for name in AXIS_SIGNALS}
    signals.update(xd=xd, ka=ka, kb=kb, lower=xd - ka, upper=xd + kb, z1=z1, x1=xd + z1,
                   u0=col([-100 * np.exp(-10 * t)] * 2), u=col([-24 * np.exp(-10 * t)] * 2))
    signals.update({name: np.zeros(t.size) for name in SCALAR_SIGNALS})
    return Trajectory(t, signals, "ok", T_END)


def texts(fig):
    fig.canvas.draw()  # tick labels exist only once drawn
    return [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]


@pytest.mark.parametrize("width", ["single", "double"])
def test_figures_are_built_at_print_size_with_fonts_of_at_least_8_pt(width):
    figs = [figure2([("run", trajectory())], limits=([-24, -24], [24, 24]), title="case=1", width=width),
            case_figure("3", trajectory(), ([-24, -24], [24, 24]), width=width)]
    for fig in figs:
        assert fig.get_size_inches()[0] == pytest.approx(style.WIDTHS[width])
        scale = style.WIDTHS[width] / fig.get_size_inches()[0]  # the figure printed at the preset width
        small = [(t.get_text(), t.get_fontsize()) for t in texts(fig) if t.get_fontsize() * scale < style.MIN_FONT_PT]
        assert not small


def test_the_margin_figures_are_at_print_size_too():
    import pandas as pd

    pts = pd.DataFrame({"variant": ["full", "full"], "severity": [0, 10], "margin": [0.1, -0.01],
                        "failed": [False, True], "status": ["ok", "barrier_crossed"]})
    rig = pd.DataFrame({"controller": ["full"] * 2, "sensors": ["encoder"] * 2, "sample_time": [0.001, 0.01],
                        "margin": [0.1, 0.0], "status": ["ok", "barrier_crossed"]})
    for fig in (margin_figure(pts, "severity"), margin_vs_sample_time(rig)):
        assert fig.get_size_inches()[0] == pytest.approx(style.WIDTHS["double"])
        assert min(t.get_fontsize() for t in texts(fig)) >= style.MIN_FONT_PT


def test_eight_runs_differ_in_colour_and_line_style_and_none_is_the_reference():
    runs = [(f"run {k}", trajectory(0.01 * k)) for k in range(8)]
    fig = figure2(runs)
    lines = [line for line in fig.axes[0].get_lines() if line.get_label().startswith("run ")]
    assert len(lines) == 8
    colours = {line.get_color() for line in lines}
    dashes = {(line.get_linestyle(), tuple(line._dash_pattern[1] or ())) for line in lines}
    assert len(colours) == 8 and len(dashes) == 8
    (reference,) = [line for line in fig.axes[0].get_lines() if line.get_label() == "reference $x_d$"]
    assert reference.get_color() == "black" and reference.get_linestyle() == "--"
    assert "black" not in colours and "#000000" not in {c.lower() for c in colours}
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend[:8] == [f"run {k}" for k in range(8)]


def test_bounds_are_shaded_and_panel_b_keeps_minus_ka_and_kb_whole():
    traj = trajectory()
    fig = figure2([("run", traj)])
    envelope, error = fig.axes[0], fig.axes[2]  # (a) and (b) of pitch
    for a, low, high in ((envelope, traj["lower"][:, 0], traj["upper"][:, 0]), (error, -traj["ka"][:, 0], traj["kb"][:, 0])):
        (band,) = [c for c in a.collections if isinstance(c, PolyCollection)]
        y = band.get_paths()[0].vertices[:, 1]
        assert y.min() == pytest.approx(low.min()) and y.max() == pytest.approx(high.max())
    bottom, top = error.get_ylim()
    assert bottom <= -traj["ka"][:, 0].max() and top >= traj["kb"][:, 0].max()  # -2 and 2 rad inside
    assert top - bottom < 3 * (traj["kb"][:, 0].max() + traj["ka"][:, 0].max())  # and not lost in a wide panel


def test_the_first_second_takes_the_left_40_percent_of_every_panel():
    fig = figure2([("run", trajectory())])
    for a in fig.axes:
        to_axes = a.transData + a.transAxes.inverted()
        x = [to_axes.transform((t, 0.0))[0] for t in (0.0, 1.0, T_END)]
        assert x == pytest.approx([0.0, 0.4, 1.0])


def test_y_labels_name_a_quantity_and_a_unit():
    fig = figure2([("run", trajectory())], limits=([-24, -24], [24, 24]))
    labels = [a.get_ylabel() for a in fig.axes]
    assert all(label.endswith(("[rad]", "[V]")) and len(label.split("[")[0].strip()) > 0 for label in labels)
    assert sum(label.endswith("[V]") for label in labels) == 4


def test_legend_labels_keep_only_the_overrides_that_differ():
    labels, shared = style.differing_overrides([['case="1"', "sim.T=5", "rerun.enabled=false"],
                                                ['case="3"', "sim.T=5", "controller=pd"]])
    assert labels == ["case=1 controller=(default)", "case=3 controller=pd"]
    assert shared == "sim.T=5"
    assert style.differing_overrides([["sim.T=5"], ["sim.T=5"]]) == (["defaults", "defaults"], "sim.T=5")


def test_an_unknown_width_is_refused():
    with pytest.raises(ValueError, match="single, double"):
        figure2([("run", trajectory())], width="a4")
