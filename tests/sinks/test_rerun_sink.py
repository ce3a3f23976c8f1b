"""The Rerun recording of a run: a valid .rrd whose series read back equal to the record."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from heli_cli.cli.view import rerun_binary
from heli_cli.sim.trajectory import AXIS_SIGNALS, SCALAR_SIGNALS, Trajectory
from heli_cli.sinks import rerun_layout as layout
from heli_cli.sinks.rerun_sink import recording_id, recording_name, write_recording

#: the module's fixtures are made once: all its tests on one xdist worker (pyproject: --dist loadgroup)
pytestmark = pytest.mark.xdist_group(__name__)

LIMITS = ([-24.0, -20.0], [24.0, 22.0])


def synthetic_trajectory(n: int = 101, dt: float = 0.01, seed: int = 1) -> Trajectory:
    """Every signal distinct random numbers, so a swapped axis or signal cannot read back equal."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    signals = {name: rng.normal(size=(n, 2)) for name in AXIS_SIGNALS}
    signals.update({name: rng.normal(size=n) for name in SCALAR_SIGNALS})
    return Trajectory(t, signals, "ok", float(t[-1]))


def read_back(path):
    """(time-indexed table, static table) of a recording, through a catalog server on 127.0.0.1."""
    import rerun as rr

    with rr.server.Server(host="127.0.0.1", datasets={"run": [str(path)]}) as server:
        dataset = server.client().get_dataset("run")
        timed = dataset.reader(index=layout.TIMELINE).to_arrow_table()
        static = dataset.reader(index=None).to_arrow_table()
    return timed, static


def assert_same_recording(a, b) -> None:
    """The recordings at ``a`` and ``b`` hold the same series and metadata texts (ids and log times aside)."""
    (timed_a, static_a), (timed_b, static_b) = read_back(a), read_back(b)
    columns = sorted(c for c in timed_a.column_names if c.endswith(":Scalars:scalars"))
    assert columns == sorted(c for c in timed_b.column_names if c.endswith(":Scalars:scalars")) and len(columns) > 10
    order_a, order_b = (np.argsort(t.column(layout.TIMELINE).to_numpy()) for t in (timed_a, timed_b))
    for column in columns:
        cells_a = [timed_a.column(column).to_pylist()[i] for i in order_a]
        cells_b = [timed_b.column(column).to_pylist()[i] for i in order_b]
        assert cells_a == cells_b, column
    for path in (layout.META_OVERRIDES, layout.META_METRICS, layout.META_CONFIG):
        text_a, text_b = ([c for c in s.column(f"{path}:TextDocument:text").to_pylist() if c] for s in (static_a, static_b))
        assert text_a == text_b, path


def series(table, path: str) -> np.ndarray:
    """One scalar series of the read-back table, ordered by sim_time, nulls dropped."""
    order = np.argsort(table.column(layout.TIMELINE).to_numpy())
    cells = table.column(f"{path}:Scalars:scalars").to_pylist()
    return np.array([cells[i][0] for i in order if cells[i] is not None])


def times(table, path: str) -> np.ndarray:
    t = table.column(layout.TIMELINE).to_numpy().astype("timedelta64[ns]").astype(np.int64)
    cells = table.column(f"{path}:Scalars:scalars").to_pylist()
    return np.sort(np.array([ti for ti, c in zip(t, cells) if c is not None])) * 1e-9


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    traj = synthetic_trajectory()
    path = tmp_path_factory.mktemp("rec") / "recording.rrd"
    write_recording(path, traj, overrides=['case="2"', "sim.T=1"], config_yaml="sim:\n  T: 1.0\n",
                    metrics={"status": "ok", "t_end": 1.0, "rmse_z1_1": 0.125}, limits=LIMITS)
    return path, traj, read_back(path)


def test_recording_name_strips_quotes():
    assert recording_name(['case="2"', "reference='paper'"]) == "case=2 reference=paper"
    assert recording_name([]) == "defaults"


def test_recording_id_is_readable_and_unique():
    a, b = recording_id(['case="2"', "sim.T=1"]), recording_id(['case="2"', "sim.T=1"])
    assert a.startswith("case=2_sim.T=1_") and b.startswith("case=2_sim.T=1_") and a != b


