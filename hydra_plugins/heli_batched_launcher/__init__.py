"""heli's batched local launcher for Hydra (``hydra/launcher=batched``, the default of ``heli run -m``)."""
