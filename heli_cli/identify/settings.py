"""What ``heli identify`` is told to hold: ``--fix KEY=VALUE``, ``--free KEY`` and ``--window``, checked."""

from __future__ import annotations

import math

from heli_cli.errors import KeyedError
from heli_cli.identify.fit import DEFAULT_FIXED
from heli_cli.model.plant import NON_NEGATIVE, POSITIVE, PlantParams


def _number(text: str, key: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise KeyedError(key, f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise KeyedError(key, f"must be finite, got {text}")
    return value


def fixed_parameters(fix: list[str], free: list[str], base: PlantParams = PlantParams()) -> dict[str, float]:
    """The held parameters and their values: ``DEFAULT_FIXED`` at ``base``'s values, minus ``free``, plus ``fix``."""
    names = PlantParams.names()
    fixed = {name: float(getattr(base, name)) for name in DEFAULT_FIXED}
    for name in free:
        if name not in names:
            raise KeyedError("--free", f"unknown parameter {name!r}; must be one of {', '.join(names)}")
        if name not in DEFAULT_FIXED:
            raise KeyedError("--free", f"{name} is free already; fixed by default are {', '.join(DEFAULT_FIXED)}")
        fixed.pop(name, None)
    for item in fix:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep:
            raise KeyedError("--fix", f"{item!r} is not KEY=VALUE (e.g. --fix M_o=1.3872)")
        if name not in names:
            raise KeyedError("--fix", f"unknown parameter {name!r}; must be one of {', '.join(names)}")
        value = _number(text.strip(), f"--fix {name}")
        if name in POSITIVE and value <= 0:
            raise KeyedError(f"--fix {name}", f"must be > 0, got {value:g}")
        if name in NON_NEGATIVE and value < 0:
            raise KeyedError(f"--fix {name}", f"must be >= 0, got {value:g}")
        fixed[name] = value
    return fixed


def window_seconds(value: float, dt: float, samples: int) -> float:
    """``--window`` [s] if it holds at least 4 sample steps and fits in the record."""
    if not math.isfinite(value) or value <= 0:
        raise KeyedError("--window", f"must be a positive number of seconds, got {value:g}")
    if value < 4 * dt:
        raise KeyedError("--window", f"must be at least 4 sample times ({4 * dt:g} s), got {value:g}")
    if value > (samples - 1) * dt:
        raise KeyedError("--window", f"must fit in the record ({(samples - 1) * dt:g} s), got {value:g}")
    return value
