"""plant=aero: the Quanser Aero's numbers as its sources print them, and the paper's loop on it."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from heli_cli.model.plant import PlantParams
from heli_cli.sim.simulate import simulate

from paths import ROOT
from tests.model.hover import hover_voltage

#: Read off the sources conf/plant/aero.yaml names: the Aero parameter script (D, K) and the Aero 2 manual's
#: Table 2.2 (mass, centre-of-mass displacement, inertias).
CITED = {"D_opp": 0.0071116, "D_oyy": 0.0220, "K_opp": 0.0011, "K_opy": 0.0021, "K_oyp": -0.0027, "K_oyy": 0.0022,
         "M_o": 1.07, "l_o": 2.42e-3, "J_opp": 2.32e-2, "J_oyy": 2.38e-2, "g_o": 9.81}


def test_aero_states_every_plant_key_with_its_source():
    text = (ROOT / "conf" / "plant" / "aero.yaml").read_text()
    stated = {k: v for k, v in yaml.safe_load(text).items() if k != "defaults"}
    assert sorted(stated) == sorted(PlantParams.names())
    lines = {line.split(":")[0]: line for line in text.splitlines() if line.split(":")[0] in stated}
    assert all("read, " in lines[k] for k in stated)  # each number says where it is read from


def test_aero_composes_to_the_cited_values(compose_cfg):
    cfg = compose_cfg("plant=aero")
    assert {name: cfg.plant[name] for name in PlantParams.names()} == CITED
    assert list(cfg.saturation.low) == [-24.0, -24.0] and list(cfg.saturation.high) == [24.0, 24.0]  # the Aero 2's +-24 V


def test_the_paper_controller_runs_on_the_aero(experiment_for):
    ex = experiment_for('case="1"', "plant=aero", "sim.T=0.2")
    traj = simulate(ex.loop, ex.initial_state, ex.solver)
    assert traj.status == "ok" and np.all(np.abs(traj["u"]) <= 24.0 + 1e-9)
    # level hover from (1)-(2) by hand: V_p = M g l K_yy / (K_pp K_yy - K_py K_yp), V_y = -K_yp V_p / K_yy
    mgl = 1.07 * 9.81 * 2.42e-3
    det = 0.0011 * 0.0022 - 0.0021 * -0.0027
    assert hover_voltage(ex.loop.plant) == pytest.approx([mgl * 0.0022 / det, mgl * 0.0027 / det], rel=1e-12)
