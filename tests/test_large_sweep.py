"""A 1000-job sweep table builds from synthetic job folders, every row and value in place."""

import numpy as np

from heli_cli.sweeps.collect import collect
from test_table import make_job

METRICS = [f"{name}_{axis}" for name in ("rmse_z1", "iae_z1", "itae_z1", "max_abs_z1", "max_abs_z1_late", "settling_time",
                                          "time_outside", "min_margin_lower", "min_margin_upper", "max_abs_xi", "max_abs_u0",
                                          "max_abs_u", "saturated_fraction", "control_energy", "total_variation_u")
           for axis in (1, 2)]


def test_thousand_job_sweep_table(tmp_path):
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "multirun.yaml").write_text("hydra:\n  overrides:\n    task: []\n")
    for job in range(1000):
        gain, seed = 5.0 + job // 10, job % 10
        metrics = {"t_end": 40.0, **{k: job + i / 100 for i, k in enumerate(METRICS)}}
        status = "diverged" if job % 97 == 0 else "ok"
        make_job(sweep / f"{job}_controller.c2=[{gain},{gain}],controller.rbf.seed={seed}",
                 [f"controller.c2=[{gain},{gain}]", f"controller.rbf.seed={seed}"], metrics, status=status, seed=seed)
    table = collect([sweep])
    assert len(table) == 1000
    table = table.sort_values("job").reset_index(drop=True)
    np.testing.assert_array_equal(table["job"], np.arange(1000))
    np.testing.assert_allclose(table["rmse_z1_1"], np.arange(1000))
    np.testing.assert_allclose(table["total_variation_u_2"], np.arange(1000) + (len(METRICS) - 1) / 100)
    assert (table["status"] == "diverged").sum() == len(range(0, 1000, 97))
    assert set(table["controller.rbf.seed"].astype(int)) == set(range(10))
