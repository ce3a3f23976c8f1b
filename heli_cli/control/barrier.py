"""Asymmetric time-varying barrier terms, eqs. (20)-(29), read as in Tee, Ren & Ge (2011).

Readings of the paper's typos (project decisions, see docs/paper-reading.md):

- (20): ``-ka(t) < z1 < kb(t)`` with ``ka = x_d - lower > 0``, ``kb = upper - x_d > 0``.
- (21): ``V1 = sum_i h/2 ln(kb^2/(kb^2 - z1^2)) + (1-h)/2 ln(ka^2/(ka^2 - z1^2))``.
- (23): ``xi = h xi_b + (1 - h) xi_a``.
- (29): ``phi = h/(kb^2 - z1^2) + (1-h)/(ka^2 - z1^2)`` (as printed).

All functions are elementwise over arrays of any shape (one entry per axis).
The active side is selected with ``where`` rather than blended with h: the
inactive term can be 0/0 (e.g. Case 1 starts with z1 = -0.6 = -kb on yaw).
"""

from __future__ import annotations

import numpy as np


def side(z1: np.ndarray) -> np.ndarray:
    """h of eq. (22): 1 where z1 > 0 (upper bound active), else 0."""
    return (z1 > 0).astype(float)


def normalised_error(z1: np.ndarray, ka: np.ndarray, kb: np.ndarray) -> np.ndarray:
    """xi of eq. (23) [-]: z1/kb above the reference, z1/ka below; |xi| < 1 inside."""
    # select, not blend: the inactive side's term may be 0/0 or inf there
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(side(z1) > 0, z1 / kb, z1 / ka)


def coupling_gain(z1: np.ndarray, ka: np.ndarray, kb: np.ndarray) -> np.ndarray:
    """phi of eq. (29) [1/rad^2]: h/(kb^2 - z1^2) + (1-h)/(ka^2 - z1^2)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(side(z1) > 0, 1.0 / (kb**2 - z1**2), 1.0 / (ka**2 - z1**2))


def rate_gain(gamma: np.ndarray, ka: np.ndarray, kb: np.ndarray, ka_dot: np.ndarray, kb_dot: np.ndarray) -> np.ndarray:
    """kbar of eq. (27) [1/s]: sqrt(gamma + (kb'/kb)^2 + (ka'/ka)^2)."""
    return np.sqrt(gamma + (kb_dot / kb) ** 2 + (ka_dot / ka) ** 2)


def barrier_lyapunov(xi: np.ndarray) -> np.ndarray:
    """V1 of eq. (24) summed over the last axis [-]: sum 1/2 ln(1/(1 - xi^2)).

    Infinite (or NaN) once |xi| >= 1, i.e. outside the envelope.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.sum(0.5 * np.log(1.0 / (1.0 - xi**2)), axis=-1)
