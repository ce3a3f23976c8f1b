# Hydra launcher preset "slurm": run a heli multirun as Slurm jobs via submitit.
# To be placed at heli_cli/conf/hydra/launcher/slurm.yaml; then
#   heli ... -m hydra/launcher=slurm hydra.launcher.partition=NAME x=1,2,3
# Every key below is a field of hydra-submitit-launcher 1.2.0's SlurmQueueConf
# (hydra_plugins/hydra_submitit_launcher/config.py); a misspelt key fails at compose
# time. Other sbatch flags go in additional_parameters, e.g. {mail-type: END}.
defaults:
  - submitit_slurm
  - _self_

# sbatch --partition; null submits to the cluster's default partition
partition: null
# wall-clock limit of each job in minutes (sbatch --time); the job is killed after it
timeout_min: 60
# sbatch --cpus-per-task
cpus_per_task: 1
# memory per node in GB (sbatch --mem); null leaves it to the partition's default
mem_gb: null
# one sweep point = one single-task job on one node
nodes: 1
tasks_per_node: 1
# at most this many jobs of the sweep's job array run at once (sbatch --array=...%N)
array_parallelism: 16
# where submitit keeps each job's pickles and stdout/stderr logs (%j = Slurm job id)
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
