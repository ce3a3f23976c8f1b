# Every controller under the same +-24 V saturation (case=1 keeps it on; the
# controller choice replaces Case 1's) on the paper's scenario (Section 4, 40 s)
# and on the stress scenario at pulse_magnitude 22 rad/s^2 (scenario=stress default; 8 s),
# between the no_blf and full frontiers of experiments/stress.yaml.
# 5 controllers x 2 scenarios = 10 runs (about 3 min with the numpy integrator).
description: full, no_blf, no_sat_comp, PD, LQR under the same saturation, paper and stress scenarios
estimate: about 3 min (the numpy integrator)
overrides:
  - controller=full,no_blf,no_sat_comp,pd,lqr
  - scenario=paper,stress
tables:
  - name: baselines
    columns: [scenario, controller, status, t_end, rmse_z1_1, rmse_z1_2, max_abs_z1_late_1, max_abs_z1_late_2,
              time_outside_1, time_outside_2, min_margin_lower_1, min_margin_lower_2,
              min_margin_upper_1, min_margin_upper_2, max_abs_u0_1, max_abs_u0_2, saturated_fraction_1,
              saturated_fraction_2, control_energy_1, control_energy_2]
    formats: [csv, md, latex]
    precision: 4
post: [print_table, baselines]
