# offset + sum of sinusoids [rad]; omega [rad/s], phase [rad].
defaults:
  - base_multisine
  - _self_
offset: [0.0, 0.0]
components:
  - {amplitude: [0.8, 0.8], omega: [0.5, 0.4], phase: [0.0, 1.5707963267948966]}
  - {amplitude: [0.3, 0.2], omega: [1.3, 1.1], phase: [0.5, 0.0]}
