# The rig study's gain sweep (docs/rig.md, "Gain sweep"), adaptive variants: c1 of (26) and
# c2 of (33) at 0.5x, 1x (the paper's Case 1) and 2x, 3 x 3 per controller, at T_s = 20 ms
# (the largest sample time where the printed gains keep the envelope, with the smallest margin)
# and 30 ms (the first where they leave it; experiments/rig.yaml).
# Encoders without noise, the rig's amplifiers, sim.dt = 0.5 ms as in the rig study.
# Selection per controller and T_s (post step rig_gains, heli_cli/studies/rig_gains.py): the
# runs that keep the envelope, the largest minimum envelope margin, ties (within 1e-4 rad) by
# the smaller RMS tracking error; the tuned gains are the choice at the largest swept T_s where
# some pair keeps the envelope. 3 controllers x 9 gain pairs x 2 T_s = 54 runs of 40 s
# (0.5-3 s each here: barrier crossings stop early; hydra/launcher=local_parallel halves it).
description: Rig gain sweep, adaptive variants - c1 x c2 at 0.5x/1x/2x the paper's, T_s = 20 and 30 ms; chosen gains per controller
estimate: about 2 min (0.5-3 s a run; hydra/launcher=local_parallel halves it)
overrides:
  - rig=quanser
  - sim.dt=0.0005
  - sensors=encoder
  - controller=full,no_blf,no_sat_comp
  - controller.sample_time=0.02,0.03
  - controller.c1=[5.0,7.5],[10.0,15.0],[20.0,30.0]
  - controller.c2=[7.5,7.5],[15.0,15.0],[30.0,30.0]
tables:
  - name: rig_gains
    columns: [controller, controller.sample_time, controller.c1, controller.c2, status, t_end, rmse_z1_1, rmse_z1_2,
              time_outside_1, time_outside_2, min_margin_lower_1, min_margin_lower_2,
              min_margin_upper_1, min_margin_upper_2, saturated_fraction_1, saturated_fraction_2]
    formats: [csv, md]
    precision: 4
post: [rig_gains]
