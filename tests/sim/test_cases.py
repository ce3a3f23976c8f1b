"""The paper's three cases over 40 s, with Table 1 and Section 4 settings: what the simulation shows.

These are the project's findings, not the paper's claims (see docs/paper-reading.md
and the claims report): with the printed parameters, Case 2 stays inside the
envelope too.
"""

import numpy as np
import pytest

from heli_cli.metrics.core import compute_metrics
from heli_cli.sim.simulate import simulate

#: the module's fixtures are made once: all its tests on one xdist worker (pyproject: --dist loadgroup)
pytestmark = pytest.mark.xdist_group(__name__)


@pytest.fixture(scope="module")
def runs():
    from heli_cli.config.compose import compose_config
    from heli_cli.config.build import build_experiment

    out = {}
    for case in ("1", "2", "3"):
        exp = build_experiment(compose_config(f'case="{case}"'))
        traj = simulate(exp.loop, exp.initial_state, exp.solver)
        out[case] = (traj, compute_metrics(traj))
    return out


@pytest.mark.parametrize("case", ["1", "2", "3"])
def test_every_case_reaches_the_horizon_inside_the_envelope(runs, case):
    traj, m = runs[case]
    assert m["status"] == "ok" and traj.t[-1] == pytest.approx(40.0)
    assert m["time_outside_1"] == m["time_outside_2"] == 0.0
    assert m["max_abs_xi_1"] < 1 and m["max_abs_xi_2"] < 1


@pytest.mark.parametrize("case", ["1", "2"])
def test_saturated_cases_command_beyond_the_limit_and_apply_within(runs, case):
    traj, m = runs[case]
    assert m["max_abs_u0_1"] > 24.0 and m["max_abs_u_1"] == pytest.approx(24.0)
    assert np.all(np.abs(traj["u"]) <= 24.0)
    late = traj.t >= 10.0
    assert np.all(np.abs(traj["u0"][late]) < 24.0)  # saturation only in the start-up transient


def test_case3_applies_its_overshoot(runs):
    traj, m = runs["3"]
    assert m["max_abs_u_1"] > 24.0 and m["saturated_fraction_1"] == 0.0
    np.testing.assert_array_equal(traj["u"], traj["u0"])


def test_tracking_converges_in_every_case(runs):
    for _, m in runs.values():
        assert m["max_abs_z1_late_1"] < 0.01 and m["max_abs_z1_late_2"] < 0.01
