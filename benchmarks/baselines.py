"""The closed loop written the way a user would write it for solve_ivp and python-control.

Plain numpy, one function f(t, s), Case 1 of the paper (TVBLF controller, RBF
network with heli's centres so it is the same closed loop, saturation at
+-24 V, the paper's reference, envelope and disturbance). It is independent of
heli's own modules, so it also cross-checks them.
"""

from __future__ import annotations

import numpy as np

P = dict(J_opp=0.0215, J_oyy=0.0237, M_o=1.0750, D_opp=0.0071, D_oyy=0.0220, l_o=0.002,
         K_opp=0.022, K_opy=0.0221, K_oyp=-0.0227, K_oyy=0.0022, g_o=9.8)
c1, c2, gamma = np.array([10.0, 15.0]), np.array([15.0, 15.0]), np.array([0.1, 0.1])
Gamma1, eta1, Gamma2, eta2, d0, width = 64.0, 0.1, 1.0, 0.05, 0.5, 1.5
HALF_PI = np.pi / 2


def make_rhs(centres: np.ndarray):
    """ds/dt for s = [x1 (2), x2 (2), W (m x 2, row-major), Dhat]."""
    m = centres.shape[0]
    ml2 = P["M_o"] * P["l_o"] ** 2
    K = np.array([[P["K_opp"], P["K_opy"]], [P["K_oyp"], P["K_oyy"]]])

    def model(x1, x2):
        th, thd, psd = x1[0], x2[0], x2[1]
        jp, jy = P["J_opp"] + ml2, P["J_oyy"] + ml2 * np.cos(th) ** 2
        sc = np.sin(th) * np.cos(th)
        N = np.array([(-P["M_o"] * P["g_o"] * P["l_o"] * np.cos(th) - P["D_opp"] * thd - ml2 * psd**2 * sc) / jp,
                      (-P["D_oyy"] * psd + 2 * ml2 * psd * thd * sc) / jy])
        return N, K / np.array([[jp], [jy]])

    def f(t, s):
        x1, x2, W, Dhat = s[0:2], s[2:4], s[4:4 + 2 * m].reshape(m, 2), s[4 + 2 * m]
        xd = 1.4 * np.sin(0.5 * t + np.array([0.0, HALF_PI]))
        xd_d = 0.7 * np.cos(0.5 * t + np.array([0.0, HALF_PI]))
        xd_dd = -0.35 * np.sin(0.5 * t + np.array([0.0, HALF_PI]))
        lo = -1.1 + 0.4 * np.sin(0.5 * t + np.array([0.0, HALF_PI]))
        lo_d = 0.2 * np.cos(0.5 * t + np.array([0.0, HALF_PI]))
        up = 2.0 + 0.6 * np.sin(0.5 * t + np.array([HALF_PI, 0.0]))
        up_d = 0.3 * np.cos(0.5 * t + np.array([HALF_PI, 0.0]))
        d = np.array([1.5, 1.8]) + np.array([0.3, 0.9]) * np.sin(t + np.array([0.0, HALF_PI]))
        z1 = x1 - xd
        ka, kb = xd - lo, up - xd
        kbar = np.sqrt(gamma + ((up_d - xd_d) / kb) ** 2 + ((xd_d - lo_d) / ka) ** 2)
        alpha = xd_d - (c1 + kbar) * z1
        h = (z1 > 0).astype(float)
        coupling = (h / (kb**2 - z1**2) + (1 - h) / (ka**2 - z1**2)) * z1
        z2 = x2 - alpha
        Z = np.concatenate([x1, x2, xd_d, xd_dd, alpha])
        phi = np.exp(-np.sum((Z - centres) ** 2, axis=1) / (2 * width**2))
        squash = np.tanh(z2 / d0)
        N, M = model(x1, x2)
        u0 = -np.linalg.solve(M, N + W.T @ phi + Dhat * squash + coupling + c2 * z2)
        u = np.clip(u0, -24.0, 24.0)
        x2_dot = N + M @ u + d
        W_dot = Gamma1 * (np.outer(phi, z2) - eta1 * W)
        Dhat_dot = Gamma2 * (z2 @ squash - eta2 * Dhat)
        return np.concatenate([x2, x2_dot, W_dot.ravel(), [Dhat_dot]])

    return f


def solve_ivp_run(f, s0, grid, method="RK45", rtol=1e-6, atol=1e-8):
    """x1 on the grid [rad], shape (len(grid), 2)."""
    from scipy.integrate import solve_ivp

    sol = solve_ivp(f, (grid[0], grid[-1]), s0, method=method, t_eval=grid, rtol=rtol, atol=atol)
    if sol.status != 0:
        raise RuntimeError(sol.message)
    return sol.y[0:2].T


def python_control_run(f, s0, grid, rtol=1e-6, atol=1e-8):
    """The same closed loop as a python-control nonlinear system without inputs."""
    import control as ct

    sys = ct.nlsys(lambda t, x, u, params: f(t, x), lambda t, x, u, params: x[0:2],
                   states=s0.size, inputs=0, outputs=2, name="heli_case1")
    resp = ct.input_output_response(sys, grid, 0, X0=s0, solve_ivp_method="RK45",
                                    solve_ivp_kwargs={"rtol": rtol, "atol": atol})
    return np.asarray(resp.outputs).T
