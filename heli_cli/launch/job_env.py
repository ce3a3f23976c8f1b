"""The environment variables heli sets in every job of a sweep (through ``hydra.job.env_set``).

Set per job, they reach joblib and Slurm workers, and they are neither overrides
nor part of any job's config hash. They are defined on the ground floor
(``heli_cli.environment``), where the guard of ``env_set`` finds them too.
"""

from heli_cli.environment import JOBS_ENV, RESUME_ENV

__all__ = ["JOBS_ENV", "RESUME_ENV"]
