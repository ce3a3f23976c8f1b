"""``heli export mlflow PATH``: runs and sweeps into a local MLflow store."""

from __future__ import annotations

import typer

export_app = typer.Typer(help="Export runs to other tools.", no_args_is_help=True, add_completion=False,
                         pretty_exceptions_enable=False)
