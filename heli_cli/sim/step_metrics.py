"""Envelope, barrier and saturation metrics from every integration step, not the output grid.

Every step's sample is reduced: at step start ``t_k = k dt`` the envelope
margins ``x1 - lower`` and ``upper - x1`` [rad], the barrier variable ``xi`` of
(23) [-] and the controller output ``u0`` [V] (see ``STEP_COLUMNS``), then the
run's last recorded state. The numpy path (the reference) hands blocks of
samples to a ``StepReducer``; the compiled kernel reduces each sample as it
makes it (``compiled.reduce_sample``, the same arithmetic on one row) into the
reducer's state as one float vector (``StepReducer.running``, layout
``RUNNING_FIELDS``) and hands it back (``StepReducer.load``); the run's last
state is then fed here as on the numpy path. Both keep running sums and
extremes, so memory does not grow with the horizon.

Resolution, at step ``dt`` (1 ms by default):

- ``time_outside`` [s], ``saturated_fraction`` [-], ``last_saturated`` [s]: the
  margin (envelope: ``min(x1 - lower, upper - x1)``; saturation:
  ``min(high - u0, u0 - low)``) is interpolated linearly within each step and
  every crossing is placed where it meets 0, so the error is of order
  ``dt^2`` times the margin's curvature over its slope, well under 1 ms;
- ``violations`` [-]: the number of excursions seen at the steps; one that
  begins and ends between two steps (shorter than dt) is not counted;
- ``min_margin_lower``/``upper`` [rad], ``max_abs_xi`` [-]: extremes over the
  step samples (the true extreme between two steps may exceed them by
  ``O(dt^2)``);
- ``barrier_crossing_time`` [s]: |xi| interpolated linearly over the last step
  to where it meets 1; ``barrier_crossing_axis`` (1 pitch, 2 yaw) and ``_side``
  (-1 lower: xi <= -1, +1 upper: xi >= 1) say where (``compute_metrics`` gives numbers).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Columns of a step sample row.
STEP_COLUMNS = ("margin_lower_1", "margin_lower_2", "margin_upper_1", "margin_upper_2", "xi_1", "xi_2", "u0_1", "u0_2")
AXIS_NAMES = ("pitch", "yaw")
#: The reducer's state as one float vector (``StepReducer.running``): (name, length), in order.
#: Flags are 0.0/1.0, counts are whole floats (exact below 2^53).
RUNNING_FIELDS = (("saturate", 1), ("low", 2), ("high", 2), ("t0", 1), ("has_prev", 1), ("prev_t", 1), ("prev", 8),
                  ("has_before", 1), ("before_t", 1), ("before", 8), ("outside_steps", 2), ("outside_part", 2),
                  ("saturated_steps", 2), ("saturated_part", 2), ("violations", 2), ("min_lower", 2),
                  ("min_upper", 2), ("max_xi", 2), ("last_sat", 2), ("last_sat_now", 2))


def _offsets(fields) -> tuple[dict[str, int], int]:
    out, at = {}, 0
    for name, size in fields:
        out[name] = at
        at += size
    return out, at


#: Where each field of RUNNING_FIELDS starts, and the vector's length.
RUNNING_OFFSETS, RUNNING_SIZE = _offsets(RUNNING_FIELDS)


def step_samples(loop, t: np.ndarray, states: np.ndarray) -> np.ndarray:
    """Step sample rows (n, 8), columns STEP_COLUMNS, at times t (n,) and closed-loop states (n, S)."""
    x1, x2, W, Dhat = loop.unpack(states)
    terms = loop.controller.evaluate(x1, x2, W, Dhat, loop.reference.evaluate(t), loop.envelope.evaluate(t))
    lower, upper, _, _ = loop.envelope.evaluate(t)
    return np.concatenate([x1 - lower, upper - x1, terms.xi, terms.u0], axis=-1)


def trajectory_rows(traj) -> np.ndarray:
    """Step sample rows of a Trajectory's recorded rows (the run's last state comes from here)."""
    return np.concatenate([traj["x1"] - traj["lower"], traj["upper"] - traj["x1"], traj["xi"], traj["u0"]], axis=-1)


def _fraction(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Where in a step (0..1) the margin, linear from a to b, meets 0 (0.5 if that is undefined)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        f = a / (a - b)
    return np.where(np.isfinite(f), np.clip(f, 0.0, 1.0), 0.5)


def _interval_time(g: np.ndarray, out: np.ndarray, dt: np.ndarray, full: np.ndarray, part: np.ndarray) -> None:
    """Per axis, time with ``out`` true over consecutive samples, crossings located where g = 0 (linear).

    Adds the number of whole steps spent out to ``full`` and the crossing steps' parts [s] to ``part``,
    one by one in time order, so the sums do not depend on how the run was cut into chunks.
    """
    if not out.any():
        return
    oa, ob = out[:-1], out[1:]
    full += np.sum(oa & ob, axis=0)
    k, i = np.nonzero(oa != ob)  # the few steps with a crossing, in time order
    if k.size:
        f = _fraction(g[k, i], g[k + 1, i])
        np.add.at(part, i, np.where(oa[k, i], f, 1.0 - f) * dt[k])


def _exits(t: np.ndarray, g: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Per axis, the latest time an ``out`` episode ended within a step (-inf if none)."""
    last = np.full(out.shape[1], -np.inf)
    k, i = np.nonzero(out[:-1] & ~out[1:])
    if k.size:
        when = t[k] + _fraction(g[k, i], g[k + 1, i]) * (t[k + 1] - t[k])
        np.maximum.at(last, i, when)
    return last


