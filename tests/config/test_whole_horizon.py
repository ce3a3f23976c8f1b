"""A horizon that is no whole number of recorded steps is refused, naming the nearest allowed (issue 28).

The run stops on its recording grid (``SolverSettings.grid``): ``sim.dt=0.003 sim.T=1`` would end at 0.99 s.
"""

from __future__ import annotations

import pytest

from heli_cli.config.build import build_solver
from heli_cli.config.compose import compose_config
from heli_cli.errors import ConfigError


def _solver(*overrides):
    return build_solver(compose_config('case="1"', *overrides).sim)


def test_a_horizon_between_recorded_steps_is_refused_with_the_nearest_allowed():
    with pytest.raises(ConfigError) as info:
        _solver("sim.dt=0.003", "sim.T=1")
    assert info.value.key == "sim.T"
    text = str(info.value)
    assert "sim.dt" in text and "sim.T=0.99 " in text and "sim.T=1.02" in text
    assert "\n" not in text


@pytest.mark.parametrize("overrides", [(), ("sim.T=0.2",), ("sim.dt=0.003", "sim.T=0.99"), ("sim.T=10.5",),
                                       ("sim.dt=0.0005", "sim.T=8"), ("sim.T=0.497", "sim.log_every=7")])
def test_a_whole_number_of_recorded_steps_ends_at_the_horizon(overrides):
    settings = _solver(*overrides)
    assert settings.grid()[-1] == pytest.approx(settings.horizon, abs=1e-12)


def test_the_command_line_refuses_it_in_one_line(tmp_path):
    from in_process import heli_main

    done = heli_main("run", "sim.dt=0.003", "sim.T=1", cwd=tmp_path)
    assert done.returncode != 0 and list(tmp_path.iterdir()) == []
    assert done.stderr.strip().splitlines() == [done.stderr.strip()]
    assert done.stderr.startswith("heli: error: sim.T: ")
