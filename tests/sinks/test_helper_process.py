"""``heli run``'s recording encoded in a helper process forked at its start (``sinks/helper_process.py``, issue 15
item 5).

The child is forked only where no other thread runs (numpy's BLAS pool is one),
which a test process that imported numpy never is: each check runs in a fresh
Python process (``in_fresh_python``) that forks before it imports numpy.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from heli_cli.launch.run import may_record

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the child is forked on Linux only")

TESTS = Path(__file__).parent


#: Defined in every fresh interpreter: whether a child of it is still there (not reaped).
CHILDREN_LEFT = """
def children_left():
    try:
        os.waitpid(-1, os.WNOHANG)
        return True
    except ChildProcessError:
        return False
"""


def in_fresh_python(tmp_path: Path, body: str, timeout: float = 240) -> dict:
    """Run ``body`` (which sets ``out``, a dict) in a new interpreter in ``tmp_path``, a helper forked even without
    a spare core; return ``out``. ``children_left()`` tells whether a child of it was left unreaped."""
    script = (f"import json, os, sys\nsys.path.insert(0, {str(TESTS)!r})\nout = {{}}\n{CHILDREN_LEFT}"
              "from heli_cli.sinks import helper_process\n"
              "helper_process.spare_core = lambda: True  # a loaded test machine has none: fork all the same\n"
              f"{textwrap.dedent(body)}\nprint(json.dumps(out))\n")
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_child_encodes_what_this_process_would_and_the_parent_never_imports_rerun(tmp_path):
    from test_rerun_sink import assert_same_recording

    out = in_fresh_python(tmp_path, """
        from heli_cli.sinks import helper_process
        from heli_cli.launch.run import RECORDING_IMPORTS
        with helper_process.helper_ahead(RECORDING_IMPORTS) as child:  # before numpy is imported, as in heli run
            out["forked"] = child is not None
            from heli_cli.sinks.rerun_sink import write_recording
            from test_rerun_sink import LIMITS, synthetic_trajectory
            write_recording("child.rrd", synthetic_trajectory(n=301), overrides=["k=1"], config_yaml="a: 1\\n",
                            metrics={"status": "ok", "rmse": 0.5}, limits=LIMITS)
            out["rerun_imported"] = "rerun" in sys.modules
            write_recording("here.rrd", synthetic_trajectory(n=301), overrides=["k=1"], config_yaml="a: 1\\n",
                            metrics={"status": "ok", "rmse": 0.5}, limits=LIMITS)  # the child is used up: in-process
            out["rerun_imported_after"] = "rerun" in sys.modules
        out["children_left"] = children_left()
    """)
    assert out == {"forked": True, "rerun_imported": False, "rerun_imported_after": True, "children_left": False}
    assert_same_recording(tmp_path / "child.rrd", tmp_path / "here.rrd")


def test_an_error_in_the_child_is_raised_in_the_parent_as_it_would_be_here(tmp_path):
    out = in_fresh_python(tmp_path, """
        from heli_cli.sinks import helper_process
        from heli_cli.launch.run import RECORDING_IMPORTS
        with helper_process.helper_ahead(RECORDING_IMPORTS) as child:
            out["forked"] = child is not None
            from heli_cli.sinks.rerun_sink import encode_recording
            from test_rerun_sink import synthetic_trajectory
            broken = synthetic_trajectory(n=11)
            del broken.signals["u"]
            recording = dict(traj=broken, overrides=[], config_yaml="", metrics={}, limits=None, bands=None)
            for where, call in (("child", helper_process.call_ahead), ("here", lambda f, kw: f(**kw))):
                try:
                    call(encode_recording, recording)
                except Exception as exc:
                    out[where] = f"{type(exc).__name__}: {exc}"
    """)
    assert out["forked"] and out["child"] == out["here"] and out["child"].startswith("KeyError")


def test_a_dead_child_leaves_the_encoding_to_this_process(tmp_path):
    out = in_fresh_python(tmp_path, """
        import signal
        from heli_cli.sinks import helper_process
        with helper_process.helper_ahead(("rerun",)) as child:
            os.kill(child.pid, signal.SIGKILL)
            from heli_cli.sinks.rerun_sink import write_recording
            from test_rerun_sink import synthetic_trajectory
            write_recording("fallback.rrd", synthetic_trajectory(n=11), overrides=[])
            out["encoded_here"] = "rerun" in sys.modules
    """)
    assert out == {"encoded_here": True} and (tmp_path / "fallback.rrd").stat().st_size > 1000


def test_a_stuck_child_is_given_up_within_its_bound_and_reaped(tmp_path):
    out = in_fresh_python(tmp_path, """
        import signal, time
        from heli_cli.sinks import helper_process
        with helper_process.helper_ahead(("json",)) as child:
            pid = child.pid
            os.kill(pid, signal.SIGSTOP)  # alive, never answers
            started = time.monotonic()
            try:
                child.call(dict, {"a": 1}, timeout_s=0.5)
            except helper_process.NoHelper as exc:
                out["stuck"] = str(exc)
            out["waited_s"] = time.monotonic() - started
            try:
                os.kill(pid, 0)
                out["reaped"] = False
            except ProcessLookupError:
                out["reaped"] = True
    """)
    assert "timed out" in out["stuck"] and 0.5 <= out["waited_s"] < 5 and out["reaped"]


def test_heli_run_records_through_the_child_and_leaves_no_process(tmp_path):
    out = in_fresh_python(tmp_path, """
        from heli_cli.cli.app import main
        sys.argv = ["heli", "run", "sim.T=0.3", "hydra.run.dir=run", "output.summary=false"]
        try:
            main()
        except SystemExit as exc:
            out["code"] = exc.code
        out["rerun_imported"] = "rerun" in sys.modules
        out["status"] = json.load(open("run/metrics.json"))["status"]
        out["warnings"] = json.load(open("run/metrics.json")).get("warnings")
        out["children_left"] = children_left()
    """)
    assert out == {"code": 0, "rerun_imported": False, "status": "ok", "warnings": None, "children_left": False}
    assert (tmp_path / "run" / "recording.rrd").stat().st_size > 10_000


@pytest.mark.parametrize("args, records", [
    (["case=1"], True),
    ([], True),
    (["rerun.enabled=false"], False),
    (["rerun.enabled=False", "case=2"], False),
    (["rerun.enabled=off"], False),
    (["rerun.enabled=true"], True),
    (["--cfg", "job"], False),
    (["--help"], False),
    (["rerun.max_points=100"], True),
])
def test_a_child_is_forked_unless_the_command_line_switches_the_recording_off(args, records):
    assert may_record(args) is records


def test_no_helper_is_forked_on_a_busy_machine(tmp_path):
    out = in_fresh_python(tmp_path, """
        os.getloadavg = lambda: (float(len(os.sched_getaffinity(0))), 0.0, 0.0)  # every core busy
        import importlib
        importlib.reload(helper_process)  # its own spare_core, not the one set above
        with helper_process.helper_ahead(("json",)) as child:
            out["forked"] = child is not None
    """)
    assert out == {"forked": False}

