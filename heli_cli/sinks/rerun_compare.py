"""A comparison recording: several runs overlaid in the same Figure 2 panels.

Rerun shows one recording at a time, so a sweep opened as N recordings cannot
be overlaid. This writes one extra recording in which every run is an entity
under each panel (``/compare/<panel>/<axis>/run<k>``), named in the legend by its
overrides, with the envelope and reference of the first run drawn once. The
series come from each run's ``timeseries.parquet`` (the record of truth).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from heli_cli.sinks import rerun_layout as layout
from heli_cli.sinks.rerun_sink import write_stream

PALETTE = ((31, 119, 180), (44, 160, 44), (148, 103, 189), (255, 127, 14), (140, 86, 75), (227, 119, 194),
           (23, 190, 207), (188, 189, 34), (127, 127, 127))

#: (panel, signal, column, label, unit) of the overlaid series.
PANELS = tuple(
    [("tracking", "x1", i, f"{axis}", "rad") for axis, i, _, _ in layout.AXES]
    + [("error", "z1", i, f"{axis}", "rad") for axis, i, _, _ in layout.AXES]
    + [("u0", "u0", i, ch, "V") for ch, i in layout.CHANNELS]
    + [("u", "u", i, ch, "V") for ch, i in layout.CHANNELS]
)


def comparison_blueprint():
    import rerun.blueprint as rrb

    def view(name, path):
        return rrb.TimeSeriesView(origin="/", contents=[f"{path}/**"], name=name,
                                  plot_legend=rrb.PlotLegend(corner="RightBottom", visible=True))

    columns = []
    for panel, title, unit in (("tracking", "(a) x1", "rad"), ("error", "(b) z1", "rad"), ("u0", "(c) u0", "V"), ("u", "(d) u", "V")):
        members = [label for p, _, _, label, _ in PANELS if p == panel]
        columns.append(rrb.Vertical(*(view(f"{title} {m} [{unit}]", f"/compare/{panel}/{m}") for m in members), name=title))
    time_panel = rrb.TimePanel(timeline=layout.TIMELINE, state="expanded", play_state="following")
    return rrb.Blueprint(rrb.Horizontal(*columns, name="comparison"), time_panel, collapse_panels=False)


def write_comparison(target: Path, runs: list[tuple[str, object]]) -> Path:
    """Write ``target`` overlaying ``runs`` = [(name, Trajectory), ...] in the Figure 2 panels."""
    import rerun as rr

    def send(rec):
        rec.send_recording_name(f"comparison of {len(runs)} runs")
        for k, (name, traj) in enumerate(runs):
            time = [rr.TimeColumn(layout.TIMELINE, duration=np.asarray(traj.t, dtype=float))]
            color = PALETTE[k % len(PALETTE)]
            for panel, signal, col, label, unit in PANELS:
                path = f"/compare/{panel}/{label}/run{k}"
                rec.log(path, rr.SeriesLines(colors=[color], names=[f"{name} [{unit}]"], widths=[1.5]), static=True)
                rec.send_columns(path, indexes=time, columns=rr.Scalars.columns(scalars=np.ascontiguousarray(traj[signal][:, col])))
        if runs:
            _, first = runs[0]
            time = [rr.TimeColumn(layout.TIMELINE, duration=np.asarray(first.t, dtype=float))]
            for axis, i, _, _ in layout.AXES:
                for signal, label, color in (("xd", "reference", (255, 127, 14)), ("lower", "lower bound", (214, 39, 40)),
                                             ("upper", "upper bound", (214, 39, 40))):
                    path = f"/compare/tracking/{axis}/{signal}"
                    rec.log(path, rr.SeriesLines(colors=[color], names=[f"{label} (first run) [rad]"], widths=[1.0]), static=True)
                    rec.send_columns(path, indexes=time, columns=rr.Scalars.columns(scalars=np.ascontiguousarray(first[signal][:, i])))

    return write_stream(Path(target), layout.APPLICATION_ID + "_compare", f"comparison_{len(runs)}_runs",
                        comparison_blueprint(), send)
