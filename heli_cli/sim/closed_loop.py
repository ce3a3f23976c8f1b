"""The closed loop as one ODE: plant states and adaptive states integrated together.

State vector (last axis), m = number of RBF nodes:

======== ============ =====================================
slice    content      unit
======== ============ =====================================
0:2      x1           rad
2:4      x2           rad/s
4:4+2m   What (m x 2) row-major, weights of the network
4+2m     Dhat         compensation parameter of (35)
======== ============ =====================================

Controllers without adaptation (the baselines) have m = 0 and a constant Dhat.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from heli_cli.control.protocol import Controller
from heli_cli.model.plant import PlantParams, acceleration, saturate


@dataclass(frozen=True)
class Saturation:
    """Per-channel input limits of eq. (9) [V]."""

    low: np.ndarray
    high: np.ndarray


@dataclass(frozen=True)
class ClosedLoop:
    """Plant, controller and scenario; ``saturation = None`` applies u = u0."""

    plant: PlantParams
    controller: Controller
    reference: object
    envelope: object
    disturbance: object
    saturation: Saturation | None
    digital: object = None  #: DigitalSettings (heli_cli/control/digital.py) or None = continuous controller

    @property
    def nodes(self) -> int:
        return self.controller.nodes

    def pack(self, x1, x2, W, Dhat) -> np.ndarray:
        return np.concatenate([np.asarray(x1, float), np.asarray(x2, float), np.asarray(W, float).reshape(-1), [float(Dhat)]])

    def unpack(self, s: np.ndarray):
        m = self.nodes
        W = s[..., 4 : 4 + 2 * m].reshape(s.shape[:-1] + (m, 2))
        return s[..., 0:2], s[..., 2:4], W, s[..., 4 + 2 * m]

    def evaluate(self, t, s):
        """Controller terms, applied input u [V] and disturbance d [rad/s^2] at (t, s)."""
        x1, x2, W, Dhat = self.unpack(s)
        terms = self.controller.evaluate(x1, x2, W, Dhat, self.reference.evaluate(t), self.envelope.evaluate(t))
        u = terms.u0 if self.saturation is None else saturate(terms.u0, self.saturation.low, self.saturation.high)
        return terms, u, self.disturbance.evaluate(t)

    def rhs(self, t, s) -> np.ndarray:
        """ds/dt of the closed loop: (3), (4) with the true plant, (34), (35)."""
        x1, x2, _, _ = self.unpack(s)
        terms, u, d = self.evaluate(t, s)
        x2_dot = acceleration(self.plant, x1, x2, u, d)
        W_dot = terms.W_dot.reshape(terms.W_dot.shape[:-2] + (-1,))
        return np.concatenate([x2, x2_dot, W_dot, terms.Dhat_dot[..., None]], axis=-1)

    def barrier_index(self, t, s) -> np.ndarray:
        """xi of eq. (23) for both axes at (t, s), without the rest of the controller."""
        from heli_cli.control.barrier import normalised_error

        xd, _, _ = self.reference.evaluate(t)
        lower, upper, _, _ = self.envelope.evaluate(t)
        return normalised_error(s[..., 0:2] - xd, xd - lower, upper - xd)
