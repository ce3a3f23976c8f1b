# offset + sum of sinusoids [rad]; omega [rad/s], phase [rad]. Peak 0.6 rad, so it
# stays inside the paper envelope (lower <= -0.7, upper >= 1.4 rad).
defaults:
  - base_multisine
  - _self_
components:
  - {amplitude: [0.45, 0.45], omega: [0.5, 0.4], phase: [0.0, 1.5707963267948966]}
  - {amplitude: [0.15, 0.1], omega: [1.3, 1.1], phase: [0.5, 0.0]}
