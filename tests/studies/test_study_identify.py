"""``heli experiment identify``: record the rig, identify it, design on the identified plant, run it on the rig."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from heli_cli.model.plant import PlantParams
from heli_cli.studies import identify as study

#: the module's fixtures are made once: all its tests on one xdist worker (pyproject: --dist loadgroup)
pytestmark = pytest.mark.xdist_group(__name__)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """The study on a short horizon (0.2 s runs) with a 6 s record (12 windows of 0.5 s)."""
    from typer.testing import CliRunner

    from heli_cli.cli.app import app

    folder = tmp_path_factory.mktemp("identify")
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(folder)
        mp.setattr(study, "RECORD_S", 6.0)
        result = CliRunner().invoke(app, ["experiment", "identify", "sim.T=0.2", "output.summary=false"])
    assert result.exit_code == 0, result.output
    (found,) = list((folder / "outputs" / "experiments" / "identify").glob("*/*"))
    return found


@pytest.mark.slow
def test_the_study_writes_the_identification_tables_and_claims(sweep):
    assert (sweep / "identify" / "plant" / "identified.yaml").is_file() and (sweep / "identify" / "identify.json").is_file()
    designs = pd.read_csv(sweep / "tables" / "designs.csv")
    assert list(designs["design"]) == ["Table 1", "identified", "exact"]
    claims = (sweep / "tables" / "claims.md").read_text()
    assert sum(line.startswith("| ") and "**" in line for line in claims.splitlines()) == 4
    assert "6 s at 0.01 s" in claims and "seeds 0 (fitted) and 1 (validation)" in claims


@pytest.mark.slow
def test_the_identified_plant_is_the_rig_and_the_claim_says_how_close(sweep):
    from heli_cli.model.quanser import plant_params

    rows = pd.read_csv(sweep / "tables" / "parameters.csv").set_index("quantity")
    rig = plant_params()
    for name in ("M_o", "l_o", "g_o", "J_oyy"):  # held at the rig's values (conf/plant/quanser.yaml's digits)
        assert rows.loc[name, "identified"] == rows.loc[name, "rig"] == pytest.approx(getattr(rig, name), rel=1e-6)
    combos = rows[rows.index.str.contains("/")]
    assert len(combos) == 7
    main = ["mgl/J_pitch", "D_opp/J_pitch", "K_opp/J_pitch", "D_oyy/J_yaw", "K_oyy/J_yaw"]  # the cross gains are small
    assert (combos.loc[main, "error_percent"].abs() <= 100 * study.COMBINATION_TOL).all(), combos
    within = bool((combos["error_percent"].abs() <= 100 * study.COMBINATION_TOL).all())
    (row,) = [line for line in (sweep / "tables" / "claims.md").read_text().splitlines() if "combinations" in line]
    assert ("**reproduced**" in row) is within


@pytest.mark.slow
def test_the_rows_of_the_sweep_jobs_are_their_metrics(sweep):
    designs = pd.read_csv(sweep / "tables" / "designs.csv").set_index("design")
    jobs = pd.read_csv(sweep / "metrics.csv")
    for design, nominal in (("Table 1", "paper"), ("exact", "same")):
        (job,) = jobs[jobs["controller/nominal"].astype(str) == nominal].itertuples()
        assert designs.loc[design, "status"] == job.status
        assert designs.loc[design, "rmse_z1_1"] == pytest.approx(job.rmse_z1_1, rel=1e-12)


@pytest.mark.slow
def test_a_nominal_set_key_by_key_is_the_controller_model(sweep):
    """``with_nominal``: the rig's own values give the exact design's run, Table 1's the Table 1 design's."""
    from heli_cli.sinks.run_folder import load_config_snapshot, read_metrics

    jobs = {p.name.split("controller-nominal=")[1].split(",")[0]: p for p in sweep.iterdir() if "controller-nominal=" in p.name}
    for nominal in ("same", "paper"):
        cfg = load_config_snapshot(jobs[nominal])
        plant = study.rig_of(cfg)[0] if nominal == "same" else PlantParams()
        got = study.run_metrics(study.with_nominal(cfg, plant))
        recorded = read_metrics(jobs[nominal])["metrics"]
        assert got["status"] == read_metrics(jobs[nominal])["status"]
        assert got["rmse_z1_1"] == recorded["rmse_z1_1"] and got["rmse_z1_2"] == recorded["rmse_z1_2"]


def test_claims_are_worded_from_their_evidence():
    parameters = [{"quantity": "mgl/J_pitch", "error_percent": 7.0}, {"quantity": "K_opp/J_pitch", "error_percent": 1.0}]
    good = {"status": "ok", "t_end": 1.0, "rmse_z1_1": 0.1, "rmse_z1_2": 0.1, "min_margin": 0.1, "time_outside": 0.0}
    designs = {"Table 1": dict(good, design="Table 1", rmse_z1_1=0.05), "identified": dict(good, design="identified"),
               "exact": dict(good, design="exact", rmse_z1_1=0.08)}
    fits = {"record": {"pitch": 95.0, "yaw": 96.0}, "validation": {"pitch": 85.0, "yaw": math.nan}}
    rows = [line for line in study.identify_claims(designs, parameters, fits, "# h").splitlines() if "**" in line]
    assert len(rows) == 4 and all("**not reproduced**" in row for row in rows), rows
    assert "mgl/J_pitch is off by +7.00 %" in rows[0]
    assert "RMSE is more than the tolerance" in rows[2]  # 0.1 > 1.1 x 0.08
    assert "tracks no worse on some axis" in rows[3]


@pytest.mark.parametrize("statuses", [("error", "ok"), ("ok", "missing")])
def test_a_job_without_a_result_identifies_nothing(tmp_path, capsys, statuses):
    from heli_cli.studies.steps import StudyContext

    table = pd.DataFrame([{"controller/nominal": nominal, "status": status, "path": str(tmp_path / nominal)}
                          for nominal, status in zip(("paper", "same"), statuses)])
    study.identify(StudyContext(None, tmp_path, table, out_dir=tmp_path / "tables"))
    assert "has no result" in capsys.readouterr().out and not any(tmp_path.iterdir())
