"""The rig study: the sample-time frontier and claims from a known table, and `heli experiment rig` end to end."""

from __future__ import annotations

import math

import pandas as pd

from heli_cli.studies.rig import rig_claims, rig_points, sample_time_frontier
from tests.sinks.test_markup import assert_rectangular

SAMPLE_TIMES = (0.0005, 0.001, 0.002, 0.005, 0.01, 0.02)


def synthetic_table():
    """full keeps the envelope up to 5 ms and crosses its barrier at 10 ms; pd leaves it at 1 kHz already."""
    rows = []
    for ts in SAMPLE_TIMES:
        full_ok = ts <= 0.005
        rows.append({"controller": "full", "controller.sample_time": ts, "sensors": "encoder",
                     "status": "ok" if full_ok else "barrier_crossed", "time_outside_1": 0.0,
                     "margin": 0.1 - ts if full_ok else 1e-5})
        pd_ok = ts < 0.001
        rows.append({"controller": "pd", "controller.sample_time": ts, "sensors": "encoder", "status": "ok",
                     "time_outside_1": 0.0 if pd_ok else 0.2, "margin": 0.05 if pd_ok else -0.01})
    frame = pd.DataFrame(rows)
    frame["time_outside_2"] = 0.0
    frame["min_margin_lower_1"] = frame.pop("margin")
    for col in ("min_margin_lower_2", "min_margin_upper_1", "min_margin_upper_2"):
        frame[col] = 1.0
    return frame


def test_frontier_and_claims_from_a_known_table():
    fr = sample_time_frontier(rig_points(synthetic_table())).set_index("controller")
    assert fr.loc["full", "keeps_1khz"] and fr.loc["full", "kept_up_to"] == 0.005
    assert fr.loc["full", "first_failure"] == 0.01 and fr.loc["full", "failure_status"] == "barrier_crossed"
    assert not fr.loc["pd", "keeps_1khz"] and fr.loc["pd", "kept_up_to"] == 0.0005
    assert math.isclose(fr.loc["pd", "margin_1khz"], -0.01)
    text = rig_claims(fr.reset_index())
    assert "guarantee (no envelope violation) holds on the rig at 1 kHz** with sensors=encoder" in text
    assert "| full | encoder | inside | 0.099 | 5 ms | 10 ms | barrier_crossed |" in text
    assert "| pd | encoder | **leaves** (ok) | -0.01 | 0.5 ms | 1 ms | ok |" in text
    assert_rectangular(text, 1)


def test_heli_experiment_rig_writes_its_figures_and_claims(tmp_path):
    from in_process import heli_main  # heli's main in this process: the study, not the process, is the point

    proc = heli_main("experiment", "rig", "sim.T=0.1", "controller=full", "controller.sample_time=0.001,0.01",
                     "sensors=encoder", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    (tables,) = list(tmp_path.glob("outputs/experiments/rig/*/*/tables"))
    for name in ("margin_vs_sample_time.png", "figure2_1khz.png"):
        assert (tables.parent / "figures" / name).is_file(), name
    for name in ("sample_time_frontier.csv", "claims.md", "rig.csv"):
        assert (tables / name).is_file(), name
    frame = pd.read_csv(tables / "rig.csv")
    assert sorted(frame["controller.sample_time"]) == [0.001, 0.01] and set(frame["status"]) == {"ok"}
    claims = (tables / "claims.md").read_text()
    margin = frame.loc[frame["controller.sample_time"] == 0.001, ["min_margin_lower_1", "min_margin_lower_2",
                                                                    "min_margin_upper_1", "min_margin_upper_2"]].min(axis=1)
    assert f"minimum margin {float(margin.iloc[0]):.4g} rad" in claims
