"""Plant dynamics (1)-(7) against hand computations written out term by term."""

import math

import numpy as np
import pytest

from heli_cli.model.plant import PlantParams, acceleration, drift, input_matrix, input_matrix_determinant_bound, saturate

P = PlantParams()


def hand_acceleration(theta, psi_dot, theta_dot, vp, vy, d=(0.0, 0.0)):
    """Eqs. (1) and (2) typed in from the paper with Table 1 numbers."""
    Jp, Jy, M, Dp, Dy, l, Kpp, Kpy, Kyp, Kyy, g = 0.0215, 0.0237, 1.075, 0.0071, 0.0220, 0.002, 0.022, 0.0221, -0.0227, 0.0022, 9.8
    s, c = math.sin(theta), math.cos(theta)
    pitch = (-M * g * l * c - Dp * theta_dot - M * l**2 * psi_dot**2 * s * c) / (Jp + M * l**2) + (Kpp * vp + Kpy * vy) / (Jp + M * l**2)
    yaw = (-Dy * psi_dot + 2 * M * l**2 * psi_dot * theta_dot * s * c) / (Jy + M * l**2 * c**2) + (Kyp * vp + Kyy * vy) / (Jy + M * l**2 * c**2)
    return pitch + d[0], yaw + d[1]


@pytest.mark.parametrize("theta,psi,theta_dot,psi_dot,vp,vy", [
    (0.3, 0.1, 0.2, -0.4, 1.5, -2.0),
    (-1.0, 2.0, -3.0, 5.0, 24.0, 24.0),
    (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
])
def test_acceleration_matches_hand_computation(theta, psi, theta_dot, psi_dot, vp, vy):
    got = acceleration(P, np.array([theta, psi]), np.array([theta_dot, psi_dot]), np.array([vp, vy]), np.array([0.1, -0.2]))
    want = hand_acceleration(theta, psi_dot, theta_dot, vp, vy, d=(0.1, -0.2))
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)


def test_gravity_at_level_pitch_is_mgl_over_inertia():
    # at rest and level, only gravity acts: -M g l / (J_opp + M l^2) = -0.02107 / 0.0215043
    n = drift(P, np.zeros(2), np.zeros(2))
    assert n[0] == pytest.approx(-1.075 * 9.8 * 0.002 / (0.0215 + 1.075 * 0.002**2), rel=1e-12)
    assert n[1] == 0.0


@pytest.mark.parametrize("theta", [-0.8, 0.0, 0.4, 1.2])
def test_pitch_voltage_holds_angle_against_gravity(theta):
    # V_p = M g l cos(theta) / K_opp with V_y = 0 balances gravity: theta'' = 0 at rest
    vp = 1.075 * 9.8 * 0.002 * math.cos(theta) / 0.022
    acc = acceleration(P, np.array([theta, 0.0]), np.zeros(2), np.array([vp, 0.0]), np.zeros(2))
    assert acc[0] == pytest.approx(0.0, abs=1e-14)
    # both axes at rest need u = -M^{-1} N: then x2' = 0 on both axes
    x1 = np.array([theta, 0.3])
    u = -np.linalg.solve(input_matrix(P, x1), drift(P, x1, np.zeros(2)))
    np.testing.assert_allclose(acceleration(P, x1, np.zeros(2), u, np.zeros(2)), 0.0, atol=1e-14)


def test_broadcasting_matches_pointwise():
    rng = np.random.default_rng(1)
    x1, x2, u = rng.normal(size=(5, 2)), rng.normal(size=(5, 2)), rng.normal(size=(5, 2))
    stacked = acceleration(P, x1, x2, u, np.zeros((5, 2)))
    for k in range(5):
        np.testing.assert_allclose(stacked[k], acceleration(P, x1[k], x2[k], u[k], np.zeros(2)), rtol=1e-14)


def test_determinant_bound_is_the_minimum_over_pitch():
    thetas = np.linspace(-np.pi, np.pi, 721)
    dets = np.abs(np.linalg.det(input_matrix(P, np.stack([thetas, np.zeros_like(thetas)], -1))))
    assert input_matrix_determinant_bound(P) == pytest.approx(dets.min(), rel=1e-9)


def test_saturation_clips_per_channel():
    np.testing.assert_array_equal(saturate(np.array([30.0, -30.0]), np.array([-24.0, -10.0]), np.array([24.0, 10.0])), [24.0, -10.0])
    np.testing.assert_array_equal(saturate(np.array([3.0, -3.0]), -24.0, 24.0), [3.0, -3.0])
