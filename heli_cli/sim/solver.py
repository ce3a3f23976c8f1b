"""What every integrator shares: the solver settings, the stop test and the recorded signals.

The numpy integrators (``integrate``), the compiled kernel (``compiled``) and the
digital loop (``digital``) all stop with the statuses of ``stop_reason`` and record
the signals of ``record``; ``simulate`` (``sim/simulate.py``) picks one of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from heli_cli.sim.closed_loop import ClosedLoop
from heli_cli.sim.trajectory import Trajectory


@dataclass(frozen=True)
class SolverSettings:
    """Integration settings (``sim`` config). Times in s."""

    horizon: float = 40.0
    dt: float = 1e-3
    log_every: int = 10
    method: str = "rk4"  #: "rk4" or "solve_ivp"
    backend: str = "numba"  #: rk4 only: "numba" (compiled.py) or "numpy" (simulate_rk4, the reference)
    ivp_method: str = "RK45"
    rtol: float = 1e-6
    atol: float = 1e-8
    divergence_threshold: float = 1e6

    @property
    def output_dt(self) -> float:
        return self.dt * self.log_every

    def grid(self) -> np.ndarray:
        n = int(np.floor(self.horizon / self.output_dt + 1e-9))
        return np.arange(n + 1) * self.output_dt


def stop_reason(loop: ClosedLoop, t: float, s: np.ndarray, threshold: float) -> str | None:
    """The status that ends the run at (t, s), or None to go on."""
    if not np.all(np.isfinite(s)) or np.max(np.abs(s)) > threshold:
        return "diverged"
    if loop.controller.uses_barrier and np.max(np.abs(loop.barrier_index(t, s))) >= 1.0:
        return "barrier_crossed"
    return None


def record(loop: ClosedLoop, t: np.ndarray, states: np.ndarray, status: str, t_end: float, message: str = "") -> Trajectory:
    """Evaluate every recorded signal on the given states (vectorised over time)."""
    terms, u, d = loop.evaluate(t, states)
    x1, x2, W, Dhat = loop.unpack(states)
    xd, xd_dot, _ = loop.reference.evaluate(t)
    lower, upper, _, _ = loop.envelope.evaluate(t)
    with np.errstate(invalid="ignore"):
        V2 = terms.V1 + 0.5 * np.sum(terms.z2**2, axis=-1)
    signals = {
        "x1": x1, "x2": x2, "xd": xd, "xd_dot": xd_dot, "lower": lower, "upper": upper,
        "ka": terms.ka, "kb": terms.kb, "z1": terms.z1, "z2": terms.z2, "xi": terms.xi,
        "alpha": terms.alpha, "u0": terms.u0, "u": u, "d": d,
        "W_norm": np.sqrt(np.sum(W**2, axis=(-2, -1))), "Dhat": Dhat, "V2": V2,
    }
    return Trajectory(t, signals, status, t_end, message)
