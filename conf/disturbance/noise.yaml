# Band-limited noise: `components` random-phase sinusoids below `cutoff` [rad/s],
# standard deviation std [rad/s^2] per axis, from a recorded seed.
defaults:
  - base_noise
  - _self_
std: [0.5, 0.5]
cutoff: 5.0
components: 32
seed: 0
