# @package _global_
# Envelope stress scenario (experiments/stress.yaml): the paper's plant, reference,
# initial state, disturbance and +-24 V limits, inside a funnel that shrinks from
# 1 rad to 0.03 rad around the reference (time constant 1 s), with a pulse
# pulse_magnitude * [-1, 0] [rad/s^2] on pitch over [6, 7) s, when the funnel is
# 0.032 rad wide. Severity knob: disturbance.pulse_magnitude [rad/s^2].
defaults:
  - override /envelope: tube
  - override /disturbance: paper_plus_pulse
envelope:
  final_lower_width: [0.03, 0.03]
  final_upper_width: [0.03, 0.03]
  tau: 1.0
disturbance:
  pulse_magnitude: 22.0
  t_on: 6.0
  t_off: 7.0
sim:
  T: 8.0
