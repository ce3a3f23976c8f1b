# No Monte Carlo: a single run (mc.n = 0, the schema's default). Any mc.n > 0 on the
# command line starts a study, e.g. `heli run case=1 mc.n=1000 mc.plant_spread=0.2`.
defaults:
  - base_mc
  - _self_
