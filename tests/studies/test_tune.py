"""The tuning study (``heli experiment tune_gains``): a multi-objective search with Hydra's Optuna sweeper (NSGA-II,
seeded) over c1, c2, its feasible Pareto front, the knee it chooses, and the rig_gains grid it is compared with;
and the two-objective plumbing it stands on (a list ``objective``, one direction per metric)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.studies.tune import (corner_gains, dominated, evaluations_to_reach, feasible, knee, objective,
                                   objective_names, search_box, trial_rows)

pytest.importorskip("hydra_plugins.hydra_optuna_sweeper")

NAMES = ["rmse_z1", "control_energy"]


def heli(*args: str):
    return CliRunner().invoke(app, list(args))


def _dominates(a, b) -> bool:
    return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))


def test_dominated_and_the_knee_on_a_known_front():
    pts = np.array([[1.0, 9.0], [2.0, 4.0], [3.0, 3.5], [9.0, 1.0], [3.0, 5.0], [2.0, 4.0]])
    assert dominated(pts).tolist() == [False, False, False, False, True, False]  # equal points dominate neither
    front = pts[~dominated(pts)]
    assert knee(front) == 1  # scaled by 8 on both: (0.125, 0.375) is nearer to (0, 0) than (0.25, 0.3125)


def test_objectives_and_feasibility_of_a_run():
    metrics = {"rmse_z1_1": 0.1, "rmse_z1_2": 0.3, "control_energy_1": 10.0, "control_energy_2": 30.0,
               "time_outside_1": 0.0, "time_outside_2": 0.0}
    assert objective(metrics, "rmse_z1") == pytest.approx(0.2) and objective(metrics, "control_energy_2") == 30.0
    assert feasible("ok", metrics) and not feasible("barrier_crossed", metrics)
    assert not feasible("ok", {**metrics, "time_outside_2": 0.01})
    assert objective_names(["case=1", "objective=[rmse_z1,control_energy]"]) == NAMES


def test_evaluations_to_reach_counts_the_first_feasible_trial_no_worse_in_both():
    trials = pd.DataFrame({"trial": [1, 2, 3, 4], "rmse_z1": [0.1, 0.3, 0.2, 0.15],
                           "control_energy": [1.0, 5.0, 4.0, 3.0], "feasible": [False, True, True, True]})
    assert evaluations_to_reach(trials, NAMES, [0.2, 4.0]) == 3
    assert evaluations_to_reach(trials, NAMES, [0.1, 1.0]) is None


def test_a_repeated_trial_is_on_the_front_once_and_an_infeasible_one_never():
    table = pd.DataFrame({"path": [f"sw/{k}_x" for k in range(4)], "controller.c1.0": [5.0, 9.0, 5.0, 20.0],
                          "status": ["ok", "ok", "ok", "barrier_crossed"], "rmse_z1_1": [0.2, 0.1, 0.2, 0.01],
                          "rmse_z1_2": [0.2, 0.1, 0.2, 0.01], "control_energy_1": [1.0, 2.0, 1.0, 0.1],
                          "control_energy_2": [1.0, 2.0, 1.0, 0.1], "time_outside_1": 0.0, "time_outside_2": 0.0})
    trials = trial_rows(table, NAMES, ["controller.c1.0"])
    assert trials["repeats"].tolist() == [0, 0, 1, 0]
    assert trials["front"].tolist() == [True, True, False, False] and trials["feasible"].tolist() == [True] * 3 + [False]


def test_the_grid_choice_at_a_corner_of_the_search_box():
    box = search_box(["controller.c1.0=tag(log,interval(5.0,20.0))", "controller.c1.1=interval(7.5, 30)",
                      "controller.c2.0=tag(log,interval(7.5,30.0))", "controller.c2.1=tag(log,interval(7.5,30.0))",
                      "sim.T=10"])
    assert box == {"controller.c1.0": (5.0, 20.0), "controller.c1.1": (7.5, 30.0), "controller.c2.0": (7.5, 30.0),
                   "controller.c2.1": (7.5, 30.0)}
    assert len(corner_gains({"controller.c1": "[5.0,7.5]", "controller.c2": "[30.0,30.0]"}, box)) == 4
    assert corner_gains({"controller.c1": "[10.0,15.0]", "controller.c2": "[15.0,30.0]"}, box) == ["controller.c2.1"]


def test_a_job_with_two_objectives_returns_both_and_inf_for_both_when_not_ok():
    from heli_cli.launch.task import objective_value

    payload = {"status": "ok", "metrics": {"rmse_z1_1": 0.1, "rmse_z1_2": 0.3, "control_energy_1": 2.0,
                                           "control_energy_2": 4.0}}
    values = objective_value(payload, ["rmse_z1", "control_energy"])
    assert [float(v) for v in values] == [pytest.approx(0.2), 3.0] and values.status == "ok"
    assert float(objective_value(payload, "rmse_z1_2")) == 0.3
    crossed = objective_value({**payload, "status": "barrier_crossed"}, ["rmse_z1", "control_energy"])
    assert list(crossed) == [math.inf, math.inf] and crossed.status == "barrier_crossed"


def test_a_multi_objective_search_names_its_pareto_trials_in_one_line(tmp_path):
    from heli_cli.launch.sweep import search_best

    (tmp_path / "optimization_results.yaml").write_text(
        "name: optuna\nsolutions:\n- params: {controller.c1.0: 5.0}\n  values: [0.1, 2.0]\n"
        "- params: {controller.c1.0: 9.0}\n  values: [0.05, 3.0]\n")
    line = search_best(tmp_path)
    assert line.startswith("search: 2 Pareto-optimal trial(s); ") and line.endswith("optimization_results.yaml")


SEARCH = ("hydra/sweeper=optuna", "hydra/sweeper/sampler=nsgaii", "hydra.sweeper.sampler.seed=0",
          "hydra.sweeper.n_trials=2", "controller.c1.0=interval(5,20)", "sim.T=0.2", "rerun.enabled=false",
          "hydra.sweep.dir=sw")


@pytest.mark.parametrize("overrides, message", [
    (("hydra.sweeper.direction=[minimize,minimize]", "objective=rmse_z1"),
     "objective: names 1 metric(s) and hydra.sweeper.direction 2"),
    (("hydra.sweeper.direction=[minimize,maximize]", "objective=[rmse_z1,control_energy]"),
     "hydra.sweeper.direction: must be minimize (or a list of minimize, one per objective)"),
    (("hydra.sweeper.direction=[minimize,minimize]", "objective=[rmse_z1,nope]"),
     "objective: 'nope' is not a metric a sweep minimises; allowed: rmse_z1_1,"),
])
def test_a_two_objective_search_is_refused_in_one_line(in_tmp, overrides, message):
    result = heli("run", "-m", *SEARCH, *overrides)
    assert result.exit_code == 2
    assert message in result.output and len(result.output.strip().splitlines()) == 1, result.output
    assert not (in_tmp / "sw").exists()


#: A small study: 4 trials of 0.2 s in generations of 2, then the 9 grid runs.
SMALL = ("sim.T=0.2", "hydra.sweeper.n_trials=4", "hydra.sweeper.n_jobs=2", "hydra.sweeper.sampler.population_size=2")


@pytest.mark.slow  # a real sweep of 4 trials and 9 grid runs: about 10 s
def test_a_small_tuning_study_writes_a_non_dominated_front_and_chooses_its_knee(in_tmp):
    result = heli("experiment", "tune_gains", *SMALL)
    assert result.exit_code == 0, result.output
    assert "Pareto-optimal trial(s); " in result.output
    (sweep,) = (in_tmp / "outputs" / "experiments" / "tune_gains").glob("*/*")
    tables = sweep / "tables"
    for name in ("pareto.csv", "pareto.md", "trials.csv", "grid.csv", "grid.md", "claims.md"):
        assert (tables / name).is_file() and f"wrote {tables / name}" in result.output
    assert (sweep / "figures" / "pareto.png").is_file() and (sweep / "figures" / "pareto.pdf").is_file()
    trials = pd.read_csv(tables / "trials.csv")
    assert trials["trial"].tolist() == [1, 2, 3, 4]
    assert trials["controller.c1.0"].between(5.0, 20.0).all() and trials["controller.c2.1"].between(7.5, 30.0).all()
    feasible_pts = trials[trials["feasible"]]
    front = pd.read_csv(tables / "pareto.csv")
    assert len(front) and set(front["trial"]) == set(trials.loc[trials["front"], "trial"])
    points = front[NAMES].to_numpy()
    for a in points:  # no front point dominates another, and every feasible trial off the front is dominated
        assert not any(_dominates(b, a) for b in points)
    for _, row in feasible_pts[~feasible_pts["front"]].iterrows():
        assert any(_dominates(p, row[NAMES].to_numpy()) for p in points)
    chosen = front[front["chosen"]]
    assert len(chosen) == 1 and chosen["trial"].item() in set(front["trial"])
    assert chosen["trial"].item() == front["trial"].iloc[knee(points)]
    grid = pd.read_csv(tables / "grid.csv")
    assert len(grid) == 9 and grid["controller.c1"].nunique() == 3 and grid["controller.c2"].nunique() == 3
    claims = (tables / "claims.md").read_text()
    assert f"trial {chosen['trial'].item()}," in claims and "rig_gains_adaptive` (9 evaluations" in claims
    assert "NSGAIISampler (seed 0, population_size 2), 4 trials in batches of 2" in claims
