"""Run metrics, pure functions of a ``Trajectory``; each gives its formula and unit.

Integrals use the trapezoidal rule over the recorded time grid. Per-axis
metrics carry the suffix ``_1`` (pitch, V_p) or ``_2`` (yaw, V_y). A metric
that is not defined for a run (e.g. a settling time that never happened) is NaN.

The envelope, barrier and saturation metrics (``time_outside``, ``violations``,
``min_margin_*``, ``max_abs_xi``, ``saturated_fraction``, ``last_saturated``,
``barrier_crossing_time``, ``_axis`` (1 pitch, 2 yaw), ``_side`` (-1 lower,
+1 upper), NaN unless ``barrier_crossed``) come from every integration step when the integrator
left them in ``traj.info["step_metrics"]`` (both RK4 paths; resolution in
``sim/step_metrics.py``), otherwise from the recorded grid; ``metrics_dt`` [s] says
which step they were sampled at. ``envelope_truncated`` is true when the run
stopped before its horizon (``barrier_crossed``, ``diverged``): its envelope
metrics then cover only [0, t_end].
"""

from __future__ import annotations

import numpy as np

from heli_cli.sim.step_metrics import AXIS_NAMES
from heli_cli.sim.trajectory import Trajectory


def _integral(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    if t.size < 2:
        return np.zeros(y.shape[1:])
    return np.trapezoid(y, t, axis=0)


def rmse(t, z1):
    """sqrt( (1/T) int z1^2 dt ) [rad]."""
    span = t[-1] - t[0]
    return np.sqrt(_integral(t, z1**2) / span) if span > 0 else np.abs(z1[0])


def iae(t, z1):
    """int |z1| dt [rad s]."""
    return _integral(t, np.abs(z1))


def itae(t, z1):
    """int t |z1| dt [rad s^2]."""
    return _integral(t, t[:, None] * np.abs(z1))


def settling_time(t, z1, tol: float):
    """First time after which |z1| <= tol for the rest of the run [s]; NaN if never."""
    out = np.full(z1.shape[1], np.nan)
    for i in range(z1.shape[1]):
        above = np.nonzero(np.abs(z1[:, i]) > tol)[0]
        if above.size == 0:
            out[i] = t[0]
        elif above[-1] < t.size - 1:
            out[i] = t[above[-1] + 1]
    return out


def outside_envelope(x1, lower, upper) -> np.ndarray:
    """Boolean (n, 2): x1 <= lower or x1 >= upper."""
    return (x1 <= lower) | (x1 >= upper)


def time_outside(t, outside):
    """Time spent outside the envelope [s]: sum of sample intervals that start outside."""
    if t.size < 2:
        return np.zeros(outside.shape[1])
    return np.sum(np.diff(t)[:, None] * outside[:-1], axis=0)


def violation_count(outside):
    """Number of separate excursions outside the envelope [-] (rising edges)."""
    starts = outside[1:] & ~outside[:-1]
    return outside[0].astype(int) + np.sum(starts, axis=0)


def total_variation(u):
    """sum_k |u_{k+1} - u_k| [V]."""
    return np.sum(np.abs(np.diff(u, axis=0)), axis=0)


def last_true(t, mask):
    """Per axis, the last recorded time at which ``mask`` holds [s]; NaN if never."""
    out = np.full(mask.shape[1], np.nan)
    for i in range(mask.shape[1]):
        hits = np.nonzero(mask[:, i])[0]
        if hits.size:
            out[i] = t[hits[-1]]
    return out


def grid_crossing(traj):
    """(time, axis, side) where |xi| reached 1 between the last two recorded rows, or None."""
    from heli_cli.sim.step_metrics import StepReducer, trajectory_rows

    if traj.t.size == 0:
        return None
    reducer = StepReducer(0.0)
    reducer.add(traj.t[-2:], trajectory_rows(traj)[-2:])
    return reducer.result().crossing


#: Default settling criterion: |z1| within SETTLE_TOL [rad] over the last SETTLE_WINDOW [s] (``metrics`` config).
SETTLE_WINDOW = 10.0
SETTLE_TOL = 0.05


def compute_metrics(traj: Trajectory, settle_window: float = SETTLE_WINDOW, settle_tol: float = SETTLE_TOL) -> dict:
    """Every metric of a run as a flat dict of Python floats/ints/strings."""
    t = traj.t
    z1, x1, lower, upper = traj["z1"], traj["x1"], traj["lower"], traj["upper"]
    u0, u = traj["u0"], traj["u"]
    outside = outside_envelope(x1, lower, upper)
    late = t >= settle_window
    saturated = np.abs(u - u0) > 1e-12
    per_axis = {
        "rmse_z1": rmse(t, z1),
        "iae_z1": iae(t, z1),
        "itae_z1": itae(t, z1),
        "max_abs_z1": np.max(np.abs(z1), axis=0),
        "max_abs_z1_late": np.max(np.abs(z1[late]), axis=0) if late.any() else np.full(2, np.nan),
        "settling_time": settling_time(t, z1, settle_tol),
        "time_outside": time_outside(t, outside),
        "violations": violation_count(outside),
        "min_margin_lower": np.min(x1 - lower, axis=0),
        "min_margin_upper": np.min(upper - x1, axis=0),
        "max_abs_xi": np.max(np.abs(traj["xi"]), axis=0),
        "max_abs_u0": np.max(np.abs(u0), axis=0),
        "max_abs_u": np.max(np.abs(u), axis=0),
        "saturated_fraction": time_outside(t, saturated) / max(t[-1] - t[0], 1e-300) if t.size > 1 else saturated[0].astype(float),
        "control_energy": _integral(t, u**2),
        "total_variation_u": total_variation(u),
    }
    steps = traj.info.get("step_metrics")
    if steps is not None:
        per_axis.update({
            "time_outside": steps.time_outside, "violations": steps.violations,
            "min_margin_lower": steps.min_margin_lower, "min_margin_upper": steps.min_margin_upper,
            "max_abs_xi": steps.max_abs_xi,
            "saturated_fraction": steps.saturated_time / steps.span if steps.span > 0 else (steps.saturated_time > 0).astype(float),
            "last_saturated": steps.last_saturated,
        })
        crossing, resolution = steps.crossing, steps.dt
    else:
        per_axis["last_saturated"] = last_true(t, saturated)
        crossing, resolution = grid_crossing(traj), float(np.median(np.diff(t))) if t.size > 1 else 0.0
    out: dict = {"status": traj.status, "t_end": float(traj.t_end)}
    for name, values in per_axis.items():
        for i in (0, 1):
            v = values[i]
            out[f"{name}_{i + 1}"] = int(v) if name == "violations" else float(v)
    crossed = crossing is not None and traj.status == "barrier_crossed"
    out.update({
        "metrics_dt": resolution, "envelope_truncated": traj.status != "ok",
        # numbers, as every metric: axis 1 (pitch) or 2 (yaw) as the _1/_2 suffixes, side -1 (lower) or +1 (upper)
        "barrier_crossing_time": crossing[0] if crossed else float("nan"),
        "barrier_crossing_axis": float(AXIS_NAMES.index(crossing[1]) + 1) if crossed else float("nan"),
        "barrier_crossing_side": (1.0 if crossing[2] == "upper" else -1.0) if crossed else float("nan"),
    })
    out.update({
        "W_norm_peak": float(np.max(traj["W_norm"])), "W_norm_final": float(traj["W_norm"][-1]),
        "Dhat_peak": float(np.max(np.abs(traj["Dhat"]))), "Dhat_final": float(traj["Dhat"][-1]),
    })
    return out
