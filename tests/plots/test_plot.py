"""Static figures: the Figure 2 panels for a run and a sweep overlay, written as PNG and PDF."""


import numpy as np
import pytest
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.plots.figures import figure2
from heli_cli.sim.simulate import simulate
from tests.plots.panels import panel_titles


def test_figure_has_the_four_panels_per_axis(experiment_for):
    exp = experiment_for('case="1"', "sim.T=0.5")
    traj = simulate(exp.loop, exp.initial_state, exp.solver)
    fig = figure2([("case=1", traj)], limits=([-24, -24], [24, 24]))
    titles = panel_titles(fig)
    assert len(titles) == 8
    for pitch, yaw, row in (("a", "e", "tracking"), ("b", "f", "tracking error"), ("c", "g", "controller output"),
                            ("d", "h", "applied input")):
        assert f"({pitch}) {row}: pitch" in titles and f"({yaw}) {row}: yaw" in titles
    applied = fig.axes[6]
    plotted = [line for line in applied.get_lines() if line.get_label() == "case=1"]
    np.testing.assert_array_equal(plotted[0].get_ydata(), traj["u"][:, 0])
    horizontal = {float(line.get_ydata()[0]) for line in applied.get_lines() if len(set(line.get_ydata())) == 1}
    assert {-24.0, 24.0} <= horizontal


def test_heli_plot_run_and_sweep(tmp_path, monkeypatch):
    import heli_cli.sinks.figures as sink

    monkeypatch.chdir(tmp_path)
    assert CliRunner().invoke(app, ["run", "-m", "case=1,3", "sim.T=0.2", "output.summary=false", "rerun.enabled=false"]).exit_code == 0
    (sweep,) = list((tmp_path / "outputs" / "sweeps").glob("*/*"))
    saved, save = [], sink.save_figure
    monkeypatch.setattr(sink, "save_figure", lambda fig, *a, **k: (saved.append(fig), save(fig, *a, **k))[1])
    result = CliRunner().invoke(app, ["plot", str(sweep)])
    assert result.exit_code == 0, result.output
    assert (sweep / "figure2.png").stat().st_size > 10_000 and (sweep / "figure2.pdf").read_bytes().startswith(b"%PDF")
    # the legend names the runs by the override that differs; the shared ones are its title, once
    legend = saved[0].legends[0]
    assert [t.get_text() for t in legend.get_texts()][:2] == ["case=1", "case=3"]
    assert legend.get_title().get_text() == "sim.T=0.2"
    assert tuple(saved[0].get_size_inches())[0] == 7.0
    job = sorted(p for p in sweep.iterdir() if p.is_dir())[0]
    result = CliRunner().invoke(app, ["plot", str(job), "--format", "png", "--out", str(tmp_path / "one"), "--width", "single"])
    assert result.exit_code == 0 and (tmp_path / "one.png").is_file() and not (tmp_path / "one.pdf").exists()
    assert tuple(saved[1].get_size_inches())[0] == 3.5


@pytest.mark.parametrize("args,needle", [(["nowhere"], "no such folder"), (["."], "no run with timeseries.parquet"),
                                          ([".", "--format", "gif"], "--format"), ([".", "--width", "a4"], "--width"),
                                          ([".", "--dpi", "10"], "--dpi")])
def test_heli_plot_errors(tmp_path, monkeypatch, args, needle):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["plot", *args])
    assert result.exit_code == 2 and needle in result.output and len(result.output.strip().splitlines()) == 1


def test_a_run_without_readable_overrides_is_named_by_its_folder(tmp_path):
    from heli_cli.cli.plot import _labels

    for name, overrides in (("a", ['case="1"', "sim.T=5"]), ("b", ['case="3"', "sim.T=5"]), ("c", None)):
        (tmp_path / name).mkdir()
        body = {"status": "ok", "overrides": overrides} if overrides else {"status": "ok"}
        (tmp_path / name / "metrics.json").write_text(__import__("json").dumps(body))
    labels, shared = _labels([tmp_path / n for n in "abc"])
    assert labels == ["case=1", "case=3", "c"] and shared == "sim.T=5"
