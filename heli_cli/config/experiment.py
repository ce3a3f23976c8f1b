"""One experiment: the closed loop, its initial state, the solver and the settling criterion, ready to run."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from heli_cli.sim.closed_loop import ClosedLoop
from heli_cli.sim.solver import SolverSettings


@dataclass(frozen=True)
class Experiment:
    """Everything one run needs: the closed loop, its initial state and the solver."""

    loop: ClosedLoop
    initial_state: np.ndarray
    solver: SolverSettings
    settle_window: float  #: [s] the last part of the run the settling metrics look at
    settle_tol: float  #: [rad] the band of the settling time

    def run(self, progress=None, shared=None):
        """Simulate with the configured integrator; returns (trajectory, metrics of ``compute_metrics``).

        ``shared``: the compiled kernel's tables of this scenario, made already (``sim.simulate.simulate``)."""
        from heli_cli.metrics.core import compute_metrics
        from heli_cli.sim.simulate import simulate

        traj = simulate(self.loop, self.initial_state, self.solver, progress, shared=shared)
        return traj, compute_metrics(traj, self.settle_window, self.settle_tol)
