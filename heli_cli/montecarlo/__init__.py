"""Monte Carlo robustness studies: sample plants and disturbances, run them batched, summarise."""
