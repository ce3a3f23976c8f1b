"""Simulate a closed loop with the integrator its settings and its controller call for."""

from __future__ import annotations

import numpy as np

from heli_cli.sim.closed_loop import ClosedLoop
from heli_cli.sim.integrate import simulate_ivp, simulate_rk4
from heli_cli.sim.solver import SolverSettings
from heli_cli.sim.trajectory import Trajectory


def runs_on_kernel(loop: ClosedLoop, settings: SolverSettings) -> bool:
    """Whether ``simulate`` runs this loop on the compiled kernel (RK4, numba backend, a controller it implements,
    no digital loop)."""
    return (loop.digital is None and settings.method == "rk4" and settings.backend == "numba"
            and bool(loop.controller.compiled))


def simulate(loop: ClosedLoop, s0: np.ndarray, settings: SolverSettings, progress=None, shared=None) -> Trajectory:
    """Simulate the closed loop with the configured integrator.

    RK4 with the numba backend runs the compiled kernel when the controller says
    the kernel implements it (``controller.compiled``: the adaptive controller);
    the baselines (PD, LQR) take the numpy RK4. ``shared``: the kernel's
    whole-horizon tables of this loop's scenario, made already
    (``simulate_compiled(shared=...)``, ``sim.batch.KeptTables``); other paths ignore it.
    """
    if loop.digital is not None:  # sampled controller: its own loop, numpy only (heli_cli/sim/digital.py)
        from heli_cli.sim.digital import simulate_digital

        return simulate_digital(loop, s0, settings, progress)
    if runs_on_kernel(loop, settings):
        from heli_cli.sim.compiled import simulate_compiled  # imports numba: only when used

        return simulate_compiled(loop, s0, settings, progress, shared=shared)
    if settings.method == "rk4":
        return simulate_rk4(loop, s0, settings, progress)
    return simulate_ivp(loop, s0, settings)
