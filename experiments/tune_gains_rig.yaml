# The tuning study of tune_gains.yaml on the rig (docs/rig.md, docs/tuning.md): the full controller on
# rig=quanser with encoders without noise, sampled at T_s = 20 ms (the largest sample time where the
# printed gains keep the envelope, with the smallest margin: experiments/rig.yaml), sim.dt = 0.5 ms.
# Same search box (0.5x-2x the paper's c1 and c2 on a log scale), NSGA-II seeded, RMSE vs control energy,
# the envelope a constraint (+inf for a trial that is not ok), then the 9 grid points of rig_gains_adaptive.
# 96 trials of 10 s in generations of 16 on the numpy digital loop, then the 9 grid points; about 4 min on 2 cores.
description: Tune c1, c2 on the rig (full, T_s = 20 ms) with Optuna NSGA-II - RMSE vs control energy; 96 trials of 10 s + 9 grid runs, about 4 min
estimate: about 4 min on 2 cores
overrides:
  - rig=quanser
  - sim.dt=0.0005
  - sensors=encoder
  - controller=full
  - controller.sample_time=0.02
  - sim.T=10
  - rerun.enabled=false
  - output.timeseries=false
  - hydra/sweeper=optuna
  - hydra/sweeper/sampler=nsgaii
  - hydra.sweeper.sampler.seed=0
  - hydra.sweeper.sampler.population_size=16
  - hydra.sweeper.n_trials=96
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
