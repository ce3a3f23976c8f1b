"""heli_cli/sinks/rerun_private.py: the rerun it was checked against, the private names it uses, what it does, and why
no public route does it.

These fail loudly when the installed rerun-sdk moves what ``send_default_blueprint`` copies from
rerun's own ``create_in_memory_blueprint``.
"""

from __future__ import annotations

import inspect
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import rerun as rr
import rerun.blueprint as rrb
from rerun import bindings
from rerun.blueprint.api import create_in_memory_blueprint

from paths import ROOT
from heli_cli.sinks.rerun_private import CHECKED_RERUN, send_default_blueprint


def threads() -> int:
    return len(os.listdir("/proc/self/task"))


def test_the_installed_rerun_is_the_checked_one_and_pyproject_pins_it():
    dependencies = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    assert f"rerun-sdk=={CHECKED_RERUN}" in [d.replace(" ", "") for d in dependencies]
    assert rr.__version__ == CHECKED_RERUN, f"rerun-sdk {rr.__version__}: check rerun_private.py again"


def test_rerun_still_makes_a_default_blueprint_the_way_heli_copies():
    assert callable(rr.RecordingStream._from_native) and callable(rrb.Blueprint._log_to_stream)
    for name in ("new_blueprint", "send_blueprint", "memory_recording", "flush_and_cleanup_orphaned_recordings"):
        assert callable(getattr(bindings, name)), name
    made = inspect.getsource(create_in_memory_blueprint)
    for step in ("RecordingStream._from_native(", "bindings.new_blueprint(", "make_default=False",
                 "make_thread_default=False", "default_enabled=True", 'set_time("blueprint", sequence=0)',
                 "blueprint._log_to_stream(blueprint_stream)", "blueprint_stream.memory_recording()"):
        assert step in made, step
    sent = inspect.getsource(rr.sinks.send_blueprint)
    assert "create_in_memory_blueprint(application_id=application_id, blueprint=blueprint).storage" in sent
    assert "bindings.send_blueprint(" in sent


#: One blueprint for every recording here: its views' ids are then the same in each file.
BLUEPRINT = rrb.Blueprint(rrb.TimeSeriesView(origin="/a", name="a view"))


def encoded(send_blueprint, recording: str = "r") -> bytes:
    rec = rr.RecordingStream("heli-test", recording_id=recording, make_default=False, make_thread_default=False)
    stream = rec.binary_stream()
    send_blueprint(rec, BLUEPRINT)
    rec.log("a", rr.Scalars([1.0]))
    data = stream.read(flush=True, flush_timeout_sec=30)
    rec.disconnect()
    del rec, stream
    bindings.flush_and_cleanup_orphaned_recordings()
    return data


def printed(tmp_path: Path, name: str, data: bytes, verbosity: str = "-v") -> str:
    """``rerun rrd print`` of the recording, its chunk and blueprint-store ids masked (fresh in every stream)."""
    from heli_cli.cli.view import rerun_binary

    path = tmp_path / name
    path.write_bytes(data)
    out = subprocess.run([rerun_binary(), "rrd", "print", verbosity, str(path)], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    return re.sub(r"chunk_[0-9A-Fa-f]+|rec_[0-9a-f]+", "ID", out.stdout)


def test_the_recording_holds_what_rerun_s_own_send_blueprint_gives(tmp_path: Path):
    public = printed(tmp_path, "public.rrd",
                     encoded(lambda rec, bp: rec.send_blueprint(bp, make_active=False, make_default=True)))
    mine = printed(tmp_path, "mine.rrd", encoded(send_default_blueprint))
    assert "BlueprintActivationCommand" in mine and "make_default: true" in mine and "ViewBlueprint" in mine
    assert mine == public
    assert "a view" in printed(tmp_path, "mine.rrd", encoded(send_default_blueprint), "-vvv")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="counts threads in /proc/self")
def test_the_blueprint_stream_is_released():
    encoded(send_default_blueprint)
    before = threads()
    for k in range(5):
        encoded(send_default_blueprint, f"r{k}")
    assert threads() <= before + 1, "blueprint streams left running (two threads each)"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="counts threads in /proc/self")
def test_rerun_s_own_send_blueprint_still_keeps_its_blueprint_stream():
    """Why ``rerun_private`` exists: rerun's public ``send_blueprint`` keeps two threads alive for every recording
    (its blueprint stream is never disconnected). When this fails, the public route releases them: use it.
    In a fresh interpreter, so this process keeps no stream."""
    script = f"""
import os, sys
sys.path[:0] = [{str(Path(__file__).parent)!r}, {str(Path(__file__).parents[1])!r}]
from test_rerun_private import encoded, threads
public = lambda rec, bp: rec.send_blueprint(bp, make_active=False, make_default=True)
encoded(public)
before = threads()
for k in range(3):
    encoded(public, f"p{{k}}")
print(threads() - before)
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-2000:]
    assert int(done.stdout.split()[-1]) >= 2 * 3


def test_a_blueprint_s_storage_is_drained_by_its_send():
    """Why one storage per layout, made by rerun's public ``create_in_memory_blueprint`` and sent to every recording,
    cannot replace ``rerun_private`` (its leak would then be one stream per layout, not per recording): the first send
    empties it, and the next recording would get no blueprint. When this fails, that route is open."""
    storage = create_in_memory_blueprint(application_id="heli-test", blueprint=BLUEPRINT).storage
    sends = []

    def send(rec, bp):
        sends.append(storage.num_msgs())
        bindings.send_blueprint(storage, make_active=False, make_default=True, recording=rec.to_native())

    encoded(send, "d1")
    encoded(send, "d2")
    assert sends[0] > 0 and sends[1] == 0
