"""The Figure 2 layout as a reader sees it: every panel has its own letter, many overlaid runs are coloured by
their swept value on a colour bar (not a legend entry each), and the broken time axis carries break marks."""

from __future__ import annotations

import matplotlib as mpl
import numpy as np
import pytest

from heli_cli.plots.figures import BREAK_MARK, LEGEND_RUNS, figure2
from heli_cli.plots.paper import case_figure
from heli_cli.plots.style import swept_value
from heli_cli.sim.simulate import simulate
from tests.plots.panels import panel_titles

#: the module's fixtures are made once: all its tests on one xdist worker (pyproject: --dist loadgroup)
pytestmark = pytest.mark.xdist_group(__name__)


@pytest.fixture(scope="module")
def run(request):
    """A 6 s run of Case 1 (long enough for the broken time axis)."""
    from heli_cli.config.build import build_experiment
    from heli_cli.config.compose import compose_config

    exp = build_experiment(compose_config('case="1"', "sim.T=6", "sim.dt=0.01"))
    return simulate(exp.loop, exp.initial_state, exp.solver)


def _letters(fig) -> list[str]:
    return [t.split(")")[0] + ")" for t in panel_titles(fig) if t]


def _run_lines(fig, labels):
    return [line for line in fig.axes[0].get_lines() if line.get_label() in labels]


def test_the_panels_carry_unique_letters_down_the_pitch_column_first(run):
    fig = figure2([("case=1", run)], limits=([-24, -24], [24, 24]))
    titles = panel_titles(fig)
    assert sorted(_letters(fig)) == [f"({c})" for c in "abcdefgh"]
    # fig.axes is row by row: (row 0 pitch, row 0 yaw, row 1 pitch, ...)
    assert titles[0].startswith("(a) tracking: pitch") and titles[1].startswith("(e) tracking: yaw")
    assert titles[6].startswith("(d) applied input: pitch") and titles[7].startswith("(h) applied input: yaw")
    three_rows = case_figure("3", run, ([-24, -24], [24, 24]))
    assert sorted(_letters(three_rows)) == [f"({c})" for c in "abcdef"]


def test_a_few_runs_keep_their_legend_entries(run):
    labels = [f"controller.c1.0={v}" for v in (5, 10, 20)]
    fig = figure2([(label, run) for label in labels], swept=("controller.c1.0", [5.0, 10.0, 20.0]))
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert texts[:3] == labels
    assert not any(a.get_label() == "<colorbar>" for a in fig.axes)


def test_many_runs_are_coloured_by_the_swept_value_with_a_colour_bar(run):
    values = [float(v) for v in np.linspace(5.0, 28.0, 24)]
    labels = [f"controller.c1.0={v:g}" for v in values]
    fig = figure2([(label, run) for label in labels], limits=([-24, -24], [24, 24]),
                  swept=("controller.c1.0", values))
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert not set(texts) & set(labels) and len(texts) <= 3  # reference, envelope, limits
    (bar,) = [a for a in fig.axes if a.get_label() == "<colorbar>"]
    assert "controller.c1.0" in (bar.get_ylabel() + bar.get_xlabel())
    lines = _run_lines(fig, labels)
    cmap, norm = mpl.colormaps["viridis"], mpl.colors.Normalize(5.0, 28.0)
    assert len(lines) == 24
    for line, value in zip(lines, values):
        assert mpl.colors.to_rgba(line.get_color()) == pytest.approx(cmap(norm(value)))
    assert len({mpl.colors.to_hex(line.get_color()) for line in lines}) > LEGEND_RUNS  # no repeating cycle


def test_many_runs_without_one_swept_value_are_coloured_by_their_order(run):
    labels = [f"case={c} sim.dt={d}" for c in (1, 2, 3) for d in (0.001, 0.002, 0.005)]
    fig = figure2([(label, run) for label in labels])
    (bar,) = [a for a in fig.axes if a.get_label() == "<colorbar>"]
    assert "run" in bar.get_ylabel()
    assert not set(t.get_text() for t in fig.legends[0].get_texts()) & set(labels)


def test_swept_value_needs_one_numeric_key_that_differs():
    assert swept_value([["case=1", "controller.c1.0=5"], ["case=1", "controller.c1.0=7.5"]]) == (
        "controller.c1.0", [5.0, 7.5])
    assert swept_value([["case=1", "sim.T=1"], ["case=2", "sim.T=2"]]) is None
    assert swept_value([["controller=full"], ["controller=pd"]]) is None
    assert swept_value([["controller.c1=[5,7]", "rerun.enabled=false"], ["controller.c1=[10,15]"]]) is None


def test_the_broken_time_axis_carries_diagonal_marks_on_both_spines(run):
    fig = figure2([("case=1", run)])
    panels = [a for a in fig.axes if a.get_label() != "<colorbar>"]
    for a in panels:
        strokes = [line for line in a.get_lines() if line.get_gid() == BREAK_MARK]
        assert len(strokes) == 4  # a pair (//) on the bottom spine and one on the top
        xs = sorted(np.mean(line.get_xdata()) for line in strokes)
        assert xs[0] < 0.4 < xs[-1] and all(line.get_transform() == a.transAxes for line in strokes)
        assert {round(float(np.mean(line.get_ydata())), 6) for line in strokes} == {0.0, 1.0}


def test_a_short_run_has_a_linear_time_axis_without_marks(experiment_for):
    exp = experiment_for('case="1"', "sim.T=0.5")
    fig = figure2([("case=1", simulate(exp.loop, exp.initial_state, exp.solver))])
    assert not [line for a in fig.axes for line in a.get_lines() if line.get_gid() == BREAK_MARK]
