# A C^2 (quintic) step from start to end over [t0, t0 + duration] [rad, s].
defaults:
  - base_smooth_step
  - _self_
start: [0.0, 0.0]
end: [0.5, 0.8]
t0: 1.0
duration: 2.0
