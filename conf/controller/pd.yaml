# Baseline: computed-torque PD with the nominal model as feedforward (no
# disturbance knowledge): u0 = M^{-1} (x_d'' - N - kp z1 - kd (x2 - x_d')).
defaults:
  - base_pd
  - nominal: same
  - _self_
kp: [25.0, 25.0]   # [1/s^2]: natural frequency 5 rad/s
kd: [10.0, 10.0]   # [1/s]: damping ratio 1
