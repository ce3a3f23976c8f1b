# Envelope stress study. scenario=stress: the paper's plant, reference, initial state,
# disturbance and +-24 V limits inside a funnel shrinking to 0.03 rad around the
# reference, plus a pitch pulse of pulse_magnitude [rad/s^2] over [6, 7) s. The same
# scenario and the paper's gains for both variants; severity = pulse magnitude.
# 2 variants x 14 severities = 28 runs of 8 s (about 3 min with the numpy integrator).
description: Envelope stress (funnel + pitch pulse), full vs no_blf; margin vs severity, frontier, claims.md
estimate: about 3 min (the numpy integrator)
overrides:
  - scenario=stress
  - controller=full,no_blf
  - disturbance.pulse_magnitude=0,4,8,12,16,18,20,22,24,26,27,28,30,32
tables:
  - name: stress
    columns: [controller, disturbance.pulse_magnitude, status, t_end, time_outside_1, time_outside_2,
              min_margin_lower_1, min_margin_lower_2, min_margin_upper_1, min_margin_upper_2,
              max_abs_z1_1, max_abs_xi_1, max_abs_u0_1, saturated_fraction_1]
    formats: [csv, md, latex]
    precision: 4
post: [stress]
