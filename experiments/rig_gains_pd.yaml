# The rig study's gain sweep (docs/rig.md, "Gain sweep"), PD baseline: kp at 0.5x, 1x (the
# project's 25 1/s^2) and 2x, kd at 0.5x, 1x (10 1/s) and 2x, 3 x 3, at T_s = 0.3 s and 0.5 s:
# the printed gains keep the envelope at every T_s of the rig study (up to 50 ms) and, run
# further, up to 0.4 s; they leave it at 0.5 s (the model feedforward carries the loop).
# Selection as in rig_gains_adaptive.yaml. 18 runs of 40 s (about 1 s each).
description: Rig gain sweep, PD - kp x kd at 0.5x/1x/2x, T_s = 0.3 and 0.5 s; chosen gains
estimate: about 20 s (about 1 s a run)
overrides:
  - rig=quanser
  - sim.dt=0.0005
  - sensors=encoder
  - controller=pd
  - controller.sample_time=0.3,0.5
  - controller.kp=[12.5,12.5],[25.0,25.0],[50.0,50.0]
  - controller.kd=[5.0,5.0],[10.0,10.0],[20.0,20.0]
tables:
  - name: rig_gains
    columns: [controller, controller.sample_time, controller.kp, controller.kd, status, t_end, rmse_z1_1, rmse_z1_2,
              time_outside_1, time_outside_2, min_margin_lower_1, min_margin_lower_2,
              min_margin_upper_1, min_margin_upper_2, saturated_fraction_1, saturated_fraction_2]
    formats: [csv, md]
    precision: 4
post: [rig_gains]
