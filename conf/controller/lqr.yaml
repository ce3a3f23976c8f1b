# Baseline: LQR about the reference, K from the model linearised at rest at
# pitch trim_pitch, plus model feedforward along the reference.
defaults:
  - base_lqr
  - nominal: same
  - _self_
q: [400.0, 400.0, 10.0, 10.0]   # weights on z1 (pitch, yaw) [1/rad^2] and rate errors [s^2/rad^2]
r: [1.0, 1.0]                   # weights on u [1/V^2]
trim_pitch: 0.0                 # [rad]
