"""Barrier terms (22)-(29) against their formulas at hand-picked values."""

import math

import numpy as np
import pytest

from heli_cli.control.barrier import barrier_lyapunov, coupling_gain, normalised_error, rate_gain, side


def test_side_is_one_only_above_the_reference():
    np.testing.assert_array_equal(side(np.array([-0.1, 0.0, 0.1])), [0.0, 0.0, 1.0])


def test_xi_and_phi_use_the_bound_on_the_error_side():
    z1, ka, kb = np.array([0.5, -0.6]), np.array([1.1, 2.1]), np.array([2.6, 0.6])
    np.testing.assert_allclose(normalised_error(z1, ka, kb), [0.5 / 2.6, -0.6 / 2.1])
    np.testing.assert_allclose(coupling_gain(z1, ka, kb), [1 / (2.6**2 - 0.25), 1 / (2.1**2 - 0.36)])


def test_kbar_formula():
    got = rate_gain(np.array([0.1]), np.array([1.1]), np.array([2.6]), np.array([0.5]), np.array([-0.7]))
    assert got[0] == pytest.approx(math.sqrt(0.1 + (0.7 / 2.6) ** 2 + (0.5 / 1.1) ** 2))


def test_coupling_is_continuous_through_zero_error():
    ka, kb = np.array([0.3]), np.array([2.0])
    left, right = coupling_gain(-1e-9 * np.ones(1), ka, kb) * -1e-9, coupling_gain(1e-9 * np.ones(1), ka, kb) * 1e-9
    assert abs(left[0] - right[0]) < 1e-7


def test_barrier_equals_log_form_of_eq21_and_grows_without_bound():
    # (21) read as 1/2 ln(kb^2/(kb^2 - z^2)) above, 1/2 ln(ka^2/(ka^2 - z^2)) below
    z1, ka, kb = np.array([0.5, -0.6]), np.array([1.1, 2.1]), np.array([2.6, 0.6])
    want = 0.5 * math.log(2.6**2 / (2.6**2 - 0.25)) + 0.5 * math.log(2.1**2 / (2.1**2 - 0.36))
    assert barrier_lyapunov(normalised_error(z1, ka, kb)) == pytest.approx(want)
    near = barrier_lyapunov(np.array([[0.9, 0.0], [0.999, 0.0], [0.999999, 0.0]]))
    assert np.all(np.diff(near) > 0) and near[-1] > 6.0
    # Lemma 1: ln(q^2/(q^2-x^2)) <= x^2/(q^2-x^2)
    x = np.linspace(-0.99, 0.99, 99)
    assert np.all(np.log(1 / (1 - x**2)) <= x**2 / (1 - x**2) + 1e-15)
