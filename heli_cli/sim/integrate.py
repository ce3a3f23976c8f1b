"""The numpy integrators of the closed loop: fixed-step RK4 (the reference) and scipy's solve_ivp.

Both return a ``Trajectory`` on the uniform output grid ``t_k = k dt log_every``
up to the end of the run. A run that diverges (non-finite state, or a state
larger than ``divergence_threshold``) or, under a barrier controller, whose
|xi| reaches 1 stops there with that status; the stopping state is appended as
the last row when it is finite, so the crossing itself is in the record.
"""

from __future__ import annotations

import numpy as np

from heli_cli.sim.closed_loop import ClosedLoop
from heli_cli.sim.solver import SolverSettings, record, stop_reason
from heli_cli.sim.trajectory import Trajectory


def rk4_step(f, t: float, s: np.ndarray, dt: float) -> np.ndarray:
    """One classical Runge-Kutta step of ds/dt = f(t, s)."""
    k1 = f(t, s)
    k2 = f(t + 0.5 * dt, s + 0.5 * dt * k1)
    k3 = f(t + 0.5 * dt, s + 0.5 * dt * k2)
    k4 = f(t + dt, s + dt * k3)
    return s + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def simulate_rk4(loop: ClosedLoop, s0: np.ndarray, settings: SolverSettings, progress=None) -> Trajectory:
    """Fixed-step RK4 (numpy reference implementation)."""
    grid = settings.grid()
    n_steps = (grid.size - 1) * settings.log_every
    states = np.empty((grid.size, s0.size))
    states[0] = s0
    s, status, t_end = s0.copy(), "ok", grid[-1]
    rows = 1
    steps = StepBlocks(loop, settings.dt)
    reason = stop_reason(loop, 0.0, s, settings.divergence_threshold)
    if reason is not None:
        return steps.finish(record(loop, grid[:1], states[:1], reason, 0.0))
    with np.errstate(all="ignore"):
        for k in range(n_steps):
            t = k * settings.dt
            steps.add(t, s)
            s = rk4_step(loop.rhs, t, s, settings.dt)
            t_next = (k + 1) * settings.dt
            reason = stop_reason(loop, t_next, s, settings.divergence_threshold)
            if reason is not None:
                status, t_end = reason, t_next
                break
            if (k + 1) % settings.log_every == 0:
                states[rows] = s
                rows += 1
                if progress is not None:
                    progress(t_next)
        steps.flush()
    t_out, s_out = grid[:rows], states[:rows]
    if status != "ok" and np.all(np.isfinite(s)):
        t_out, s_out = np.append(t_out, t_end), np.vstack([s_out, s])
    return steps.finish(record(loop, t_out, s_out, status, t_end))


class StepBlocks:
    """The numpy path's step samples (sim/step_metrics.py): states gathered per block, evaluated vectorised."""

    BLOCK = 2000

    def __init__(self, loop: ClosedLoop, dt: float):
        from heli_cli.sim.step_metrics import reducer_for

        self.loop, self.reducer, self.t, self.s = loop, reducer_for(loop, dt), [], []

    def add(self, t: float, s: np.ndarray) -> None:
        """The state s at the start of a step, time t [s]."""
        self.t.append(t)
        self.s.append(s)
        if len(self.t) == self.BLOCK:
            self.flush()

    def flush(self) -> None:
        from heli_cli.sim.step_metrics import step_samples

        if self.t:
            t = np.array(self.t)
            self.reducer.add(t, step_samples(self.loop, t, np.array(self.s)))
            self.t, self.s = [], []

    def finish(self, traj: Trajectory) -> Trajectory:
        from heli_cli.sim.step_metrics import finish

        self.flush()
        finish(self.reducer, traj)
        return traj


def simulate_ivp(loop: ClosedLoop, s0: np.ndarray, settings: SolverSettings) -> Trajectory:
    """scipy.integrate.solve_ivp with terminal events for divergence and barrier crossing."""
    from scipy.integrate import solve_ivp

    grid = settings.grid()
    threshold = settings.divergence_threshold

    def too_large(t, s):
        return threshold - np.max(np.abs(s)) if np.all(np.isfinite(s)) else -1.0

    def crossing(t, s):
        return 1.0 - np.max(np.abs(loop.barrier_index(t, s)))

    too_large.terminal = crossing.terminal = True
    events = [too_large] + ([crossing] if loop.controller.uses_barrier else [])
    reason = stop_reason(loop, 0.0, s0, threshold)
    if reason is not None:
        return record(loop, grid[:1], s0[None, :], reason, 0.0)
    with np.errstate(all="ignore"):
        sol = solve_ivp(loop.rhs, (0.0, grid[-1]), s0, method=settings.ivp_method, t_eval=grid,
                        rtol=settings.rtol, atol=settings.atol, events=events)
    t_out, s_out = sol.t, sol.y.T
    if sol.status == 1:
        which = next(i for i, te in enumerate(sol.t_events) if te.size)
        status = "diverged" if which == 0 else "barrier_crossed"
        t_end, s_end = sol.t_events[which][0], sol.y_events[which][0]
        t_out, s_out = np.append(t_out, t_end), np.vstack([s_out, s_end])
        return record(loop, t_out, s_out, status, float(t_end))
    if sol.status == -1:
        status = "diverged" if not np.all(np.isfinite(s_out)) else "solver_failed"
        keep = np.all(np.isfinite(s_out), axis=1)
        return record(loop, t_out[keep], s_out[keep], status, float(t_out[-1]) if t_out.size else 0.0, sol.message)
    return record(loop, t_out, s_out, "ok", float(grid[-1]))
