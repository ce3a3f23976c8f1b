"""``heli identify RECORD --out DIR``: the plant option it writes runs, the report says what was fixed and found."""

from __future__ import annotations

import json

import pytest
import yaml

from heli_cli.identify.report import check_out
from heli_cli.model.plant import PlantParams
from in_process import heli_main
from tests.identify.records import frames

#: the module's fixtures are made once: all its tests on one xdist worker (pyproject: --dist loadgroup)
pytestmark = pytest.mark.xdist_group(__name__)


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    """One identification with the yaw inertia freed (not identifiable on Table 1's plant: m l^2 is tiny)."""
    folder = tmp_path_factory.mktemp("identify")
    a, b = frames()
    a.to_csv(folder / "a.csv", index=False)
    b.to_parquet(folder / "b.parquet")
    done = heli_main("identify", str(folder / "a.csv"), "--out", str(folder / "out"), "--validate",
                     str(folder / "b.parquet"), "--free", "J_oyy", "--fix", "g_o=9.8")
    return folder, done


def test_writes_plant_report_and_figure(identified):
    folder, done = identified
    assert done.returncode == 0, done.stderr
    out = folder / "out"
    plant = yaml.safe_load((out / "plant" / "identified.yaml").read_text())
    assert plant["defaults"] == ["base_plant", "_self_"]
    assert [k for k in plant if k != "defaults"] == list(PlantParams.names())
    report = json.loads((out / "identify.json").read_text())
    assert report["fixed"] == {"M_o": 1.075, "l_o": 0.002, "g_o": 9.8}
    # the yaw row's scale is free: none of its parameters is identifiable, their ratios are
    assert report["not_identifiable"] == ["J_oyy", "D_oyy", "K_oyp", "K_oyy"]
    assert report["parameters"]["J_oyy"]["identifiable"] is False
    assert all(report["parameters"][n]["identifiable"] for n in ("J_opp", "D_opp", "K_opp", "K_opy"))
    for ratio in ("D_oyy/J_yaw", "K_oyp/J_yaw"):
        assert report["combinations"][ratio]["standard_error"] < 0.05 * abs(report["combinations"][ratio]["value"])
    assert report["fit_percent"]["equation_error_start"]["yaw"] > 50
    lo, hi = report["parameters"]["K_opp"]["ci95"]
    assert lo < plant["K_opp"] < hi
    assert report["fit_percent"]["validation"]["file"] == "b.parquet"
    assert min(report["fit_percent"]["validation"]["pitch"], report["fit_percent"]["validation"]["yaw"]) > 95
    assert (out / "identify.png").read_bytes()[:4] == b"\x89PNG"
    assert f"plant: {out}/plant/identified.yaml" in done.stdout
    assert "not identifiable from this record: J_oyy, D_oyy, K_oyp, K_oyy" in done.stdout


def test_identified_plant_runs(identified, tmp_path):
    folder, _ = identified
    done = heli_main("run", "--config-dir", str(folder / "out"), "plant=identified", "sim.T=0.05",
                     "rerun.enabled=false", "output.summary=false", f"hydra.run.dir={tmp_path / 'run'}")
    assert done.returncode == 0, done.stderr
    snapshot = yaml.safe_load((tmp_path / "run" / ".hydra" / "config.yaml").read_text())
    written = yaml.safe_load((folder / "out" / "plant" / "identified.yaml").read_text())
    assert snapshot["plant"] == {k: v for k, v in written.items() if k != "defaults"}


def test_an_earlier_output_may_be_written_again_a_changed_one_not(identified, tmp_path):
    folder, _ = identified
    assert check_out(folder / "out") == folder / "out"
    (folder / "out" / "plant" / "mine.yaml").write_text("x: 1\n")
    try:
        with pytest.raises(Exception, match="not an earlier heli identify output"):
            check_out(folder / "out")
    finally:
        (folder / "out" / "plant" / "mine.yaml").unlink()
