"""Write a finished run as a Rerun recording (``recording.rrd``), in bulk.

Every series goes in one ``send_columns`` call on the ``sim_time`` duration
timeline, never row by row; the entity layout and the default blueprint are
in ``rerun_layout``. Each run has its own ``RecordingStream``, so runs in one
process (tests, sweeps) never mix. The stream is encoded in memory and heli
writes the bytes itself (``write_stream``), to a temporary file renamed when
complete: a full disk then fails at once. Rerun's own file sink (``save``) could
block forever in ``flush`` when its writer thread hit ENOSPC/EFBIG.
The recording is a view of the run; the record of
truth is ``timeseries.parquet`` (an .rrd may not open in another Rerun version).

rerun is imported inside the functions: it is slow to import, and only a recording needs it.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np

from heli_cli.overrides import label
from heli_cli.sinks import no_pandas
from heli_cli.sinks import rerun_layout as layout
from heli_cli.sinks.files import atomic_path
from heli_cli.sinks.run_folder import RECORDING

FLUSH_TIMEOUT_S = 120.0  #: bound on encoding a stream in memory (no I/O, so a wide margin)


recording_name = label  #: a recording's display name: ``['case="2"']`` -> ``case=2``


def recording_id(overrides: list[str] | tuple[str, ...]) -> str:
    """A unique recording id that starts with the name: viewers show it where the name is not loaded yet."""
    import uuid

    readable = re.sub(r"[^A-Za-z0-9._=,+-]+", "_", recording_name(overrides))[:80]
    return f"{readable}_{uuid.uuid4().hex[:8]}"


def metrics_markdown(metrics: dict) -> str:
    """The metrics as a two-column markdown table (NaN shown as ``nan``)."""
    from heli_cli.sinks.markup import md_table

    rows = [[key, f"{value:.6g}" if isinstance(value, float) and math.isfinite(value) else str(value)]
            for key, value in metrics.items()]
    return md_table(["metric", "value"], rows) + "\n"


def _line_style(rr, name: str, color, width: float):
    return rr.SeriesLines(colors=[color], names=[name], widths=[width])


def send_trajectory(rec, traj, limits: tuple | None = None) -> None:
    """Send every series of ``traj`` (and the constant limit lines) to ``rec``, one bulk call each."""
    import rerun as rr

    t = np.asarray(traj.t, dtype=float)
    time = [rr.TimeColumn(layout.TIMELINE, duration=t)]
    for s in layout.SERIES:
        values = traj[s.signal] if s.column is None else traj[s.signal][:, s.column]
        values = np.ascontiguousarray(values, dtype=float) * s.scale
        rec.log(s.path, _line_style(rr, s.name, s.color, s.width), static=True)
        rec.send_columns(s.path, indexes=time, columns=rr.Scalars.columns(scalars=values))
    for s in layout.MEASURED_SERIES if "x1_meas" in traj.signals else ():
        rec.log(s.path, _line_style(rr, s.name, s.color, s.width), static=True)
        rec.send_columns(s.path, indexes=time, columns=rr.Scalars.columns(
            scalars=np.ascontiguousarray(traj[s.signal][:, s.column], dtype=float)))
    # A constant needs two samples: the first and the last time of the run.
    ends = [rr.TimeColumn(layout.TIMELINE, duration=t[[0, -1]] if t.size else np.zeros(2))]
    lines = list(layout.XI_LINES)
    if limits is not None:
        lines += layout.limit_lines(*limits)
    for path, name, color, value in lines:
        rec.log(path, _line_style(rr, name, color, 1.0), static=True)
        rec.send_columns(path, indexes=ends, columns=rr.Scalars.columns(scalars=np.full(2, value)))


def send_metadata(rec, overrides: list[str], config_yaml: str, metrics: dict) -> None:
    """Static text documents: overrides, metrics (markdown table), config (YAML); plus recording properties."""
    import rerun as rr

    shown = recording_name(overrides)
    command = "heli run " + shown if overrides else "heli run (defaults)"
    rec.log(layout.META_OVERRIDES, rr.TextDocument(command, media_type="text/plain"), static=True)
    rec.log(layout.META_METRICS, rr.TextDocument(metrics_markdown(metrics), media_type="text/markdown"), static=True)
    rec.log(layout.META_CONFIG, rr.TextDocument(config_yaml, media_type="text/plain"), static=True)
    rec.send_property("heli", rr.AnyValues(name=shown, overrides=json.dumps(list(overrides)),
                                           status=str(metrics.get("status", "")), t_end=float(metrics.get("t_end", math.nan))))


def send_bands(rec, bands: dict) -> None:
    """Monte Carlo percentile bands under ``/mc_bands/<signal>/<axis>/p5|p50|p95``, one bulk call each."""
    import rerun as rr

    t = np.asarray(bands["t"], dtype=float)
    time = [rr.TimeColumn(layout.TIMELINE, duration=t)]
    shades = {"p5": (160, 160, 160), "p50": (60, 60, 60), "p95": (160, 160, 160)}
    units = {"x1": "rad", "z1": "rad", "u": "V"}
    for signal, unit in units.items():
        for axis, i, _, _ in layout.AXES:
            for q, color in shades.items():
                path = f"{layout.MC_BANDS}/{signal}/{axis}/{q}"
                rec.log(path, _line_style(rr, f"{signal} {axis} {q} over scenarios [{unit}]", color, 1.0), static=True)
                rec.send_columns(path, indexes=time, columns=rr.Scalars.columns(scalars=np.ascontiguousarray(bands[signal][q][:, i])))


def write_recording(target: str | Path, traj, *, overrides: list[str], config_yaml: str = "", metrics: dict | None = None,
                    limits: tuple | None = None, bands: dict | None = None) -> Path:
    """Write ``target`` (an .rrd) with the run's series, metadata and default blueprint.

    ``limits`` = (low, high) per channel [V] draws the saturation limits of
    eq. (9) and fixes the y range of the applied-input panel; None when the
    plant input is not saturated. The bytes come from ``encode_recording``, in
    the worker started at ``heli run``'s start when there is one
    (``recording_worker``: it has imported rerun meanwhile), else here; heli
    writes them itself, atomically.
    """
    from heli_cli.sinks import recording_worker

    recording = dict(traj=traj, overrides=list(overrides), config_yaml=config_yaml, metrics=metrics, limits=limits,
                     bands=bands)
    data = recording_worker.encoded(encode_recording, recording)
    if data is None:
        data = encode_recording(**recording)
    return _write_bytes(Path(target), data)


def encode_recording(traj, *, overrides: list[str], config_yaml: str = "", metrics: dict | None = None,
                     limits: tuple | None = None, bands: dict | None = None) -> bytes:
    """The bytes of ``write_recording``'s file (no I/O)."""
    def send(rec):
        rec.send_recording_name(recording_name(overrides) + (" (Monte Carlo: worst case and bands)" if bands else ""))
        send_metadata(rec, overrides, config_yaml, metrics or {})
        send_trajectory(rec, traj, limits)
        if bands is not None:
            send_bands(rec, bands)

    with no_pandas.without_pandas():
        return encode_stream(layout.APPLICATION_ID, recording_id(overrides),
                             default_blueprint(limits, bands=bands is not None, measured="x1_meas" in traj.signals), send)


