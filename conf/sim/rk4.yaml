# Fixed-step classical RK4, dt [s]; output every log_every steps; horizon T [s].
defaults:
  - base_sim
  - _self_
integrator: rk4
backend: numba    # numba (compiled, cached on disk) | numpy (the readable reference)
T: 40.0
dt: 0.001
log_every: 10
