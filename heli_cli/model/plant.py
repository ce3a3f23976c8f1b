"""Pure dynamics of the 2-DOF (pitch/yaw) helicopter, eqs. (1)-(7) of the paper.

States and inputs (index 1 = pitch, 2 = yaw, as in the paper):

====== ============================= ======
name   meaning                       unit
====== ============================= ======
x1     [theta, psi] pitch, yaw       rad
x2     [theta', psi'] rates          rad/s
u      [V_p, V_y] rotor voltages     V
d      disturbance on x2'            rad/s^2
====== ============================= ======

Every function broadcasts over leading axes: ``x1`` of shape ``(..., 2)`` gives
``N`` of shape ``(..., 2)`` and ``M`` of shape ``(..., 2, 2)``, so the same code
serves one integration step and a whole recorded trajectory.

Reading of the paper: in (6) the centrifugal term prints ``x22-dot squared``; it
is ``x22**2`` as in (1).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np


#: Parameters that must be positive, and those that may also be zero (the torque gains may have either sign).
POSITIVE = ("J_opp", "J_oyy", "M_o")
NON_NEGATIVE = ("D_opp", "D_oyy", "l_o", "g_o")


@dataclass(frozen=True)
class PlantParams:
    """Physical parameters, Table 1 of the paper (Quanser 2-DOF helicopter).

    The paper prints the friction units as N/V; dimensionally they are
    N m s/rad (torque per angular rate). Values are used as printed.
    """

    J_opp: float = 0.0215  #: pitch moment of inertia [kg m^2]
    J_oyy: float = 0.0237  #: yaw moment of inertia [kg m^2]
    M_o: float = 1.0750  #: body mass [kg]
    D_opp: float = 0.0071  #: pitch viscous friction [N m s/rad]
    D_oyy: float = 0.0220  #: yaw viscous friction [N m s/rad]
    l_o: float = 0.002  #: centre of mass to pivot [m]
    K_opp: float = 0.022  #: pitch torque from pitch rotor [N m/V]
    K_opy: float = 0.0221  #: pitch torque from yaw rotor [N m/V]
    K_oyp: float = -0.0227  #: yaw torque from pitch rotor [N m/V]
    K_oyy: float = 0.0022  #: yaw torque from yaw rotor [N m/V]
    g_o: float = 9.8  #: gravitational acceleration [m/s^2]

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    def as_array(self) -> np.ndarray:
        """Parameters in field order, for compiled kernels."""
        return np.array([getattr(self, n) for n in self.names()], dtype=float)

    def with_overrides(self, **values: float | None) -> "PlantParams":
        """A copy with the given fields replaced; ``None`` keeps the field."""
        return replace(self, **{k: v for k, v in values.items() if v is not None})


def _inertias(p: PlantParams, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Effective pitch and yaw inertias [kg m^2], denominators of (1)-(2)."""
    ml2 = p.M_o * p.l_o**2
    j_pitch = np.full_like(theta, p.J_opp + ml2)
    j_yaw = p.J_oyy + ml2 * np.cos(theta) ** 2
    return j_pitch, j_yaw


def drift(p: PlantParams, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Drift N(x) of eq. (6) [rad/s^2], read with ``x22**2`` in the pitch row."""
    theta = x1[..., 0]
    theta_dot, psi_dot = x2[..., 0], x2[..., 1]
    ml2 = p.M_o * p.l_o**2
    sc = np.sin(theta) * np.cos(theta)
    j_pitch, j_yaw = _inertias(p, theta)
    n_pitch = (-p.M_o * p.g_o * p.l_o * np.cos(theta) - p.D_opp * theta_dot - ml2 * psi_dot**2 * sc) / j_pitch
    n_yaw = (-p.D_oyy * psi_dot + 2.0 * ml2 * psi_dot * theta_dot * sc) / j_yaw
    return np.stack([n_pitch, n_yaw], axis=-1)


def input_matrix(p: PlantParams, x1: np.ndarray) -> np.ndarray:
    """Input gain M(x) of eq. (7) [rad/s^2 per V], shape ``(..., 2, 2)``."""
    j_pitch, j_yaw = _inertias(p, x1[..., 0])
    row_pitch = np.stack([p.K_opp / j_pitch, p.K_opy / j_pitch], axis=-1)
    row_yaw = np.stack([p.K_oyp / j_yaw, p.K_oyy / j_yaw], axis=-1)
    return np.stack([row_pitch, row_yaw], axis=-2)


def input_matrix_determinant_bound(p: PlantParams) -> float:
    """Smallest |det M(x)| over all pitch angles [(rad/s^2/V)^2].

    det M = (K_opp K_oyy - K_opy K_oyp) / (j_pitch j_yaw(theta)); j_yaw is
    largest at cos^2 = 1, so that is where |det M| is smallest.
    """
    ml2 = p.M_o * p.l_o**2
    return abs(p.K_opp * p.K_oyy - p.K_opy * p.K_oyp) / ((p.J_opp + ml2) * (p.J_oyy + ml2))


def acceleration(p: PlantParams, x1: np.ndarray, x2: np.ndarray, u: np.ndarray, d: np.ndarray) -> np.ndarray:
    """x2' = N(x) + M(x) u + d(t), eqs. (1)-(4) with the plant's own parameters [rad/s^2]."""
    return drift(p, x1, x2) + np.einsum("...ij,...j->...i", input_matrix(p, x1), u) + d


def saturate(u0: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Per-channel input saturation, eq. (10) [V]."""
    return np.clip(u0, low, high)
