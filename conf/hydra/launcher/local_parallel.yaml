# Hydra launcher preset "local_parallel": the sweep's jobs run in parallel worker
# processes on this machine (hydra-joblib-launcher 1.2.0, loky backend), one per
# core the process may use (n_jobs: -1; loky counts CPU affinity and cgroup limits).
#   heli run -m hydra/launcher=local_parallel case=1,2,3
#   heli run -m hydra/launcher=local_parallel hydra.launcher.n_jobs=4 case=1,2,3
defaults:
  - joblib
  - _self_

n_jobs: -1
# one job per task: each job is a whole simulation, batching would only delay results
batch_size: 1
pre_dispatch: 2*n_jobs
