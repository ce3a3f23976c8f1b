# Envelope margin study (docs/paper-reading.md): the paper's scenario with a pitch pulse of
# pulse_magnitude [rad/s^2] pushing pitch down for 1 s around t = 3 pi (disturbance=paper_plus_pulse),
# where the paper's envelope is narrowest, ka_1 = x_d1 - lower_1 = 0.1 rad. The pitch lower bound is
# raised to shrink that margin: envelope.lower.offset [-1.1, -1.08, -1.05, -1.02, -1.01] gives
# ka_1(3 pi) = 0.1, 0.08, 0.05, 0.02, 0.01 rad. One frontier per controller and margin, bisected
# to 0.05 rad/s^2. 2 x 5 x 11 = 110 runs of 10.5 s.
description: Frontiers of full and no_blf as the paper envelope's margin at a pitch pulse shrinks
estimate: about 45 s on 2 cores
overrides:
  - controller=full,no_blf
  - disturbance=paper_plus_pulse
  - sim.T=10.5
  - envelope.lower.offset=[-1.1,-1.1],[-1.08,-1.1],[-1.05,-1.1],[-1.02,-1.1],[-1.01,-1.1]
  - disturbance.pulse_magnitude=range(0,31,3)
tables:
  - name: envelope_margin
    columns: [controller, envelope.lower.offset, disturbance.pulse_magnitude, status, t_end, time_outside_1,
              min_margin_lower_1, max_abs_xi_1, saturated_fraction_1, envelope_truncated, barrier_crossing_time]
    formats: [csv, md]
    precision: 4
post: [stress]
