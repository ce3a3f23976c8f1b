# Tuning the adaptive controller's design gains (docs/tuning.md): c1 of (26) and diag(c2) of (33),
# each axis searched on a log scale over 0.5x-2x the paper's Case 1 gains (c1 = (10, 15),
# c2 = (15, 15)), the box of the rig_gains grid (experiments/rig_gains_adaptive.yaml).
# Hydra's Optuna sweeper with NSGA-II (seeded: the study is reproducible), two objectives, both
# minimised: the tracking RMSE rmse_z1 [rad] and the control energy control_energy [V^2 s] (each the
# mean of the two axes). The envelope is a constraint: a trial that is not ok (its barrier crossed)
# returns +inf for both, and the front holds the feasible trials only.
# 128 trials of 10 s on the paper's plant (Case 1) in generations of 16, then the 9 grid points;
# about 1 min on 2 cores. Longer runs: heli experiment tune_gains sim.T=40 hydra.sweeper.n_trials=256
# Post step tune (heli_cli/studies/tune.py): the front, the chosen point (the knee), the grid.
description: Tune c1, c2 on Case 1 with Optuna NSGA-II - RMSE vs control energy, envelope kept; 128 trials of 10 s + 9 grid runs, about 1 min
estimate: about 1 min on 2 cores
overrides:
  - case=1
  - sim.T=10
  - rerun.enabled=false
  - output.timeseries=false
  - hydra/sweeper=optuna
  - hydra/sweeper/sampler=nsgaii
  - hydra.sweeper.sampler.seed=0
  - hydra.sweeper.sampler.population_size=16
  - hydra.sweeper.n_trials=128
  - hydra.sweeper.n_jobs=16
  - hydra.sweeper.direction=[minimize,minimize]
  - objective=[rmse_z1,control_energy]
  - controller.c1.0=tag(log,interval(5.0,20.0))
  - controller.c1.1=tag(log,interval(7.5,30.0))
  - controller.c2.0=tag(log,interval(7.5,30.0))
  - controller.c2.1=tag(log,interval(7.5,30.0))
tables:
  - name: tune_trials
    columns: [controller.c1.0, controller.c1.1, controller.c2.0, controller.c2.1, status, rmse_z1_1, rmse_z1_2,
              control_energy_1, control_energy_2, time_outside_1, time_outside_2]
    formats: [csv]
post: [tune]
