# scipy.integrate.solve_ivp (adaptive, sim.ivp_method, sim.rtol, sim.atol);
# output on the grid dt * log_every [s].
defaults:
  - base_sim
  - _self_
integrator: solve_ivp
