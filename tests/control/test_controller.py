"""u0 at t = 0 for each paper case against a hand evaluation of (33) / (52) with What = 0, Dhat = 0."""

import math

import numpy as np
import pytest

# Section 4 at t = 0: x_d = (0, 1.4), x_d' = (0.7, 0), lower = (-1.1, -0.7), lower' = (0.2, 0),
# upper = (2.6, 2.0), upper' = (0, 0.3); x1(0) = (0.5, 0.8), x2(0) = 0.
XD, XD_DOT = (0.0, 1.4), (0.7, 0.0)
KA, KB = (1.1, 2.1), (2.6, 0.6)
KA_DOT, KB_DOT = (0.7 - 0.2, 0.0), (0.0 - 0.7, 0.3)
X1 = (0.5, 0.8)
Jp, Jy, M, l, g, Kpp, Kpy, Kyp, Kyy = 0.0215, 0.0237, 1.075, 0.002, 9.8, 0.022, 0.0221, -0.0227, 0.0022


def hand_u0(c1, c2, barrier, robust_j=None):
    z1 = [X1[i] - XD[i] for i in range(2)]
    alpha, coupling = [], []
    for i in range(2):
        if barrier:
            kbar = math.sqrt(0.1 + (KB_DOT[i] / KB[i]) ** 2 + (KA_DOT[i] / KA[i]) ** 2)
            alpha.append(XD_DOT[i] - (c1[i] + kbar) * z1[i])
            k = KB[i] if z1[i] > 0 else KA[i]
            coupling.append(z1[i] / (k**2 - z1[i] ** 2))
        else:
            alpha.append(XD_DOT[i] - c1[i] * z1[i])
            coupling.append(z1[i])
    z2 = [0.0 - a for a in alpha]
    theta = X1[0]
    jp, jy = Jp + M * l**2, Jy + M * l**2 * math.cos(theta) ** 2
    n = [-M * g * l * math.cos(theta) / jp, 0.0]
    extra = [0.0, 0.0] if robust_j is None else [robust_j * z2[0], robust_j * z2[1]]  # Dhat = 0 kills (33)'s tanh term
    demand = [n[i] + coupling[i] + c2[i] * z2[i] + extra[i] for i in range(2)]
    a, b, c, d = Kpp / jp, Kpy / jp, Kyp / jy, Kyy / jy
    det = a * d - b * c
    return [-(d * demand[0] - b * demand[1]) / det, -(-c * demand[0] + a * demand[1]) / det]


CASES = {
    "1": dict(c1=(10, 15), c2=(15, 15), barrier=True),
    "2": dict(c1=(10, 15), c2=(15, 15), barrier=False),
    "3": dict(c1=(10, 18), c2=(20, 20), barrier=True, robust_j=0.5),
}


@pytest.mark.parametrize("case", ["1", "2", "3"])
def test_u0_at_start_matches_hand_evaluation(experiment_for, case):
    exp = experiment_for(f'case="{case}"')
    terms, u, _ = exp.loop.evaluate(0.0, exp.initial_state)
    np.testing.assert_allclose(terms.u0, hand_u0(**CASES[case]), rtol=1e-12)
    if case == "3":
        np.testing.assert_array_equal(u, terms.u0)  # no saturation in Case 3
    else:
        np.testing.assert_array_equal(u, np.clip(terms.u0, -24, 24))


def test_xi_at_start(experiment_for):
    exp = experiment_for('case="1"')
    terms, _, _ = exp.loop.evaluate(0.0, exp.initial_state)
    np.testing.assert_allclose(terms.xi, [0.5 / 2.6, -0.6 / 2.1])
    np.testing.assert_allclose(terms.ka, KA)
    np.testing.assert_allclose(terms.kb, KB)


def test_adaptive_laws_at_a_chosen_state(experiment_for):
    """(34) and (35) by hand at a state with non-zero What and Dhat."""
    exp = experiment_for('case="1"')
    loop = exp.loop
    rng = np.random.default_rng(3)
    W = rng.normal(scale=0.1, size=(64, 2))
    s = loop.pack([0.4, 1.2], [0.3, -0.2], W, 0.7)
    terms, _, _ = loop.evaluate(0.5, s)
    net = loop.controller.network
    Z = np.concatenate([[0.4, 1.2], [0.3, -0.2], 0.7 * np.array([math.cos(0.25), -math.sin(0.25)]),
                        -0.35 * np.array([math.sin(0.25), math.cos(0.25)]), terms.alpha])
    phi = np.array([math.exp(-np.sum((Z - c) ** 2) / (2 * 1.5**2)) for c in net.centres])
    np.testing.assert_allclose(terms.W_dot, 64.0 * (np.outer(phi, terms.z2) - 0.1 * W), rtol=1e-12, atol=1e-14)
    z2 = terms.z2
    want = 1.0 * (z2[0] * math.tanh(z2[0] / 0.5) + z2[1] * math.tanh(z2[1] / 0.5) - 0.05 * 0.7)
    assert float(terms.Dhat_dot) == pytest.approx(want, rel=1e-12)


def test_nominal_model_differs_from_plant_only_when_asked(experiment_for):
    same = experiment_for('case="1"', "plant.M_o=1.3")
    assert same.loop.controller.nominal == same.loop.plant
    mismatch = experiment_for('case="1"', "plant.M_o=1.3", "controller/nominal=paper")
    assert mismatch.loop.controller.nominal.M_o == 1.075 and mismatch.loop.plant.M_o == 1.3
    one_field = experiment_for('case="1"', "controller.nominal.K_opp=0.03")
    assert one_field.loop.controller.nominal.K_opp == 0.03 and one_field.loop.controller.nominal.M_o == 1.075


def test_rbf_centres_follow_seed_and_box(experiment_for):
    a, b = experiment_for('case="1"'), experiment_for('case="1"', "controller.rbf.seed=1")
    ca, cb = a.loop.controller.network.centres, b.loop.controller.network.centres
    assert ca.shape == (64, 10) and not np.allclose(ca, cb)
    half = np.repeat([1.5, 1.0, 0.7, 0.35, 1.0], 2)
    assert np.all(np.abs(ca) <= half)
    np.testing.assert_array_equal(ca, experiment_for('case="1"').loop.controller.network.centres)
