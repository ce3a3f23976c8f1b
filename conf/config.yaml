# heli's primary config. Pick one option per group on the command line,
# e.g. `heli run case=2 disturbance=none sim.T=10`.
defaults:
  - base_config
  - plant: paper
  - controller: full
  - reference: paper
  - envelope: paper
  - disturbance: paper
  - sim: rk4
  - case: "1"
  - mc: none
  - scenario: paper
  - sensors: ideal
  - rig: none
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  # sweeps run in this process with their simulations batched on every core (heli's plugin,
  # hydra_plugins/heli_plugins); hydra/launcher=basic, joblib, local_parallel stay selectable
  - override hydra/launcher: batched
  # Hydra's basic sweeper, checking every job's config at one composition per set of group choices
  - override hydra/sweeper: heli
  - _self_

hydra:
  job:
    name: heli
    chdir: false
  run:
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweep:
    dir: outputs/sweeps/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
    subdir: ${hydra.job.num}_${heli_slug:${hydra.job.override_dirname}}
  # writes <sweep>/metrics.{parquet,csv} when a sweep ends (heli run -m also writes them itself)
  callbacks:
    sweep_table:
      _target_: heli_cli.launch.callbacks.SweepTable
    # frees the configs Hydra keeps per finished job: a sweep's memory stays flat in its length
    release_job_configs:
      _target_: heli_cli.launch.callbacks.ReleaseJobConfigs
