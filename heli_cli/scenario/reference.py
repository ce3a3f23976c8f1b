"""Reference trajectories x_d(t) [rad] with analytic derivatives.

The paper's choice (Section 4): x_d = [1.4 sin(0.5 t), 1.4 cos(0.5 t)], a
``Sinusoid`` with phases [0, pi/2].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


class Shape(Protocol):
    def value(self, t) -> np.ndarray: ...
    def first(self, t) -> np.ndarray: ...
    def second(self, t) -> np.ndarray: ...


@dataclass(frozen=True)
class Reference:
    """x_d(t), x_d'(t), x_d''(t) from an analytic shape."""

    shape: Shape

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_d [rad], x_d' [rad/s], x_d'' [rad/s^2]), each ``t.shape + (2,)``."""
        return self.shape.value(t), self.shape.first(t), self.shape.second(t)
