"""Resume a sweep: rebuild its command line from the ``multirun.yaml`` Hydra left in it.

Resuming re-launches the same sweep into the same folder with the environment
variable ``HELI_RESUME=1`` set in every job (through ``hydra.job.env_set``, so
it reaches joblib and Slurm workers and is not part of any job's overrides or
config hash). A job whose ``metrics.json`` holds a simulation result (``ok``,
``diverged``, ``barrier_crossed``, ``solver_failed``) for the same resolved
config is skipped (``heli_cli.launch.job.finished``); ``error``, ``corrupt`` and unfinished jobs run
again. The plain-Hydra equivalent is
``heli run -m <same overrides> hydra.sweep.dir=DIR ++hydra.job.env_set.HELI_RESUME=1``.
"""

from __future__ import annotations

from pathlib import Path

from heli_cli.launch.job_env import JOBS_ENV, RESUME_ENV as ENV
from heli_cli.overrides import is_hydra, key_of, quote_value
from heli_cli.sinks.run_folder import SWEEP_MARKER, is_sweep, read_sweep_record

RESUME_OVERRIDE = f"++hydra.job.env_set.{ENV}=1"


class ResumeError(ValueError):
    pass


def resume_args(sweep_dir: str | Path, extra: list[str] = ()) -> list[str]:
    """Hydra arguments that re-run the sweep in ``sweep_dir``.

    ``extra`` may only hold Hydra settings (``hydra/launcher=joblib``,
    ``hydra.launcher.n_jobs=2``): they replace the recorded ones with the same key.
    """
    sweep_dir = Path(sweep_dir).expanduser().absolute()
    if not is_sweep(sweep_dir):
        raise ResumeError(f"--resume: {sweep_dir} is not a sweep folder (no {SWEEP_MARKER})")
    recorded = read_sweep_record(sweep_dir)
    if not recorded:
        raise ResumeError(f"--resume: {sweep_dir / SWEEP_MARKER}: unreadable (not the YAML Hydra writes)")
    overrides = recorded.get("overrides", {}) or {}
    task = [str(o) for o in overrides.get("task", []) or []]
    not_hydra = [e for e in extra if not is_hydra(e)]
    if not_hydra:
        raise ResumeError(f"--resume: {not_hydra[0]}: only hydra settings (hydra/launcher=..., hydra.launcher.*=...) "
                          f"can change when resuming; the sweep's own overrides come from its {SWEEP_MARKER}")
    replaced = {key_of(e) for e in extra} | {"hydra.sweep.dir", f"hydra.job.env_set.{ENV}", f"hydra.job.env_set.{JOBS_ENV}"}
    hydra = [str(o) for o in overrides.get("hydra", []) or [] if key_of(str(o)) not in replaced]
    hydra = [o for o in hydra if key_of(o) != "hydra.mode"]
    flags: list[str] = []
    config_name = (recorded.get("job") or {}).get("config_name")
    if config_name and config_name != "config":
        flags += ["--config-name", str(config_name)]
    for source in (recorded.get("runtime") or {}).get("config_sources") or []:
        if source.get("provider") == "command-line" and source.get("schema") == "file":
            flags += ["--config-dir", str(source["path"])]
    return ["-m", *flags, *hydra, *extra, f"hydra.sweep.dir={quote_value(str(sweep_dir))}", RESUME_OVERRIDE, *task]
