# Fixed-step classical RK4, dt [s]; output every log_every steps; horizon T [s].
# backend: numba (compiled, cached on disk) | numpy (the readable reference).
# The defaults are heli_cli/sim/solver.py: SolverSettings.
defaults:
  - base_sim
  - _self_
