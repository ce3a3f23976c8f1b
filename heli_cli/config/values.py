"""The value checks every config builder shares: pairs, positive numbers, choices.

Each raises ``ConfigError`` naming the key and what is allowed.
"""

from __future__ import annotations

import math

import numpy as np

from heli_cli.errors import ConfigError


def pair(value, key: str, allow_inf: bool = False) -> np.ndarray:
    """Two finite floats (pitch, yaw); ``allow_inf`` lets +-inf through."""
    arr = np.asarray(list(value), dtype=float)
    if arr.shape != (2,):
        raise ConfigError(key, f"needs 2 values (pitch, yaw), got {len(arr)}")
    if np.any(np.isnan(arr)) or (not allow_inf and not np.all(np.isfinite(arr))):
        raise ConfigError(key, f"must be finite, got {list(value)}")
    return arr


def positive(value, key: str, allow_zero: bool = False, allow_inf: bool = False) -> float:
    v = float(value)
    ok = v >= 0 if allow_zero else v > 0
    if not ok or math.isnan(v):
        raise ConfigError(key, f"must be {'>= 0' if allow_zero else '> 0'}, got {value}")
    if math.isinf(v) and not allow_inf:
        raise ConfigError(key, f"must be finite, got {value}")
    return v


def positive_pair(value, key: str, allow_zero: bool = False, allow_inf: bool = False) -> np.ndarray:
    arr = pair(value, key, allow_inf)
    for v in arr:
        positive(v, key, allow_zero, allow_inf)
    return arr


def finite(value, key: str) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(key, f"must be finite, got {value}")
    return v


def choice(value, key: str, allowed) -> str:
    if value not in allowed:
        raise ConfigError(key, f"must be one of {', '.join(allowed)}, got {value!r}")
    return value


def whole_recorded_steps(horizon: float, dt: float, log_every: int) -> None:
    """``sim.T`` must be a whole number of recorded steps (``sim.dt * sim.log_every`` s), or the run would stop at
    the last whole one before T (``SolverSettings.grid``); else ConfigError naming the nearest allowed T values."""
    step = dt * log_every
    steps = math.floor(horizon / step + 1e-9)  # the grid's own rounding
    if horizon / step - steps <= 1e-9:
        return
    below, above = (f"{n * step:.12g}" for n in (steps, steps + 1))
    raise ConfigError("sim.T", f"{horizon:g} s is not a whole number of recorded steps of sim.dt * sim.log_every = "
                               f"{step:.12g} s (the run would end at {below} s); nearest allowed: sim.T={below} or "
                               f"sim.T={above}, or change sim.dt")