@dataclass
class StepMetrics:
    """The reduced step metrics of one run (per-axis arrays of 2)."""

    time_outside: np.ndarray
    violations: np.ndarray
    min_margin_lower: np.ndarray
    min_margin_upper: np.ndarray
    max_abs_xi: np.ndarray
    saturated_time: np.ndarray
    last_saturated: np.ndarray
    span: float
    dt: float
    crossing: tuple[float, str, str] | None  # (time [s], axis, side) of |xi| reaching 1 in the last step


class StepReducer:
    """Running reduction of step samples, fed in time order chunk by chunk (``add``), then ``result``."""

    def __init__(self, dt: float, low=None, high=None):
        self.dt = dt
        self.low = None if low is None else np.asarray(low, float)
        self.high = None if high is None else np.asarray(high, float)
        self.t0 = None
        self.prev = None  # (t, row) of the last sample fed
        self.before = None  # (t, row) of the one before it
        self.outside_steps = np.zeros(2, dtype=np.int64)  # whole steps outside the envelope
        self.outside_part = np.zeros(2)  # [s] in the steps where it crossed a bound
        self.saturated_steps = np.zeros(2, dtype=np.int64)
        self.saturated_part = np.zeros(2)
        self.violations = np.zeros(2, dtype=np.int64)
        self.min_lower = np.full(2, np.inf)
        self.min_upper = np.full(2, np.inf)
        self.max_xi = np.full(2, -np.inf)
        self.last_sat = np.full(2, -np.inf)
        self._last_sat_now = np.zeros(2, dtype=bool)

    def _sat_margin(self, u0: np.ndarray) -> np.ndarray:
        if self.low is None:
            return np.full(u0.shape, np.inf)
        return np.minimum(self.high - u0, u0 - self.low)

    def add(self, t: np.ndarray, rows: np.ndarray) -> None:
        """Samples at increasing times t (n,) [s], rows (n, 8) as STEP_COLUMNS, after those fed before."""
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            return
        if self.prev is not None:
            if t[0] <= self.prev[0]:  # the same instant fed twice (a recorded last state): keep the first
                t, rows = t[1:], rows[1:]
                if t.size == 0:
                    return
            tt = np.concatenate([[self.prev[0]], t])
            rr = np.vstack([self.prev[1], rows])
        else:
            self.t0 = float(t[0])
            tt, rr = t, rows
        env = np.minimum(rr[:, 0:2], rr[:, 2:4])
        out = env <= 0  # on or outside a bound
        sat_g = self._sat_margin(rr[:, 6:8])
        sat = sat_g < 0
        if self.prev is None:
            self.violations += out[0]
        dt = np.diff(tt)
        _interval_time(env, out, dt, self.outside_steps, self.outside_part)
        _interval_time(sat_g, sat, dt, self.saturated_steps, self.saturated_part)
        self.violations += np.sum(out[1:] & ~out[:-1], axis=0)
        self.last_sat = np.maximum(self.last_sat, _exits(tt, sat_g, sat))
        self.min_lower = np.minimum(self.min_lower, np.min(rows[:, 0:2], axis=0))
        self.min_upper = np.minimum(self.min_upper, np.min(rows[:, 2:4], axis=0))
        self.max_xi = np.maximum(self.max_xi, np.max(np.abs(rows[:, 4:6]), axis=0))
        self.before = (tt[-2], rr[-2]) if tt.size > 1 else self.prev
        self.prev = (float(tt[-1]), rr[-1].copy())
        self._last_sat_now = sat[-1]

    def _crossing(self) -> tuple[float, str, str] | None:
        t1, r1 = self.prev
        xi1 = np.abs(r1[4:6])
        axes = np.nonzero(xi1 >= 1.0)[0]
        if axes.size == 0:
            return None
        if self.before is None:
            times = np.full(axes.size, t1)
        else:
            t0, r0 = self.before
            xi0 = np.abs(r0[4:6])[axes]
            with np.errstate(divide="ignore", invalid="ignore"):
                f = np.clip((1.0 - xi0) / (xi1[axes] - xi0), 0.0, 1.0)
            times = t0 + np.where(np.isfinite(f), f, 1.0) * (t1 - t0)
        k = int(np.argmin(times))
        i = int(axes[k])
        return float(times[k]), AXIS_NAMES[i], "upper" if r1[4 + i] > 0 else "lower"

    def result(self) -> StepMetrics:
        last = np.where(self._last_sat_now, self.prev[0], self.last_sat)
        return StepMetrics(self.outside_steps * self.dt + self.outside_part, self.violations.copy(), self.min_lower.copy(),
                           self.min_upper.copy(), self.max_xi.copy(), self.saturated_steps * self.dt + self.saturated_part, np.where(np.isfinite(last), last, np.nan),
                           self.prev[0] - self.t0, self.dt, self._crossing())

    def running(self) -> np.ndarray:
        """The reducer's state as a float vector (layout RUNNING_FIELDS), for ``compiled.reduce_sample``."""
        v = np.zeros(RUNNING_SIZE)

        def put(name, value):
            at = RUNNING_OFFSETS[name]
            value = np.atleast_1d(np.asarray(value, dtype=float))
            v[at:at + value.size] = value

        put("saturate", self.low is not None)
        if self.low is not None:
            put("low", self.low)
            put("high", self.high)
        put("t0", np.nan if self.t0 is None else self.t0)
        for name, sample in (("prev", self.prev), ("before", self.before)):
            put(f"has_{name}", sample is not None)
            if sample is not None:
                put(f"{name}_t", sample[0])
                put(name, sample[1])
        for name, value in (("outside_steps", self.outside_steps), ("outside_part", self.outside_part),
                            ("saturated_steps", self.saturated_steps), ("saturated_part", self.saturated_part),
                            ("violations", self.violations), ("min_lower", self.min_lower),
                            ("min_upper", self.min_upper), ("max_xi", self.max_xi), ("last_sat", self.last_sat),
                            ("last_sat_now", self._last_sat_now)):
            put(name, value)
        return v

    def load(self, v: np.ndarray) -> None:
        """Take the state ``running`` gave, after ``compiled.reduce_sample`` fed it more samples."""
        def get(name, size=2):
            at = RUNNING_OFFSETS[name]
            return v[at:at + size].copy()

        if v[RUNNING_OFFSETS["has_prev"]]:
            self.t0 = float(v[RUNNING_OFFSETS["t0"]])
            self.prev = (float(v[RUNNING_OFFSETS["prev_t"]]), get("prev", len(STEP_COLUMNS)))
        if v[RUNNING_OFFSETS["has_before"]]:
            self.before = (float(v[RUNNING_OFFSETS["before_t"]]), get("before", len(STEP_COLUMNS)))
        for name in ("outside_steps", "saturated_steps", "violations"):
            setattr(self, name, get(name).astype(np.int64))
        self.outside_part, self.saturated_part = get("outside_part"), get("saturated_part")
        self.min_lower, self.min_upper, self.max_xi = get("min_lower"), get("min_upper"), get("max_xi")
        self.last_sat, self._last_sat_now = get("last_sat"), get("last_sat_now") != 0.0


def reducer_for(loop, dt: float) -> StepReducer:
    """A StepReducer with the loop's saturation limits (none: never saturated)."""
    sat = loop.saturation
    return StepReducer(dt) if sat is None else StepReducer(dt, sat.low, sat.high)


def finish(reducer: StepReducer, traj) -> None:
    """Feed the run's last recorded state (when it is the stopping or final state) and attach the result.

    ``traj.info["step_metrics"]`` is read by ``compute_metrics``.
    """
    if traj.t.size and np.isclose(traj.t[-1], traj.t_end, rtol=0, atol=1e-9) and (reducer.prev is None or traj.t_end > reducer.prev[0] + 1e-12):
        reducer.add(np.array([traj.t_end]), trajectory_rows(traj)[-1:])
    if reducer.prev is not None:
        traj.info["step_metrics"] = reducer.result()
