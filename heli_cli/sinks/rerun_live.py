"""Job recordings streamed, one after another, to Rerun gRPC servers on 127.0.0.1 (``heli view --live``).

``LiveStream.send(rrd)`` forwards a job's ``recording.rrd`` as it is: its recording
(the job's own recording id, named by its overrides) and its default blueprint (the
sweep's blueprint, ``rerun_layout.blueprint``), through rerun's public
``RecordingStream.log_file_from_path``, to every server it was given. The stream that
carries them has the job's own application and recording id and sends nothing of its
own, so the viewer lists each job once. Every address is on the loopback interface: ``grpc_url`` takes
a port, never a host.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

#: The only interface a live view's servers listen on, and the only one heli connects to.
LOOPBACK = "127.0.0.1"
#: The longest wait for a job's recording to reach the servers [s] (a recording of 20 000 samples takes well under one).
FLUSH_TIMEOUT_S = 20.0


def grpc_url(port: int) -> str:
    """The gRPC address of a Rerun server on ``LOOPBACK``:``port`` (what ``rerun --port`` listens on)."""
    if not isinstance(port, int) or isinstance(port, bool) or not 1 <= port <= 65535:
        raise ValueError(f"port: must be an integer in 1..65535, got {port!r}")
    return f"rerun+http://{LOOPBACK}:{port}/proxy"


def recording_ids(rrd: Path) -> tuple[str, str]:
    """(application id, recording id) of the recording in ``rrd``, a regular file (not a symlink, FIFO or device)."""
    from rerun.chunk import RrdReader

    mode = os.lstat(rrd).st_mode
    if not stat.S_ISREG(mode):
        raise ValueError(f"{rrd}: not a regular file")
    recordings = RrdReader(rrd).recordings()
    if not recordings:
        raise ValueError(f"{rrd}: holds no recording")
    return recordings[0].application_id, recordings[0].recording_id


class LiveStream:
    """Sends job recordings to the Rerun gRPC servers on ``LOOPBACK`` at ``ports``."""

    def __init__(self, ports: list[int]):
        if not ports:
            raise ValueError("ports: at least one server to send to")
        self.urls = [grpc_url(port) for port in ports]
        self.sent = 0  #: recordings flushed to every server

    def send(self, rrd: Path) -> None:
        """Forward the recording and blueprint of ``rrd`` to every server; returns once they are flushed
        (raises after ``FLUSH_TIMEOUT_S``)."""
        import rerun as rr

        from heli_cli.sinks.rerun_private import release

        application_id, recording_id = recording_ids(Path(rrd))
        rec = rr.RecordingStream(application_id, recording_id=recording_id, make_default=False,
                                 make_thread_default=False, send_properties=False)
        try:
            rec.set_sinks(*(rr.GrpcSink(url) for url in self.urls))
            rec.log_file_from_path(Path(rrd))
            rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
        finally:
            rec.disconnect()
            del rec
            release()
        self.sent += 1
