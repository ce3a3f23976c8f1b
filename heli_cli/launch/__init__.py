"""How a run happens: the Hydra task, single runs and sweeps, the batched launcher, resume, verify (see docs/architecture.md)."""
