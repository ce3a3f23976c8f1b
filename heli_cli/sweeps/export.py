"""Render a metric table as CSV, Parquet, Markdown, LaTeX or JSON.

Markdown (tabulate) and LaTeX (pandas Styler, booktabs rules) print missing
values as ``--`` and floats with a fixed number of decimals; LaTeX escapes
column names and text (``rmse_z1_1`` -> ``rmse\\_z1\\_1``). CSV, JSON and
Parquet keep full precision; Parquet reads back equal (``pandas.read_parquet``).
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from heli_cli.sinks.files import atomic_path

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


def _objects(table: pd.DataFrame) -> pd.DataFrame:
    """Object cells with None for every missing value (NaN, NA, None), numbers as numbers."""
    def cell(v):
        if v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v)):
            return None
        return v.item() if hasattr(v, "item") else v
    return pd.DataFrame({c: [cell(v) for v in table[c].tolist()] for c in table.columns}, columns=table.columns)


def to_markdown(table: pd.DataFrame, precision: int = 4) -> str:
    """A pipe table; missing cells read ``--``."""
    return _objects(table).to_markdown(index=False, missingval=MISSING, floatfmt=f".{precision}f", disable_numparse=False) + "\n"


def to_latex(table: pd.DataFrame, precision: int = 4, caption: str | None = None) -> str:
    """A booktabs tabular (needs ``\\usepackage{booktabs}``); names and text escaped."""
    styler = (table.style.format(escape="latex", na_rep=MISSING, precision=precision)
              .format_index(escape="latex", axis=1).hide(axis="index"))
    if caption:
        styler = styler.set_caption(caption)
    align = "".join("r" if pd.api.types.is_numeric_dtype(table[c]) and not pd.api.types.is_bool_dtype(table[c]) else "l"
                    for c in table.columns)
    return styler.to_latex(hrules=True, column_format=align or None)


def to_json(table: pd.DataFrame) -> str:
    """A list of records; missing values are null."""
    return table.to_json(orient="records", indent=2, double_precision=15) + "\n"


def to_csv(table: pd.DataFrame) -> str:
    return table.to_csv(index=False)


def render(table: pd.DataFrame, fmt: str, precision: int = 4) -> str:
    """The table as text in ``fmt`` (not ``parquet``, which is binary)."""
    if fmt == "md":
        return to_markdown(table, precision)
    if fmt == "latex":
        return to_latex(table, precision)
    if fmt == "json":
        return to_json(table)
    if fmt == "csv":
        return to_csv(table)
    raise ValueError(f"format {fmt!r} has no text form; allowed: csv, md, latex, json")


def write(table: pd.DataFrame, path: str | Path, fmt: str, precision: int = 4) -> Path:
    """Write atomically (temporary file, then rename)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        if fmt == "parquet":
            table.to_parquet(tmp, index=False)
        else:
            tmp.write_text(render(table, fmt, precision))
    return path
