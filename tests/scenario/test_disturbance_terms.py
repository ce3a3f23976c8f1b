"""Composable disturbances: pulses with rect or tanh edges, bias, noise on top of any option."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from heli_cli.config.build import ConfigError, build_disturbance
from heli_cli.config.compose import compose_config

from paths import ROOT

GUSTS = ("disturbance.pulses=[{axis:pitch,amplitude:-18,start:8,duration:0.4,edge:tanh,eps:0.02},"
         "{axis:yaw,amplitude:8,start:15,duration:0.5}]")


def dist_for(*overrides):
    return build_disturbance(compose_config(*overrides).disturbance)


def paper(t):
    return np.stack([1.5 + 0.3 * np.sin(t), 1.8 + 0.9 * np.sin(t + 1.5707963267948966)], axis=-1)


def test_tanh_and_rect_pulses_by_hand():
    d = dist_for("disturbance=none", GUSTS)
    t = np.array([7.0, 8.0, 8.2, 8.4, 15.0, 15.25, 15.5, 16.0])
    v = d.evaluate(t)
    half = lambda s, e, tt: 0.5 * (math.tanh((tt - s) / 0.02) - math.tanh((tt - e) / 0.02))
    np.testing.assert_allclose(v[:4, 0], [-18 * half(8, 8.4, x) for x in t[:4]], rtol=1e-14, atol=1e-300)
    assert v[1, 0] == pytest.approx(-9.0, rel=1e-6)  # half amplitude at the edge
    assert v[2, 0] == pytest.approx(-18.0 * math.tanh(10.0), rel=1e-14)
    np.testing.assert_array_equal(v[4:, 1], [8.0, 8.0, 0.0, 0.0])  # rect: on [15, 15.5)
    np.testing.assert_array_equal(v[4:, 0], 0.0)
    np.testing.assert_allclose(v[:4, 1], 0.0, atol=0)


def test_terms_add_to_the_paper_sinusoid_and_scale_multiplies_all():
    t = np.linspace(0, 20, 2001)
    base = dist_for("disturbance=paper").evaluate(t)
    gusts = dist_for("disturbance=none", GUSTS).evaluate(t)
    both = dist_for("disturbance=paper", GUSTS, "disturbance.bias=[0.5,-0.25]", "disturbance.scale=2").evaluate(t)
    np.testing.assert_allclose(both, 2 * (base + gusts + [0.5, -0.25]), rtol=1e-14, atol=1e-14)


def test_direction_vector_and_noise_term():
    d = dist_for("disturbance=none", "disturbance.pulses=[{direction:[0.6,-0.8],amplitude:5,start:1,duration:1}]",
                 "disturbance.noise={std:[0.5,0.5],seed:3}")
    noise = dist_for("disturbance=noise", "disturbance.seed=3")
    t = np.array([0.5, 1.5])
    np.testing.assert_allclose(d.evaluate(t) - noise.evaluate(t), [[0, 0], [3.0, -4.0]], atol=1e-12)


def test_presets_unchanged_bit_for_bit():
    t = np.arange(0, 40001) * 1e-3
    np.testing.assert_array_equal(dist_for("disturbance=paper").evaluate(t), paper(t))
    np.testing.assert_array_equal(dist_for("disturbance=paper", "disturbance.pulses=[]").evaluate(t), paper(t))
    pp = dist_for("disturbance=paper_plus_pulse", "disturbance.pulse_magnitude=3").evaluate(t)
    on = (t >= 8.92477796076938) & (t < 9.92477796076938)
    np.testing.assert_array_equal(pp, paper(t) + np.where(on[:, None], [-3.0, -0.0], 0.0))


def test_shipped_paper_gusts_equals_the_command_line():
    t = np.linspace(0, 20, 4001)
    np.testing.assert_array_equal(dist_for("disturbance=paper_gusts").evaluate(t), dist_for(GUSTS).evaluate(t))


@pytest.mark.parametrize("override,key", [
    ("disturbance.pulses=[{amplitude:1,start:0,duration:1}]", "disturbance.pulses[0].axis"),
    ("disturbance.pulses=[{axis:roll,amplitude:1}]", "disturbance.pulses[0].axis"),
    ("disturbance.pulses=[{axis:yaw,amplitude:1,duration:0}]", "disturbance.pulses[0].duration"),
    ("disturbance.pulses=[{axis:yaw,edge:smooth}]", "disturbance.pulses[0].edge"),
    ("disturbance.pulses=[{axis:yaw,edge:tanh,eps:0}]", "disturbance.pulses[0].eps"),
    ("disturbance.pulses=[{axis:yaw,direction:[1,0]}]", "disturbance.pulses[0].axis"),
])
def test_bad_pulse_names_its_key(override, key):
    with pytest.raises(ConfigError) as err:
        dist_for(override)
    assert err.value.key == key


def test_docs_example_runs_from_the_shell_as_written(tmp_path):
    page = (ROOT / "docs" / "configuration.md").read_text()
    (line,) = [ln for ln in page.splitlines() if ln.startswith("heli run") and "disturbance.pulses=" in ln]
    command = line.split("#")[0].strip()
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    proc = subprocess.run(["bash", "-c", command], cwd=tmp_path, capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    (run_dir,) = [p.parent for p in tmp_path.glob("outputs/**/.hydra")]
    assert json.loads((run_dir / "metrics.json").read_text())["status"] == "ok"
    frame = pd.read_parquet(run_dir / "timeseries.parquet").set_index("t")
    at = frame.index[np.argmin(np.abs(frame.index - 8.2))]
    assert frame.loc[at, "d_1"] == pytest.approx(paper(at)[0] - 18 * math.tanh(10.0), rel=1e-12)
    at = frame.index[np.argmin(np.abs(frame.index - 15.2))]
    assert frame.loc[at, "d_2"] == pytest.approx(paper(at)[1] + 8.0, rel=1e-12)


def test_compiled_equals_numpy_with_smooth_and_rect_gusts(experiment_for):
    from heli_cli.sim.compiled import simulate_compiled
    from heli_cli.sim.integrate import simulate_rk4
    from tests.sim.test_compiled import assert_same

    e = experiment_for("disturbance.pulses=[{axis:pitch,amplitude:-18,start:0.1,duration:0.2,edge:tanh,eps:0.02},"
                       "{direction:[0.5,0.5],amplitude:8,start:0.25,duration:0.1}]", "sim.T=0.5")
    assert_same(simulate_compiled(e.loop, e.initial_state, e.solver), simulate_rk4(e.loop, e.initial_state, e.solver))
