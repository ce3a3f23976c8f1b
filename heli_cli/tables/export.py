"""Render a metric table as CSV, Parquet, Markdown, LaTeX or JSON.

Markdown (tabulate) and LaTeX (pandas Styler, booktabs rules) print missing
values as ``--`` and floats with a fixed number of decimals, except magnitudes
from 1e6 up and those that would round to zero (``1e30`` -> ``1.000e+30``,
``2e-7`` -> ``2.000e-07``), which get scientific notation with as many
significant digits (``float_text``). Every name and text cell is escaped
(``heli_cli.sinks.markup``): Markdown ``|`` -> ``\\|``, LaTeX ``rmse_z1_1`` ->
``rmse\\_z1\\_1``, ``&`` -> ``\\&``, ...; a line break inside a cell becomes ``<br>``
(Markdown) or a space (LaTeX), so every row has the header's number of cells. CSV, JSON and
Parquet keep full precision; Parquet reads back equal (``pandas.read_parquet``).
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from heli_cli.sinks.files import atomic_path
from heli_cli.sinks.markup import latex_escape, md_escape

FORMATS = ("csv", "parquet", "md", "latex", "json")
SUFFIXES = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet", ".md": "md", ".markdown": "md",
            ".tex": "latex", ".latex": "latex", ".json": "json"}
EXTENSIONS = {"csv": ".csv", "parquet": ".parquet", "md": ".md", "latex": ".tex", "json": ".json"}
MISSING = "--"


def format_for(path: str | Path | None, fmt: str | None) -> str | None:
    """The explicit format, else the one the file suffix names, else None."""
    if fmt:
        return fmt
    return SUFFIXES.get(Path(path).suffix.lower()) if path else None


def _missing(v) -> bool:
    return v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v))


def _numeric(col: pd.Series) -> bool:
    return pd.api.types.is_numeric_dtype(col) and not pd.api.types.is_bool_dtype(col)


#: From this magnitude up, fixed decimals would print a long row of digits.
LARGE = 1e6


def float_text(v: float, precision: int) -> str:
    """``precision`` decimals; scientific with ``precision`` significant digits if |v| >= LARGE
    or if v is not zero but would print as zero."""
    size = abs(v)
    if math.isfinite(size) and (size >= LARGE or (size and size < 0.5 * 10.0 ** -precision)):
        return f"{v:.{max(precision - 1, 0)}e}"
    return f"{v:.{precision}f}"


def _cell(v, precision: int) -> str:
    if _missing(v):
        return MISSING
    if isinstance(v, float):
        return float_text(v, precision)
    return str(v)


def to_markdown(table: pd.DataFrame, precision: int = 4, right=()) -> str:
    """A pipe table; floats with ``precision`` decimals, missing cells ``--``, numbers (and the columns named in
    ``right``: numbers written as text already) right-aligned, every name and cell escaped (``md_escape``).

    Cells are formatted here rather than by tabulate, which would read a hash such as
    ``1e5a...`` as a number and turn an all-numeric frame's ints into floats.
    """
    from tabulate import tabulate

    columns = [md_escape(c) for c in table.columns]
    cells = [[md_escape(_cell(v, precision)) for v in table[c].astype(object).tolist()] for c in table.columns]
    rows = [list(r) for r in zip(*cells)] if cells else []
    align = ["right" if _numeric(table[c]) or c in right else "left" for c in table.columns]
    return tabulate(rows, headers=columns, tablefmt="pipe", disable_numparse=True, colalign=align or None) + "\n"


def to_latex(table: pd.DataFrame, precision: int = 4, caption: str | None = None) -> str:
    """A booktabs tabular (needs ``\\usepackage{booktabs}``); names, text and caption escaped (``latex_escape``)."""
    def cell(v):
        return float_text(float(v), precision) if pd.api.types.is_float(v) else latex_escape(v)

    styler = (table.style.format(cell, na_rep=MISSING)
              .format_index(latex_escape, axis=1).hide(axis="index"))
    if caption:
        styler = styler.set_caption(latex_escape(caption))
    align = "".join("r" if _numeric(table[c]) else "l" for c in table.columns)
    return styler.to_latex(hrules=True, column_format=align or None)


def to_json(table: pd.DataFrame) -> str:
    """A list of records; missing values are null."""
    return table.to_json(orient="records", indent=2, double_precision=15) + "\n"


#: Rows pandas formats at a time when a CSV goes to a file: its default (~100 000 cells) holds the cell
#: strings of a long sweep's whole table at once; 100 rows at a time hold few of them and give the same bytes.
CSV_CHUNK_ROWS = 100


def render(table: pd.DataFrame, fmt: str, precision: int = 4, units: bool = False) -> str:
    """The table as text in ``fmt`` (not ``parquet``, which is binary).

    ``units``: Markdown and LaTeX headers carry the metrics' units (``rmse_z1_1 [rad]``,
    ``tables.columns.header``); CSV and JSON keep the bare names (they are data).
    """
    if units and fmt in ("md", "latex"):
        from heli_cli.tables.columns import with_units

        table = with_units(table)
    if fmt == "md":
        return to_markdown(table, precision)
    if fmt == "latex":
        return to_latex(table, precision)
    if fmt == "json":
        return to_json(table)
    if fmt == "csv":
        return table.to_csv(index=False)
    raise ValueError(f"format {fmt!r} has no text form; allowed: csv, md, latex, json")


def write(table: pd.DataFrame, path: str | Path, fmt: str, precision: int = 4, key: str = "--out",
          units: bool = False) -> Path:
    """Write atomically (temporary file, then rename) onto ``heli_cli.sinks.files.output_target(path)``:
    a new file or a regular one, through a symlink; raises KeyedError(key, ...) for anything else."""
    path = Path(path)
    with atomic_path(path, key) as tmp:
        if fmt == "parquet":
            table.to_parquet(tmp, index=False)
        elif fmt == "csv":
            table.to_csv(tmp, index=False, chunksize=CSV_CHUNK_ROWS)
        else:
            tmp.write_text(render(table, fmt, precision, units))
    return path
