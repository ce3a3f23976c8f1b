# Baseline: computed-torque PD with the nominal model as feedforward (no
# disturbance knowledge): u0 = M^{-1} (x_d'' - N - kp z1 - kd (x2 - x_d')).
# Gains kp, kd: heli_cli/config/schema.py: PDConfig.
defaults:
  - base_pd
  - nominal: same
  - _self_