#: The default blueprints built in this process, by (limits, bands, measured); a few at most.
_BLUEPRINTS: dict = {}
_BLUEPRINTS_MAX = 16


def default_blueprint(limits: tuple | None, bands: bool, measured: bool):
    """``rerun_layout.blueprint(limits, bands, measured)``, built once per process for each set of arguments.

    Rerun 0.41 keeps native memory for every blueprint object it logs (~12 KB
    for this one: its views' fresh ids), for the life of the process: a new
    blueprint per recording would make a sweep's memory grow with its length. The same
    object logged again costs nothing more, and gives the same file content apart
    from those ids (random either way). ``tests/sinks/test_sweep_memory.py`` checks it.
    """
    key = (None if limits is None else tuple(tuple(float(v) for v in side) for side in limits), bool(bands), bool(measured))
    found = _BLUEPRINTS.get(key)
    if found is None:
        if len(_BLUEPRINTS) >= _BLUEPRINTS_MAX:  # many distinct saturation limits in one process: bounded all the same
            _BLUEPRINTS.clear()
        found = _BLUEPRINTS[key] = layout.blueprint(limits, bands=bands, measured=measured)
    return found


def write_stream(target: Path, application_id: str, rec_id: str, default_blueprint, send) -> Path:
    """Write ``target`` (an .rrd): ``send(rec)`` logs into a new in-memory stream (``encode_stream``), written atomically."""
    return _write_bytes(target, encode_stream(application_id, rec_id, default_blueprint, send))


def _write_bytes(target: Path, data: bytes) -> Path:
    """One ``write`` by heli into a temporary file renamed onto ``target``: an ENOSPC/EFBIG raises ``OSError`` at once
    and the temporary file is removed."""
    with atomic_path(target) as tmp:
        tmp.write_bytes(data)
    return target


def encode_stream(application_id: str, rec_id: str, default_blueprint, send) -> bytes:
    """The bytes of an .rrd: ``send(rec)`` logs into a new in-memory stream.

    The same file content as ``rec.save(target, default_blueprint)`` (the
    blueprint is the application's default, not forced active; the file ends
    with Rerun's footer), without Rerun's file sink. Every native stream is
    released afterwards (``release``), so a sweep's memory does not grow with
    its length.
    """
    import rerun as rr

    from heli_cli.sinks.rerun_private import release, send_default_blueprint

    rec = rr.RecordingStream(application_id, recording_id=rec_id, make_default=False, make_thread_default=False)
    stream = None
    try:
        stream = rec.binary_stream()
        send_default_blueprint(rec, default_blueprint)
        send(rec)
        data = stream.read(flush=True, flush_timeout_sec=FLUSH_TIMEOUT_S)
    finally:
        rec.disconnect()
        del rec, stream
        release()
    if not data:
        raise RuntimeError("rerun encoded no data (is rerun disabled by RERUN=off?)")
    return data


def decimate(traj, max_points: int):
    """Every k-th sample (and the last), k = ceil(n / max_points): views, no copy of the full record."""
    from heli_cli.sim.trajectory import Trajectory

    n = traj.t.size
    if n <= max_points:
        return traj
    step = -(-n // max_points)
    keep = np.r_[np.arange(0, n - 1, step), n - 1]
    return Trajectory(traj.t[keep], {k: v[keep] for k, v in traj.signals.items()}, traj.status, traj.t_end, traj.message)


def write_run_recording(settings, saturation, run_dir: Path, traj, overrides: list[str], metrics: dict,
                        bands: dict | None = None) -> Path:
    """The job's hook: ``run_dir/recording.rrd`` from a finished run.

    ``settings`` is the plan's ``RecordingSettings`` (``max_points``, the config
    text), ``saturation`` the loop's input limits (None: off). For a Monte Carlo
    study ``traj`` is the worst scenario and ``bands`` the percentile bands over
    all scenarios (not one line per scenario).
    """
    limits = None if saturation is None else ([float(v) for v in saturation.low], [float(v) for v in saturation.high])
    return write_recording(Path(run_dir) / RECORDING, decimate(traj, settings.max_points), overrides=list(overrides),
                           config_yaml=settings.config_yaml, metrics=metrics, limits=limits, bands=bands)