def test_recording_is_a_valid_rrd(recorded):
    path, _, _ = recorded
    out = subprocess.run([rerun_binary(), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert not list(path.parent.glob(".*.tmp")), "temporary file left behind"


def test_outputs_input_and_bounds_read_back_equal(recorded):
    _, traj, (timed, _) = recorded
    for axis, i, _, _ in layout.AXES:
        np.testing.assert_array_equal(series(timed, f"/tracking/{axis}/output"), traj["x1"][:, i])
        np.testing.assert_array_equal(series(timed, f"/tracking/{axis}/reference"), traj["xd"][:, i])
        np.testing.assert_array_equal(series(timed, f"/tracking/{axis}/lower"), traj["lower"][:, i])
        np.testing.assert_array_equal(series(timed, f"/tracking/{axis}/upper"), traj["upper"][:, i])
        np.testing.assert_array_equal(series(timed, f"/error/{axis}/minus_ka"), -traj["ka"][:, i])
        np.testing.assert_array_equal(series(timed, f"/error/{axis}/kb"), traj["kb"][:, i])
    for channel, i in layout.CHANNELS:
        np.testing.assert_array_equal(series(timed, f"/input/u/{channel}"), traj["u"][:, i])
        np.testing.assert_array_equal(series(timed, f"/input/u0/{channel}"), traj["u0"][:, i])
    np.testing.assert_array_equal(series(timed, "/adaptation/W_norm"), traj["W_norm"])
    np.testing.assert_allclose(times(timed, "/tracking/pitch/output"), traj.t, atol=1e-9)


def test_limit_lines_span_the_run(recorded):
    _, traj, (timed, _) = recorded
    # the two channels have different limits here, so each gets its own pair of lines
    for channel, i in layout.CHANNELS:
        np.testing.assert_array_equal(series(timed, f"/input/limits/{channel}_low"), [LIMITS[0][i]] * 2)
        np.testing.assert_array_equal(series(timed, f"/input/limits/{channel}_high"), [LIMITS[1][i]] * 2)
        np.testing.assert_allclose(times(timed, f"/input/limits/{channel}_high"), traj.t[[0, -1]], atol=1e-9)


def test_shared_limits_give_one_pair_of_lines():
    lines = layout.limit_lines([-24.0, -24.0], [24.0, 24.0])
    assert [(p, v) for p, _, _, v in lines] == [("/input/limits/low", -24.0), ("/input/limits/high", 24.0)]
    assert layout.input_range([-24.0, -24.0], [24.0, 24.0]) == pytest.approx((-28.8, 28.8))


def test_series_names_carry_units():
    assert all(s.name.rstrip().endswith("]") and "[" in s.name for s in layout.SERIES)


def test_static_metadata(recorded):
    _, _, (_, static) = recorded

    def text(path):
        return [c for c in static.column(f"{path}:TextDocument:text").to_pylist() if c][0][0]

    assert text(layout.META_OVERRIDES) == "heli run case=2 sim.T=1"
    assert "| rmse_z1_1 | 0.125 |" in text(layout.META_METRICS)
    assert text(layout.META_CONFIG) == "sim:\n  T: 1.0\n"


def test_blueprint_is_in_the_file(recorded):
    path, _, _ = recorded
    out = subprocess.run([rerun_binary(), "rrd", "print", "-vvv", str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "Blueprint" in out.stdout
    for view in ("(a) tracking pitch", "(b) tracking error yaw", "(c) controller output u0 [V]",
                 "(d) applied input u [V]", "adaptation ||What||_F [-]", "barrier xi [-]"):
        assert view in out.stdout, view


def test_two_recordings_in_one_process_do_not_mix(tmp_path):
    a, b = synthetic_trajectory(n=11, seed=2), synthetic_trajectory(n=21, seed=3)
    write_recording(tmp_path / "a.rrd", a, overrides=["case=1"])
    write_recording(tmp_path / "b.rrd", b, overrides=["case=2"])
    np.testing.assert_array_equal(series(read_back(tmp_path / "a.rrd")[0], "/input/u/V_p"), a["u"][:, 0])
    np.testing.assert_array_equal(series(read_back(tmp_path / "b.rrd")[0], "/input/u/V_p"), b["u"][:, 0])


def test_a_failing_write_leaves_nothing(tmp_path, monkeypatch):
    from heli_cli.sinks import rerun_sink

    def broken(*args, **kwargs):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(rerun_sink, "send_trajectory", broken)
    with pytest.raises(RuntimeError):
        write_recording(tmp_path / "recording.rrd", synthetic_trajectory(), overrides=[])
    assert list(tmp_path.iterdir()) == []


# --- through the job: a real (short) simulation ---------------------------------------------


def compose(*overrides):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from heli_cli.config.schema import register
    from heli_cli.launch import task as hydra_app  # noqa: F401  (registers the heli_slug resolver)

    register()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
            return hydra_compose(config_name="config", overrides=list(overrides))
    finally:
        GlobalHydra.instance().clear()


def test_job_writes_recording_with_paper_envelope(tmp_path):
    from heli_cli.launch.job import execute

    cfg = compose('case="1"', "sim.T=0.3")
    payload = execute(cfg, tmp_path, ['case="1"', "sim.T=0.3"])
    assert payload["status"] == "ok" and "warnings" not in payload
    timed, _ = read_back(tmp_path / "recording.rrd")
    t = times(timed, "/tracking/pitch/lower")
    # Section 4's envelope, computed here independently of heli_cli.scenario
    np.testing.assert_allclose(series(timed, "/tracking/pitch/lower"), -1.1 + 0.4 * np.sin(0.5 * t), atol=1e-12)
    np.testing.assert_allclose(series(timed, "/tracking/yaw/upper"), 2 + 0.6 * np.sin(0.5 * t), atol=1e-12)
    # Case 1 saturates at +-24 V: the applied input stays inside the drawn limits
    np.testing.assert_array_equal(series(timed, "/input/limits/high"), [24.0, 24.0])
    u = series(timed, "/input/u/V_p")
    assert np.all(np.abs(u) <= 24.0) and u.size == t.size


def test_recording_can_be_switched_off(tmp_path):
    from heli_cli.launch.job import execute

    payload = execute(compose('case="1"', "sim.T=0.1", "rerun.enabled=false"), tmp_path, [])
    assert payload["status"] == "ok"
    assert not (tmp_path / "recording.rrd").exists() and (tmp_path / "metrics.json").exists()


def test_a_failing_recording_is_a_warning_not_a_failed_run(tmp_path, monkeypatch):
    from heli_cli.launch.job import execute
    from heli_cli.sinks import rerun_sink

    def broken(*args, **kwargs):
        raise OSError("no space left")

    monkeypatch.setattr(rerun_sink, "write_run_recording", broken)
    payload = execute(compose('case="1"', "sim.T=0.1"), tmp_path, [])
    assert payload["status"] == "ok"
    assert payload["warnings"] == ["rerun recording not written: OSError: no space left"]
    assert json.loads((tmp_path / "metrics.json").read_text())["warnings"] == payload["warnings"]


def test_long_runs_are_decimated_in_the_recording_only():
    from heli_cli.sinks.rerun_sink import decimate

    traj = synthetic_trajectory(n=1001)
    short = decimate(traj, 300)
    assert short.t.size <= 300 + 1 and short.t[0] == traj.t[0] and short.t[-1] == traj.t[-1]
    step = int(round((short.t[1] - short.t[0]) / (traj.t[1] - traj.t[0])))
    np.testing.assert_array_equal(short["u"][:-1], traj["u"][:-1:step][: short.t.size - 1])
    assert decimate(traj, 5000) is traj


def test_rerun_max_points_bounds_the_recording_and_not_the_parquet(tmp_path):
    """``rerun.max_points`` as documented: 0.5 s at 10 ms is 51 samples; at most 20 of them in the recording."""
    import pandas as pd

    from heli_cli.launch.job import execute

    payload = execute(compose('case="1"', "sim.T=0.5", "rerun.max_points=20"), tmp_path, [])
    assert payload["status"] == "ok" and "warnings" not in payload
    recorded = times(read_back(tmp_path / "recording.rrd")[0], "/input/u/V_p")
    kept = pd.read_parquet(tmp_path / "timeseries.parquet")["t"].to_numpy()
    assert kept.size == 51 and 10 <= recorded.size <= 20
    assert recorded[0] == pytest.approx(0.0) and recorded[-1] == pytest.approx(0.5)  # first and last sample kept


@pytest.mark.parametrize("override, key", [("rerun.max_points=1", "rerun.max_points"),
                                           ("saturation.max_points=50", "saturation.max_points")])
def test_max_points_lives_under_rerun_only(override, key):
    from heli_cli.config.compose import check_overrides
    from heli_cli.errors import KeyedError

    with pytest.raises(KeyedError, match=key.replace(".", r"\.")):
        check_overrides([override])
