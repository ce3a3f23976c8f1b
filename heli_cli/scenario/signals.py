"""Small analytic signal shapes shared by the reference, envelope and disturbance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _t(t) -> np.ndarray:
    return np.asarray(t, dtype=float)[..., None]


@dataclass(frozen=True)
class Sinusoid:
    """offset + amplitude sin(omega t + phase) per axis, with its two derivatives.

    Units follow the quantity (rad for angles, rad/s^2 for disturbances);
    omega in rad/s, phase in rad.
    """

    offset: np.ndarray
    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray

    def value(self, t) -> np.ndarray:
        return self.offset + self.amplitude * np.sin(self.omega * _t(t) + self.phase)

    def first(self, t) -> np.ndarray:
        return self.amplitude * self.omega * np.cos(self.omega * _t(t) + self.phase)

    def second(self, t) -> np.ndarray:
        return -self.amplitude * self.omega**2 * np.sin(self.omega * _t(t) + self.phase)


@dataclass(frozen=True)
class SumOfSinusoids:
    """offset + sum_k amplitude_k sin(omega_k t + phase_k); arrays of shape (K, 2)."""

    offset: np.ndarray
    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray

    def _arg(self, t) -> np.ndarray:
        return self.omega * np.asarray(t, dtype=float)[..., None, None] + self.phase

    def value(self, t) -> np.ndarray:
        return self.offset + np.sum(self.amplitude * np.sin(self._arg(t)), axis=-2)

    def first(self, t) -> np.ndarray:
        return np.sum(self.amplitude * self.omega * np.cos(self._arg(t)), axis=-2)

    def second(self, t) -> np.ndarray:
        return -np.sum(self.amplitude * self.omega**2 * np.sin(self._arg(t)), axis=-2)


@dataclass(frozen=True)
class Constant:
    """A constant per axis; derivatives are zero."""

    level: np.ndarray

    def value(self, t) -> np.ndarray:
        return np.broadcast_to(self.level, np.shape(t) + (2,)).copy()

    def first(self, t) -> np.ndarray:
        return np.zeros(np.shape(t) + (2,))

    second = first


@dataclass(frozen=True)
class SmoothStep:
    """From ``start`` to ``end`` over [t0, t0 + duration] by the quintic 10s^3 - 15s^4 + 6s^5.

    The quintic has zero first and second derivatives at both ends, so the
    reference is C^2 and its analytic derivatives are exact.
    """

    start: np.ndarray
    end: np.ndarray
    t0: float
    duration: float

    def _s(self, t) -> np.ndarray:
        return np.clip((_t(t) - self.t0) / self.duration, 0.0, 1.0)

    def value(self, t) -> np.ndarray:
        s = self._s(t)
        return self.start + (self.end - self.start) * s**3 * (10 - 15 * s + 6 * s**2)

    def first(self, t) -> np.ndarray:
        s = self._s(t)
        return (self.end - self.start) * 30 * s**2 * (1 - s) ** 2 / self.duration

    def second(self, t) -> np.ndarray:
        s = self._s(t)
        return (self.end - self.start) * 60 * s * (1 - s) * (1 - 2 * s) / self.duration**2
