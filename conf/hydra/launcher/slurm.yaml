# Hydra launcher preset "slurm": the jobs of a sweep grouped into the tasks of a
# Slurm job array (heli's GroupedSlurmLauncher over hydra-submitit-launcher 1.2.0);
# each task runs its jobs on heli's batched path:
#   heli run -m hydra/launcher=slurm hydra.launcher.partition=NAME case=1,2,3
# Every key is a field of the plugin's SlurmQueueConf, so a misspelt key fails at
# composition. Other sbatch flags go in additional_parameters, e.g. {mail-type: END}.
# Locally, `hydra/launcher=submitit_local` runs the same path without a cluster.
defaults:
  - heli_slurm
  - _self_

# consecutive jobs per array task; null: ceil(jobs / 256), so a 10 000-job sweep is
# 250 tasks (Slurm's default MaxArraySize is 1001); `submitit_slurm` is one task per job
jobs_per_task: null

# sbatch --partition; null submits to the cluster's default partition
partition: null
# wall-clock limit per job [min] (sbatch --time); a 40 s simulation needs far less
timeout_min: 60
# sbatch --cpus-per-task: a task's batch uses the CPUs it is given
cpus_per_task: 1
# memory per node [GB] (sbatch --mem); a 40 s Case 1 job peaks at about 170 MB resident
mem_gb: 2
nodes: 1
tasks_per_node: 1
# at most this many array tasks at once (sbatch --array=...%N)
array_parallelism: 16
# submitit's pickles and each job's stdout/stderr (%j = Slurm job id), inside the sweep
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
