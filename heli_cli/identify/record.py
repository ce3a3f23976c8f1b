"""A measured record: encoder angles and applied voltages at a constant sample time, read and checked.

Columns (CSV or Parquet): ``t`` [s], ``pitch``, ``yaw`` [rad], ``u_pitch``,
``u_yaw`` [V]; optional ``pitch_rate``, ``yaw_rate`` [rad/s]. Every problem is
one ``KeyedError`` naming the record and what is wrong with it.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from heli_cli.errors import KeyedError
from heli_cli.sinks.safe_read import Unreadable, open_binary, read_text

#: The columns every record needs, in this order: time, angles, voltages.
COLUMNS = ("t", "pitch", "yaw", "u_pitch", "u_yaw")
#: Optional measured rates.
RATE_COLUMNS = ("pitch_rate", "yaw_rate")
#: The most bytes heli reads of a record (a 1 kHz record of an hour is about 200 MB of CSV).
RECORD_BYTES = 1 << 30
#: The fewest samples a record may have: enough for the derivative filter and a few windows.
MIN_SAMPLES = 100
#: The most samples a record may have: the fit holds a Jacobian of about 20 numbers per sample and axis.
MAX_SAMPLES = 200_000
#: How far one sample step may differ from the median step, relative to it.
STEP_TOLERANCE = 1e-3


@dataclass(frozen=True)
class Record:
    """A checked record: ``t`` (n,) [s], ``angles`` (n, 2) [rad], ``voltages`` (n, 2) [V], ``rates`` (n, 2) or None."""

    name: str
    t: np.ndarray
    angles: np.ndarray
    voltages: np.ndarray
    rates: np.ndarray | None

    @property
    def dt(self) -> float:
        """The sample time [s]."""
        return float((self.t[-1] - self.t[0]) / (len(self.t) - 1))

    def __len__(self) -> int:
        return len(self.t)


def _frame(path: Path, key: str):
    import pandas as pd

    try:
        if path.suffix.lower() in (".parquet", ".pq"):
            with open_binary(path) as file:
                size = os.fstat(file.fileno()).st_size
                if size > RECORD_BYTES:
                    raise KeyedError(key, f"{path.name}: {size} bytes, more than the {RECORD_BYTES} heli reads")
                return pd.read_parquet(file)
        return pd.read_csv(io.StringIO(read_text(path, RECORD_BYTES)))
    except FileNotFoundError:
        raise KeyedError(key, f"{path}: no such file") from None
    except Unreadable as exc:
        raise KeyedError(key, str(exc)) from None
    except (ValueError, OSError) as exc:  # a malformed CSV or Parquet file
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise KeyedError(key, f"{path.name}: not a readable record ({reason})") from None


def read_record(path: str | os.PathLike, key: str = "RECORD") -> Record:
    """The record at ``path`` (``.csv``, or ``.parquet``/``.pq``), checked by ``check_record``."""
    path = Path(path)
    return check_record(_frame(path, key), path.name, key)


def check_record(frame, name: str, key: str = "RECORD") -> Record:
    """A ``Record`` from a DataFrame; ``KeyedError`` for a missing column, a non-number, NaN/inf,
    a time that does not increase, an uneven sample time, too few or too many samples."""
    def bad(message: str) -> KeyedError:
        return KeyedError(key, f"{name}: {message}")

    missing = [c for c in COLUMNS if c not in frame.columns]
    if missing:
        raise bad(f"missing column(s) {', '.join(missing)}; a record needs {', '.join(COLUMNS)} "
                  f"(optional {', '.join(RATE_COLUMNS)})")
    rate_columns = [c for c in RATE_COLUMNS if c in frame.columns]
    if len(rate_columns) == 1:
        raise bad(f"has {rate_columns[0]} without {({*RATE_COLUMNS} - {*rate_columns}).pop()}; give both rates or neither")
    values = {}
    for column in (*COLUMNS, *rate_columns):
        try:
            data = np.asarray(frame[column], dtype=float)
        except (TypeError, ValueError):
            raise bad(f"column {column} holds values that are not numbers") from None
        bad_rows = np.flatnonzero(~np.isfinite(data))
        if bad_rows.size:
            raise bad(f"column {column} has NaN or inf at row {bad_rows[0] + 1} ({bad_rows.size} row(s) in all)")
        values[column] = data
    n = len(values["t"])
    if n < MIN_SAMPLES:
        raise bad(f"{n} samples; at least {MIN_SAMPLES} are needed")
    if n > MAX_SAMPLES:
        raise bad(f"{n} samples, more than the {MAX_SAMPLES} heli identify fits; cut the record or decimate it")
    step = np.diff(values["t"])
    back = np.flatnonzero(step <= 0)
    if back.size:
        i = back[0] + 1
        raise bad(f"time column t does not increase at row {i + 1} (t = {values['t'][i]:g} s after {values['t'][i - 1]:g} s)")
    median = float(np.median(step))
    uneven = np.flatnonzero(np.abs(step - median) > STEP_TOLERANCE * median)
    if uneven.size:
        i = uneven[0]
        raise bad(f"uneven sample time: the step before row {i + 2} is {step[i]:.6g} s, the median step "
                  f"{median:.6g} s (allowed: within {STEP_TOLERANCE:.1%})")
    rates = np.column_stack([values[c] for c in RATE_COLUMNS]) if rate_columns else None
    return Record(name, values["t"], np.column_stack([values["pitch"], values["yaw"]]),
                  np.column_stack([values["u_pitch"], values["u_yaw"]]), rates)
