# scipy.integrate.solve_ivp (adaptive); output on the grid dt * log_every [s].
defaults:
  - base_sim
  - _self_
integrator: solve_ivp
ivp_method: RK45
rtol: 1.0e-6
atol: 1.0e-8
