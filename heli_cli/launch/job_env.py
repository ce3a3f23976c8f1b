"""The environment variables heli sets in every job of a sweep (through ``hydra.job.env_set``).

Set per job, they reach joblib and Slurm workers, and they are neither overrides
nor part of any job's config hash.
"""

#: "1" when the sweep is being resumed (``heli run --resume``): a finished job is skipped.
RESUME_ENV = "HELI_RESUME"
#: The number of jobs of the sweep, for the ``k/N`` of each job's line.
JOBS_ENV = "HELI_SWEEP_JOBS"
