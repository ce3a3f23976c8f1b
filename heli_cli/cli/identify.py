"""``heli identify RECORD --out DIR``: the plant (1)-(7) fitted to a measured record (docs/identify.md)."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer


def identify(
    record: Path = typer.Argument(..., help="The record: CSV or Parquet with t [s], pitch, yaw [rad], u_pitch, u_yaw [V]."),
    out: Path = typer.Option(..., "--out", help="Folder for plant/identified.yaml, identify.json and identify.png "
                                                "(new, empty, or an earlier heli identify output)."),
    validate: Optional[Path] = typer.Option(None, "--validate", metavar="RECORD2",
                                            help="A second record the identified plant is checked on (fit per axis)."),
    fix: Optional[List[str]] = typer.Option(None, "--fix", metavar="KEY=VALUE",
                                            help="Hold a plant parameter at a known value (repeatable). Held by "
                                                 "default at Table 1: M_o, l_o, g_o, J_oyy."),
    free: Optional[List[str]] = typer.Option(None, "--free", metavar="KEY",
                                             help="Fit a parameter held by default (repeatable)."),
    window: float = typer.Option(0.5, "--window", metavar="SECONDS",
                                 help="Length of each window of the output-error simulation [s]."),
) -> None:
    """Fit the plant's parameters to a record (equation error, then output error) and write it as a plant option."""
    import math

    from heli_cli.cli.common import fail
    from heli_cli.errors import KeyedError
    from heli_cli.identify.fit import MAX_EVALUATIONS, output_error, predict
    from heli_cli.identify.record import read_record
    from heli_cli.identify.report import check_out, write
    from heli_cli.identify.settings import fixed_parameters, window_seconds
    from heli_cli.sinks.terminal import count_bar

    try:
        fixed = fixed_parameters(fix or [], free or [])
        check_out(out)
        measured = read_record(record, "RECORD")
        second = read_record(validate, "--validate") if validate is not None else None
        window_s = window_seconds(window, measured.dt, len(measured))
        if second is not None:
            window_seconds(window, second.dt, len(second))
    except KeyedError as exc:
        fail(str(exc))
    with count_bar(MAX_EVALUATIONS, "identify: output error") as advance:
        ident = output_error(measured, fixed, window_s=window_s, progress=advance)
    validation = None
    if second is not None:
        windows, simulated, fit = predict(ident.plant, second, window_s)
        validation = (second, windows, simulated, fit)
    if not all(map(math.isfinite, ident.fit.values())):
        fail(f"the fit failed: the identified plant's simulation of {measured.name} is not finite ({ident.message})", 1)
    try:
        paths = write(out, ident, measured, window_s, validation)
    except KeyedError as exc:
        fail(str(exc))
    fits = f"pitch {ident.fit['pitch']:.1f} %, yaw {ident.fit['yaw']:.1f} % on {measured.name}"
    if validation is not None:
        fits += f"; pitch {validation[3]['pitch']:.1f} %, yaw {validation[3]['yaw']:.1f} % on {second.name}"
    typer.echo(f"plant: {paths['plant']}  (heli run --config-dir {out} plant=identified)")
    typer.echo(f"report: {paths['report']}, figure: {paths['figure']}")
    typer.echo(f"fit: {fits}")
    if ident.not_identifiable:
        typer.echo(f"not identifiable from this record: {', '.join(ident.not_identifiable)} (see {paths['report']})")
