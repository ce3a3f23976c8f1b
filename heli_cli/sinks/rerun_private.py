"""Rerun's private API, all of heli's use of it: a recording's default blueprint sent without rerun's leak, and
the streams heli dropped freed.

Why: ``RecordingStream.send_blueprint(blueprint, make_active=False,
make_default=True)`` (and every public route to a default blueprint:
``save``, ``set_sinks``, ``serve_grpc``) goes through rerun 0.41's
``rerun.blueprint.api.create_in_memory_blueprint``, which logs the blueprint
into a blueprint stream whose memory sink refers back to the stream and never
disconnects it: each call keeps two threads and ~1.6 MB alive for the life of
the process (tests/sinks/test_sweep_memory.py), and a sweep writes one
recording per job. Keeping one such storage per layout and sending it again
does not do: the send drains it (tests/sinks/test_rerun_private.py).
``send_default_blueprint`` is rerun's code, with the blueprint stream
disconnected once it is sent: the same bytes in the file.
tests/sinks/test_rerun_private.py fails once rerun's own route stops keeping the stream.

It uses two private names of rerun-sdk ``CHECKED_RERUN`` (the pin in
pyproject.toml), each at its one use below with what it stands for, both
checked by tests/sinks/test_rerun_private.py, and the functions of rerun's
native module (imported below as ``bindings``), which rerun's own Python calls.
"""

from __future__ import annotations

import rerun as rr
from rerun import bindings

#: The rerun-sdk release this module was checked against (pyproject.toml pins it).
CHECKED_RERUN = "0.41.0"


def send_default_blueprint(rec, blueprint) -> None:
    """``rec.send_blueprint(blueprint, make_active=False, make_default=True)``, its blueprint stream then disconnected.

    Another rerun-sdk than ``CHECKED_RERUN`` gets rerun's own ``send_blueprint``.
    """
    if rr.__version__ != CHECKED_RERUN:
        rec.send_blueprint(blueprint, make_active=False, make_default=True)
        return
    # private 1 of 2: rerun has no public constructor of a Python stream around a native blueprint stream
    blueprint_stream = rr.RecordingStream._from_native(bindings.new_blueprint(
        application_id=rec.get_application_id(), make_default=False, make_thread_default=False, default_enabled=True))
    try:
        blueprint_stream.set_time("blueprint", sequence=0)
        blueprint.to_blueprint()._log_to_stream(blueprint_stream)  # private 2 of 2: rerun.blueprint.Blueprint's logger
        storage = blueprint_stream.memory_recording().storage
        bindings.send_blueprint(storage, make_active=False, make_default=True, recording=rec.to_native())
    finally:
        blueprint_stream.disconnect()


def release() -> None:
    """Free the native side of every RecordingStream no longer referenced.

    Dropping a ``RecordingStream`` only disconnects it: rerun keeps it (two
    threads, its buffers) in a process-wide list until this is called, which
    ``rr.init`` does (with a global recording heli does not want) and heli never calls.
    """
    bindings.flush_and_cleanup_orphaned_recordings()
