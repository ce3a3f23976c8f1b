# Hydra launcher preset "slurm_per_job": each job of a sweep is one task of a Slurm
# job array, submitted through Hydra's own submitit launcher (hydra-submitit-launcher
# 1.2.0), with the settings of heli's "slurm" preset. For long jobs, where a task
# per job costs nothing; "slurm" groups short jobs into tasks and batches them:
#   heli run -m hydra/launcher=slurm_per_job hydra.launcher.partition=NAME case=1,2,3
# Every key is a field of the plugin's SlurmQueueConf, so a misspelt key fails at
# composition. Other sbatch flags go in additional_parameters, e.g. {mail-type: END}.
# Locally, `hydra/launcher=submitit_local` runs the same path without a cluster.
defaults:
  - submitit_slurm
  - _self_

# sbatch --partition; null submits to the cluster's default partition
partition: null
# wall-clock limit per job [min] (sbatch --time); a 40 s simulation needs far less
timeout_min: 60
# sbatch --cpus-per-task: one simulation is single-threaded numpy
cpus_per_task: 1
# memory per node [GB] (sbatch --mem); a 40 s Case 1 job peaks at about 170 MB resident
mem_gb: 2
nodes: 1
tasks_per_node: 1
# at most this many array tasks at once (sbatch --array=...%N)
array_parallelism: 16
# submitit's pickles and each job's stdout/stderr (%j = Slurm job id), inside the sweep
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
