"""A 1000-job sweep table builds from synthetic job folders, every row and value in place,
and the jobs without a folder are listed from the sweep's multirun.yaml."""

import time

import numpy as np

from heli_cli.tables.collect import collect
from test_readers_hostile import write_multirun
from test_table import make_job

METRICS = [f"{name}_{axis}" for name in ("rmse_z1", "iae_z1", "itae_z1", "max_abs_z1", "max_abs_z1_late", "settling_time",
                                          "time_outside", "min_margin_lower", "min_margin_upper", "max_abs_xi", "max_abs_u0",
                                          "max_abs_u", "saturated_fraction", "control_energy", "total_variation_u")
           for axis in (1, 2)]
NEVER_RAN = (10, 500, 999)


def test_thousand_job_sweep_table(tmp_path):
    sweep = tmp_path / "sweep"
    gains = [5.0 + g for g in range(100)]
    write_multirun(sweep, ["controller.c2=" + ",".join(f"[{g},{g}]" for g in gains), "controller.rbf.seed=range(0,10)"])
    for job in range(1000):
        gain, seed = 5.0 + job // 10, job % 10
        if job in NEVER_RAN:
            continue
        metrics = {"t_end": 40.0, **{k: job + i / 100 for i, k in enumerate(METRICS)}}
        status = "diverged" if job % 97 == 0 else "ok"
        make_job(sweep / f"{job}_controller.c2=[{gain},{gain}],controller.rbf.seed={seed}",
                 [f"controller.c2=[{gain},{gain}]", f"controller.rbf.seed={seed}"], metrics, status=status, seed=seed)
    started = time.perf_counter()
    table = collect([sweep])
    elapsed = time.perf_counter() - started
    assert len(table) == 1000
    table = table.sort_values("job").reset_index(drop=True)
    np.testing.assert_array_equal(table["job"], np.arange(1000))
    ran = ~table["job"].isin(NEVER_RAN)
    np.testing.assert_allclose(table["rmse_z1_1"][ran], np.arange(1000)[ran])
    np.testing.assert_allclose(table["total_variation_u_2"][ran], np.arange(1000)[ran] + (len(METRICS) - 1) / 100)
    assert (table["status"] == "diverged").sum() == len(range(0, 1000, 97))
    assert table.loc[~ran, "status"].tolist() == ["missing"] * 3
    assert table.loc[~ran, "controller.c2"].tolist() == ["[6.0,6.0]", "[55.0,55.0]", "[104.0,104.0]"]
    assert table.loc[~ran, "controller.rbf.seed"].tolist() == [0, 0, 9]
    assert set(table["controller.rbf.seed"].astype(int)) == set(range(10))
    assert elapsed < 60, f"collecting 1000 jobs took {elapsed:.1f} s"
