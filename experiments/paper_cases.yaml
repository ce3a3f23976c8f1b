# The paper's three simulation cases (Section 4) at its settings, T = 40 s:
# Case 1 full controller, Case 2 without the barrier, Case 3 without saturation handling.
#   heli experiment paper_cases                       # basic launcher, one job after the other
#   heli experiment paper_cases hydra/launcher=local_parallel
description: Cases 1-3 of Section 4 (full controller, no barrier, no saturation handling)
estimate: about 10 s on 2 cores
overrides:
  - case=1,2,3
tables:
  - name: paper_cases
    columns: [case, status, rmse_z1_1, rmse_z1_2, max_abs_z1_late_1, max_abs_z1_late_2,
              time_outside_1, time_outside_2, min_margin_lower_1, min_margin_lower_2,
              min_margin_upper_1, min_margin_upper_2, max_abs_u0_1, max_abs_u0_2,
              saturated_fraction_1, saturated_fraction_2]
    formats: [csv, md, latex, parquet]
    precision: 4
post: [print_table]
