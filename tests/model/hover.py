"""Hand computations of the plant (1)-(2) at level pitch, the references of the rig and Aero open-loop tests."""

from __future__ import annotations

import numpy as np

from heli_cli.model.plant import PlantParams


def hover_voltage(p: PlantParams) -> np.ndarray:
    """(V_p, V_y) [V] that hold pitch level at rest: theta = 0, theta' = psi' = 0, theta'' = psi'' = 0.

    From (1)-(2): K_pp V_p + K_py V_y = M g l (gravity at cos 0 = 1) and K_yp V_p + K_yy V_y = 0.
    """
    det = p.K_opp * p.K_oyy - p.K_opy * p.K_oyp
    mgl = p.M_o * p.g_o * p.l_o
    return np.array([mgl * p.K_oyy / det, -mgl * p.K_oyp / det])


def level_inputs_for_yaw_voltage(p: PlantParams, V_y: float) -> np.ndarray:
    """(V_p, V_y) [V] with the given V_y and V_p holding pitch level: K_pp V_p + K_py V_y = M g l."""
    return np.array([(p.M_o * p.g_o * p.l_o - p.K_opy * V_y) / p.K_opp, V_y])


def steady_yaw_rate(p: PlantParams, u: np.ndarray) -> float:
    """psi' [rad/s] that (2) settles to at theta = 0, theta' = 0: (K_yp V_p + K_yy V_y) / B_y.

    With pitch level (theta = 0, sin = 0) the centrifugal term of (1) vanishes, so pitch stays level
    for any yaw rate; the yaw rate then obeys a first-order lag with time constant yaw_time_constant.
    """
    return float((p.K_oyp * u[0] + p.K_oyy * u[1]) / p.D_oyy)


def yaw_time_constant(p: PlantParams) -> float:
    """(J_yy + M l^2) / B_y [s], the time constant of the yaw rate at theta = 0."""
    return (p.J_oyy + p.M_o * p.l_o**2) / p.D_oyy
