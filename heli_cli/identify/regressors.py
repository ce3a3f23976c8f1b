"""The equation-error start: (1)-(2) are linear in the inertias, dampings and torque gains.

With the mass, the centre-of-mass distance and g held (so m l^2 and m g l are
known numbers), eq. (1) times its inertia reads

    J_p theta'' + D_p theta' - K_pp V_p - K_py V_y = -m l^2 theta'' - m g l cos(theta) - m l^2 psi'^2 sin cos   (pitch)
    J_y psi''   + D_y psi'   - K_yp V_p - K_yy V_y = -m l^2 cos^2(theta) psi'' + 2 m l^2 psi' theta' sin cos   (yaw)

one linear least-squares problem per axis in its four unknowns; a fixed one
moves to the right-hand side. The derivatives come from a zero-phase
Savitzky-Golay filter (``scipy.signal.savgol_filter``, a cubic over
``SMOOTH_S``); the voltages pass the same filter, so every column of the
regression sees the same filter and no phase between them. In closed loop the
measurement noise reaches the voltages through the controller, so this start
is biased; ``fit.output_error`` removes that bias.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from heli_cli.identify.record import Record
from heli_cli.model.plant import PlantParams

#: Length of the derivative filter's window [s]; a cubic fitted over it.
SMOOTH_S = 0.25
#: The unknowns of each axis's regression, in the order of the regressor columns.
PITCH_UNKNOWNS = ("J_opp", "D_opp", "K_opp", "K_opy")
YAW_UNKNOWNS = ("J_oyy", "D_oyy", "K_oyp", "K_oyy")


@dataclass(frozen=True)
class Smoothed:
    """The record through the derivative filter: angles [rad], rates [rad/s], accelerations [rad/s^2], voltages [V],
    each (n, 2); ``rates`` are the record's own where it has them."""

    angles: np.ndarray
    rates: np.ndarray
    accelerations: np.ndarray
    voltages: np.ndarray


def window_samples(dt: float, n: int) -> int:
    """The filter's window in samples: odd, at least 7, at most the record (odd)."""
    w = max(7, int(round(SMOOTH_S / dt)) | 1)
    return min(w, n if n % 2 else n - 1)


def smooth(record: Record) -> Smoothed:
    """Zero-phase filtered angles, their first and second derivatives, and the voltages through the same filter."""
    from scipy.signal import savgol_filter

    dt, w = record.dt, window_samples(record.dt, len(record))

    def filtered(x, deriv):
        return savgol_filter(x, w, 3, deriv=deriv, delta=dt, axis=0)

    rates = record.rates if record.rates is not None else filtered(record.angles, 1)
    return Smoothed(filtered(record.angles, 0), rates, filtered(record.angles, 2), filtered(record.voltages, 0))


def regressors(s: Smoothed, p: PlantParams) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per axis: (columns (n, 4) in the order of PITCH_UNKNOWNS / YAW_UNKNOWNS, the known right-hand side (n,))."""
    theta = s.angles[:, 0]
    dtheta, dpsi = s.rates[:, 0], s.rates[:, 1]
    ddtheta, ddpsi = s.accelerations[:, 0], s.accelerations[:, 1]
    v_p, v_y = s.voltages[:, 0], s.voltages[:, 1]
    ml2, mgl = p.M_o * p.l_o**2, p.M_o * p.g_o * p.l_o
    sc = np.sin(theta) * np.cos(theta)
    pitch = (np.column_stack([ddtheta, dtheta, -v_p, -v_y]),
             -ml2 * ddtheta - mgl * np.cos(theta) - ml2 * dpsi**2 * sc)
    yaw = (np.column_stack([ddpsi, dpsi, -v_p, -v_y]),
           -ml2 * np.cos(theta) ** 2 * ddpsi + 2.0 * ml2 * dpsi * dtheta * sc)
    return {"pitch": pitch, "yaw": yaw}


def equation_error(record: Record, start: PlantParams, free: tuple[str, ...]) -> PlantParams:
    """``start`` with its free inertias, dampings and torque gains replaced by their least-squares values.

    Mass, centre-of-mass distance and g stay at ``start`` here (free or not: ``output_error`` frees them).
    The yaw row has no known torque but its m l^2 terms, so with ``J_oyy`` free it is held at ``start`` here
    too (its scale); an axis whose right-hand side is zero keeps ``start``'s values.
    """
    s = smooth(record)
    edge = window_samples(record.dt, len(record)) // 2  # the filter's ends fit a polynomial one-sided
    keep = slice(edge, len(record) - edge) if len(record) > 4 * edge else slice(None)
    values = {}
    for axis, unknowns in (("pitch", PITCH_UNKNOWNS), ("yaw", YAW_UNKNOWNS)):
        columns, rhs = regressors(s, start)[axis]
        columns, rhs = columns[keep], rhs[keep].copy()
        solve = [i for i, name in enumerate(unknowns) if name in free and name != "J_oyy"]
        for i, name in enumerate(unknowns):
            if i not in solve:
                rhs -= columns[:, i] * getattr(start, name)
        if not solve or not np.any(rhs):
            continue
        a = columns[:, solve]
        norm = np.linalg.norm(a, axis=0)
        norm[norm == 0] = 1.0
        solution, *_ = np.linalg.lstsq(a / norm, rhs, rcond=None)
        values.update({unknowns[i]: float(v) for i, v in zip(solve, solution / norm)})
    return start.with_overrides(**values)
