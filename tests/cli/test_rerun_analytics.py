"""Rerun's usage analytics stay off in all heli does (issue 28): no banner, no analytics file in a fresh home.

Both halves run as a new user would, in a fresh HOME: ``heli run`` records with the Rerun SDK
in its own process, ``heli view --web`` starts Rerun's viewer (whose first start otherwise
prints the analytics banner and writes ``~/.config/rerun/analytics.json``).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from tests.cli.streams import read_line

#: Words of Rerun's analytics banner (re_analytics' first-run disclaimer).
BANNER = ("Welcome to Rerun", "anonymous usage data", "rerun analytics")
#: What a user's environment may hold that decides Rerun's analytics or where it writes; none is set here.
DECIDING = ("CI", "FORCE_RERUN_ANALYTICS", "XDG_CONFIG_HOME", "XDG_DATA_HOME", "XDG_CACHE_HOME")


def fresh_home(tmp_path: Path) -> dict[str, str]:
    home = tmp_path / "home"
    home.mkdir()
    return {**{k: v for k, v in os.environ.items() if k not in DECIDING}, "HOME": str(home)}


def in_home(env: dict[str, str]) -> list[str]:
    home = Path(env["HOME"])
    return sorted(str(p.relative_to(home)) for p in home.rglob("*"))


def test_a_recorded_run_and_the_web_viewer_leave_no_analytics_in_a_fresh_home(tmp_path):
    env = fresh_home(tmp_path)
    run = subprocess.run([sys.executable, "-m", "heli_cli", "run", "case=1", "sim.T=0.2", "output.summary=false",
                          "hydra.run.dir=run"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "run" / "recording.rrd").is_file()
    assert not any(word in run.stdout + run.stderr for word in BANNER), run.stderr
    assert in_home(env) == []

    viewer = subprocess.Popen([sys.executable, "-m", "heli_cli", "view", "--web", "--timeout", "60", "run"],
                              cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              start_new_session=True)
    try:
        url = read_line(viewer.stdout, timeout=90).strip()
        assert url.startswith("http://127.0.0.1:"), url
        viewer.send_signal(signal.SIGINT)
        out, err = viewer.communicate(timeout=30)
    finally:
        if viewer.poll() is None:
            os.killpg(viewer.pid, signal.SIGKILL)
            viewer.wait()
    assert viewer.returncode == 130, err
    assert not any(word in out + err for word in BANNER), err
    assert not (Path(env["HOME"]) / ".config" / "rerun" / "analytics.json").exists()
    assert in_home(env) == []


@pytest.mark.parametrize("given", [{}, {"CI": "true"}, {"FORCE_RERUN_ANALYTICS": "1"}])
def test_every_program_heli_starts_gets_rerun_s_analytics_switched_off(monkeypatch, given):
    from heli_cli import environment

    monkeypatch.setattr(environment, "_AT_START", {"PATH": "/usr/bin", **given})
    env = environment.program_env()
    assert "FORCE_RERUN_ANALYTICS" not in env
    assert env["CI"] == given.get("CI", "1") and env["PATH"] == "/usr/bin"
