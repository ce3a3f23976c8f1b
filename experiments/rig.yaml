# The real rig (docs/rig.md): the paper's controllers and the baselines on plant=quanser
# with the rig's amplifiers (24 V pitch, 15 V yaw) and encoders, the controller sampled
# at 0.5-50 ms (30 and 50 ms beyond the lab's range, where the adaptive variants fail),
# without and with sensor noise; the paper's gains as printed (Case 1's for
# full, no_blf and no_sat_comp, the project's for PD and LQR), saturation on for all.
# sim.dt = 0.5 ms so that every sample time is a whole number of steps.
# 5 controllers x 8 sample times x 2 sensor settings = 80 runs of 40 s on the numpy
# digital loop (5-40 s each, about 20 min in all; hydra/launcher=local_parallel halves it).
description: Paper controllers and baselines on the Quanser rig; envelope margin vs sample time, with and without encoder noise
estimate: about 20 min (5-40 s a run on the numpy digital loop; hydra/launcher=local_parallel halves it)
overrides:
  - rig=quanser
  - sim.dt=0.0005
  - controller=full,no_blf,no_sat_comp,pd,lqr
  - controller.sample_time=0.0005,0.001,0.002,0.005,0.01,0.02,0.03,0.05
  - sensors=encoder,encoder_noise
tables:
  - name: rig
    columns: [controller, controller.sample_time, sensors, status, t_end, rmse_z1_1, rmse_z1_2,
              time_outside_1, time_outside_2, min_margin_lower_1, min_margin_lower_2,
              min_margin_upper_1, min_margin_upper_2, max_abs_u_1, max_abs_u_2,
              saturated_fraction_1, saturated_fraction_2]
    formats: [csv, md, latex]
    precision: 4
post: [rig]
