# Virtual-control gain c1 = (c11, c12) of (26): half, the paper's and double its
# value, each with three RBF centre draws (seeds); the table pools the seeds.
description: Gain c1 of (26) at 0.5x, 1x, 2x the paper's, 3 RBF seeds each (mean, std over seeds)
estimate: about 15 s on 2 cores
overrides:
  - case=1
  - controller.c1=[5.0,7.5],[10.0,15.0],[20.0,30.0]
  - controller.rbf.seed=0,1,2
tables:
  - name: gain_seeds
    columns: [rmse_z1_*, max_abs_z1_late_*, min_margin_*, max_abs_u0_*, saturated_fraction_*]
    group_by: [controller.c1]
    agg: [mean, std]
    formats: [csv, md, latex]
    precision: 4
  - name: gain_seeds_jobs
    columns: [controller.c1, controller.rbf.seed, status, rmse_z1_*, max_abs_z1_late_*, saturated_fraction_*]
    formats: [csv]
post: [print_table]
