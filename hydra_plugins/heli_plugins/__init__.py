"""heli's Hydra plugins: the batched local launcher (``hydra/launcher=batched``) and the sweeper
(``hydra/sweeper=heli``), the defaults of ``heli run -m`` (``conf/config.yaml``)."""
