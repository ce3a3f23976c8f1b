"""Classical baselines under the same saturation: computed-torque PD and LQR.

Neither knows the disturbance; both use the controller's nominal model (N, M)
of eqs. (6)-(7), like the adaptive controller, and report z2 = x2 - x_d'
(alpha = x_d') so that the record has the same columns.

PD, model feedforward and feedback (computed torque):
    u0 = M^{-1} (x_d'' - N(x) - Kp z1 - Kd (x2 - x_d'))          [V]
On the nominal plant without disturbance the error obeys z1'' + Kd z1' + Kp z1 = 0.

LQR about the reference: feedforward u_ff = M(x_d)^{-1} (x_d'' - N(x_d, x_d')) along
the reference plus u_fb = -K [z1; x2 - x_d'], with K from the continuous Riccati
equation of the model linearised at a trim point (pitch ``trim_pitch``, at rest,
gravity balanced).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from heli_cli.control import barrier
from heli_cli.control.adaptive import ControlTerms
from heli_cli.model.plant import PlantParams, drift, input_matrix


def _terms(x1, x2, W, Dhat, reference, envelope, u0) -> ControlTerms:
    xd, xd_dot, _ = reference
    lower, upper, _, _ = envelope
    z1 = x1 - xd
    ka, kb = xd - lower, upper - xd
    return ControlTerms(z1=z1, z2=x2 - xd_dot, alpha=np.broadcast_to(xd_dot, z1.shape).copy(), ka=ka, kb=kb,
                        xi=barrier.normalised_error(z1, ka, kb), u0=u0, W_dot=np.zeros_like(W),
                        Dhat_dot=np.zeros_like(np.asarray(Dhat, dtype=float)), V1=0.5 * np.sum(z1**2, axis=-1))


def _solve(M, v):
    return np.linalg.solve(M, v[..., None])[..., 0]


class _Baseline:
    """What the closed loop asks of a controller without network or barrier, on the numpy RK4 only."""

    nodes = 0
    uses_barrier = False
    compiled = False


@dataclass(frozen=True)
class ComputedTorquePD(_Baseline):
    """PD with model (gravity, coupling) feedforward; gains per axis, kp [1/s^2], kd [1/s]."""

    kp: np.ndarray
    kd: np.ndarray
    nominal: PlantParams
    variant: str = "pd"

    def evaluate(self, x1, x2, W, Dhat, reference, envelope) -> ControlTerms:
        xd, xd_dot, xd_ddot = reference
        demand = xd_ddot - drift(self.nominal, x1, x2) - self.kp * (x1 - xd) - self.kd * (x2 - xd_dot)
        return _terms(x1, x2, W, Dhat, reference, envelope, _solve(input_matrix(self.nominal, x1), demand))


def linearise(p: PlantParams, trim_pitch: float, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, u_trim) of x' = [x2; N(x) + M(x) u] at rest at pitch ``trim_pitch``, central differences."""
    x_trim = np.array([trim_pitch, 0.0, 0.0, 0.0])
    u_trim = -_solve(input_matrix(p, x_trim[:2]), drift(p, x_trim[:2], x_trim[2:]))

    def f(x, u):
        return np.concatenate([x[2:], drift(p, x[:2], x[2:]) + input_matrix(p, x[:2]) @ u])

    A = np.column_stack([(f(x_trim + eps * e, u_trim) - f(x_trim - eps * e, u_trim)) / (2 * eps) for e in np.eye(4)])
    B = np.column_stack([(f(x_trim, u_trim + eps * e) - f(x_trim, u_trim - eps * e)) / (2 * eps) for e in np.eye(2)])
    return A, B, u_trim


def lqr_gain(A, B, Q, R) -> np.ndarray:
    """K = R^{-1} B' P with P the stabilising solution of the continuous Riccati equation."""
    from scipy.linalg import solve_continuous_are

    P = solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ P)


@dataclass(frozen=True)
class ReferenceLQR(_Baseline):
    """LQR feedback about the reference with model feedforward along it; gain K is 2 x 4 [V/rad, V s/rad]."""

    K: np.ndarray
    nominal: PlantParams
    variant: str = "lqr"

    @classmethod
    def design(cls, nominal: PlantParams, q: np.ndarray, r: np.ndarray, trim_pitch: float) -> "ReferenceLQR":
        A, B, _ = linearise(nominal, trim_pitch)
        return cls(lqr_gain(A, B, np.diag(q), np.diag(r)), nominal)

    def evaluate(self, x1, x2, W, Dhat, reference, envelope) -> ControlTerms:
        xd, xd_dot, xd_ddot = reference
        xd, xd_dot, xd_ddot = (np.broadcast_to(a, np.shape(x1)) for a in (xd, xd_dot, xd_ddot))
        u_ff = _solve(input_matrix(self.nominal, xd), xd_ddot - drift(self.nominal, xd, xd_dot))
        error = np.concatenate([x1 - xd, x2 - xd_dot], axis=-1)
        u0 = u_ff - np.einsum("ij,...j->...i", self.K, error)
        return _terms(x1, x2, W, Dhat, reference, envelope, u0)
