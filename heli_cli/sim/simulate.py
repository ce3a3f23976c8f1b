"""Simulate a closed loop with the integrator its settings and its controller call for."""

from __future__ import annotations

import numpy as np

from heli_cli.sim.closed_loop import ClosedLoop
from heli_cli.sim.integrate import simulate_ivp, simulate_rk4
from heli_cli.sim.solver import SolverSettings
from heli_cli.sim.trajectory import Trajectory


def simulate(loop: ClosedLoop, s0: np.ndarray, settings: SolverSettings, progress=None) -> Trajectory:
    """Simulate the closed loop with the configured integrator.

    RK4 with the numba backend runs the compiled kernel when the controller says
    the kernel implements it (``controller.compiled``: the adaptive controller);
    the baselines (PD, LQR) take the numpy RK4.
    """
    if loop.digital is not None:  # sampled controller: its own loop, numpy only (heli_cli/sim/digital.py)
        from heli_cli.sim.digital import simulate_digital

        return simulate_digital(loop, s0, settings, progress)
    if settings.method == "rk4" and settings.backend == "numba" and loop.controller.compiled:
        from heli_cli.sim.compiled import simulate_compiled  # imports numba: only when used

        return simulate_compiled(loop, s0, settings, progress)
    if settings.method == "rk4":
        return simulate_rk4(loop, s0, settings, progress)
    return simulate_ivp(loop, s0, settings)
