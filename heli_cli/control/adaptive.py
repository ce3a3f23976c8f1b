"""The adaptive RBF neural controller, eqs. (26)-(35) and (52), and its variants.

Variants (``variant``):

========== ===================================== ===================================
name       virtual control and coupling           robust term and Dhat
========== ===================================== ===================================
full       TVBLF: alpha = x_d' - (c1 + kbar) z1,  Dhat tanh(z2/d0), Dhat' of (35)
           coupling phi z1 (26)-(29)             (Case 1)
no_blf     quadratic V1: alpha = x_d' - c1 z1,   as full (Case 2)
           coupling z1
no_sat_comp TVBLF as full                        j z2, no Dhat (eq. 52, Case 3)
========== ===================================== ===================================

Reading of (26): ``alpha_i = x_di' - (c1i + kbar1i) z1i`` (the printed ``k1i`` is
``c1i`` and the printed ``x_di`` is its derivative). The network learns
``P = DeltaN - alpha'`` (30)-(31): alpha' is not computed explicitly.
The nominal model (N, M) uses the controller's own copy of the plant
parameters, so a mismatch with the simulated plant is the DeltaN to learn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from heli_cli.control import barrier
from heli_cli.control.rbf import RBFNetwork, network_input
from heli_cli.model.plant import PlantParams, drift, input_matrix

VARIANTS = ("full", "no_blf", "no_sat_comp")


@dataclass(frozen=True)
class AdaptiveGains:
    """Design parameters of Section 4 (per-axis arrays have shape (2,))."""

    c1: np.ndarray  #: virtual-control gains c_1i [1/s]
    c2: np.ndarray  #: diagonal of c_2 [1/s]
    gamma: np.ndarray  #: gamma_i of (27) [1/s^2]
    Gamma1: float  #: weight adaptation gain (Gamma_1 = Gamma1 I)
    eta1: float  #: weight leakage eta_1 (printed sigma_1)
    Gamma2: float  #: Dhat adaptation gain
    eta2: float  #: Dhat leakage eta_2 (printed sigma_2)
    d0: float  #: tanh smoothing width d_0 [rad/s]
    j: float  #: robust gain j of (52) [1/s], no_sat_comp only


@dataclass(frozen=True)
class ControlTerms:
    """Every intermediate of one controller evaluation (arrays broadcast over time)."""

    z1: np.ndarray  #: tracking error x1 - x_d [rad]
    z2: np.ndarray  #: x2 - alpha [rad/s]
    alpha: np.ndarray  #: virtual control [rad/s]
    ka: np.ndarray  #: x_d - lower [rad]
    kb: np.ndarray  #: upper - x_d [rad]
    xi: np.ndarray  #: normalised error of (23) [-]
    u0: np.ndarray  #: commanded input [V]
    W_dot: np.ndarray  #: weight rate, (34)
    Dhat_dot: np.ndarray  #: Dhat rate, (35)
    V1: np.ndarray  #: first Lyapunov function, (24) or z1'z1/2 [-]


@dataclass(frozen=True)
class AdaptiveController:
    """u0 of eq. (33) (or (52)) with adaptive laws (34)-(35)."""

    variant: str
    gains: AdaptiveGains
    network: RBFNetwork
    nominal: PlantParams

    @property
    def nodes(self) -> int:
        """Rows of What (the closed loop carries an m x 2 weight state)."""
        return self.network.nodes

    @property
    def uses_barrier(self) -> bool:
        return self.variant in ("full", "no_sat_comp")

    @property
    def compiled(self) -> bool:
        """The compiled kernel (``sim/compiled.py``) implements this controller."""
        return True

    @property
    def compensates_saturation(self) -> bool:
        return self.variant in ("full", "no_blf")

    def evaluate(self, x1, x2, W, Dhat, reference, envelope) -> ControlTerms:
        """Controller output and adaptation rates.

        ``reference`` is (x_d, x_d', x_d''), ``envelope`` is (lower, upper,
        lower', upper'); W has shape ``(..., m, 2)``, Dhat shape ``(...,)``.
        """
        g = self.gains
        xd, xd_dot, xd_ddot = reference
        lower, upper, lower_dot, upper_dot = envelope
        z1 = x1 - xd
        ka, kb = xd - lower, upper - xd
        xi = barrier.normalised_error(z1, ka, kb)
        if self.uses_barrier:
            kbar = barrier.rate_gain(g.gamma, ka, kb, xd_dot - lower_dot, upper_dot - xd_dot)
            alpha = xd_dot - (g.c1 + kbar) * z1
            coupling = barrier.coupling_gain(z1, ka, kb) * z1
            V1 = barrier.barrier_lyapunov(xi)
        else:
            alpha = xd_dot - g.c1 * z1
            coupling = z1
            V1 = 0.5 * np.sum(z1**2, axis=-1)
        z2 = x2 - alpha
        phi_rbf = self.network.activations(network_input(x1, x2, xd_dot, xd_ddot, alpha))
        learned = np.einsum("...mk,...m->...k", W, phi_rbf)
        Dhat = np.asarray(Dhat)
        if self.compensates_saturation:
            squash = np.tanh(z2 / g.d0)
            robust = Dhat[..., None] * squash
            Dhat_dot = g.Gamma2 * (np.sum(z2 * squash, axis=-1) - g.eta2 * Dhat)
        else:
            robust = g.j * z2
            Dhat_dot = np.zeros_like(Dhat)
        demand = drift(self.nominal, x1, x2) + learned + robust + coupling + g.c2 * z2
        u0 = -np.linalg.solve(input_matrix(self.nominal, x1), demand[..., None])[..., 0]
        W_dot = g.Gamma1 * (phi_rbf[..., :, None] * z2[..., None, :] - g.eta1 * W)
        return ControlTerms(z1, z2, alpha, ka, kb, xi, u0, W_dot, Dhat_dot, V1)
