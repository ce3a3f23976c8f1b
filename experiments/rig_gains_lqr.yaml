# The rig study's gain sweep (docs/rig.md, "Gain sweep"), LQR baseline: the angle weights
# q_1 = q_2 at 0.25x, 1x (the project's 400 1/rad^2) and 4x, times the rate weights q_3 = q_4
# at 0.25x, 1x (10 s^2/rad^2) and 4x: 3 x 3 values of controller.q (r fixed at [1, 1]), at
# T_s = 0.5 s and 1 s: the printed weights keep the envelope at every T_s of the rig study (up to
# 50 ms) and, run further, up to 0.5 s; they leave it at 0.75 s and 1 s (the model feedforward
# carries the loop). Selection as in rig_gains_adaptive.yaml. 18 runs of 40 s (about 1 s each).
description: Rig gain sweep, LQR - angle x rate weights of q at 0.25x/1x/4x, T_s = 0.5 and 1 s; chosen gains
estimate: about 20 s (about 1 s a run)
overrides:
  - rig=quanser
  - sim.dt=0.0005
  - sensors=encoder
  - controller=lqr
  - controller.sample_time=0.5,1.0
  - controller.q=[100.0,100.0,2.5,2.5],[100.0,100.0,10.0,10.0],[100.0,100.0,40.0,40.0],[400.0,400.0,2.5,2.5],[400.0,400.0,10.0,10.0],[400.0,400.0,40.0,40.0],[1600.0,1600.0,2.5,2.5],[1600.0,1600.0,10.0,10.0],[1600.0,1600.0,40.0,40.0]
tables:
  - name: rig_gains
    columns: [controller, controller.sample_time, controller.q, status, t_end, rmse_z1_1, rmse_z1_2,
              time_outside_1, time_outside_2, min_margin_lower_1, min_margin_lower_2,
              min_margin_upper_1, min_margin_upper_2, saturated_fraction_1, saturated_fraction_2]
    formats: [csv, md]
    precision: 4
post: [rig_gains]
