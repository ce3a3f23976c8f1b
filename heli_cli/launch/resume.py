"""Resume a sweep: rebuild its command line from the ``multirun.yaml`` Hydra left in it.

Resuming re-launches the same sweep into the same folder with the environment
variable ``HELI_RESUME=1`` set in every job (through ``hydra.job.env_set``, so
it reaches joblib and Slurm workers and is not part of any job's overrides or
config hash). A job whose ``metrics.json`` holds a simulation result (``ok``,
``diverged``, ``barrier_crossed``, ``solver_failed``) for the same resolved
config is skipped (``heli_cli.launch.job.finished``); ``error``, ``corrupt`` and unfinished jobs run
again. The plain-Hydra equivalent is
``heli run -m <same overrides> hydra.sweep.dir=DIR ++hydra.job.env_set.HELI_RESUME=1``.

A resume refuses, in one line naming the file, a sweep whose ``multirun.yaml`` it
cannot read whole (refused by ``sinks.safe_read``, not YAML, or cut short: without
``hydra.overrides.task`` a resume would run the default config into the sweep), and
one that holds a symlink anywhere in it: a resume writes only into real folders and
files inside the sweep, never through a link to another place.
"""

from __future__ import annotations

import os
from pathlib import Path

from heli_cli.environment import JOBS_ENV, RESUME_ENV as ENV
from heli_cli.overrides import is_hydra, key_of, quote_value
from heli_cli.sinks.run_folder import SWEEP_MARKER, read_sweep_file
from heli_cli.sinks.safe_read import Unreadable

RESUME_OVERRIDE = f"++hydra.job.env_set.{ENV}=1"


class ResumeError(ValueError):
    pass


def resume_args(sweep_dir: str | Path, extra: list[str] = ()) -> list[str]:
    """Hydra arguments that re-run the sweep in ``sweep_dir``.

    ``extra`` may only hold Hydra settings (``hydra/launcher=joblib``,
    ``hydra.launcher.n_jobs=2``): they replace the recorded ones with the same key.
    """
    sweep_dir = Path(sweep_dir).expanduser().absolute()
    if not os.path.lexists(sweep_dir / SWEEP_MARKER):  # one that is there but cannot be read: _definition says why
        raise ResumeError(f"--resume: {sweep_dir} is not a sweep folder (no {SWEEP_MARKER})")
    not_hydra = [e for e in extra if not is_hydra(e)]
    if not_hydra:
        raise ResumeError(f"--resume: {not_hydra[0]}: only hydra settings (hydra/launcher=..., hydra.launcher.*=...) "
                          f"can change when resuming; the sweep's own overrides come from its {SWEEP_MARKER}")
    recorded = _definition(sweep_dir)
    _refuse_links(sweep_dir)
    overrides = recorded["overrides"]
    task = [str(o) for o in overrides["task"]]
    replaced = {key_of(e) for e in extra} | {"hydra.sweep.dir", f"hydra.job.env_set.{ENV}", f"hydra.job.env_set.{JOBS_ENV}"}
    hydra = [str(o) for o in overrides["hydra"] if key_of(str(o)) not in replaced]
    hydra = [o for o in hydra if key_of(o) != "hydra.mode"]
    flags: list[str] = []
    job, runtime = (recorded.get(k) if isinstance(recorded.get(k), dict) else {} for k in ("job", "runtime"))
    config_name = job.get("config_name")
    if config_name and config_name != "config":
        flags += ["--config-name", str(config_name)]
    sources = runtime.get("config_sources") if isinstance(runtime.get("config_sources"), list) else []
    for source in sources:
        if isinstance(source, dict) and source.get("provider") == "command-line" and source.get("schema") == "file":
            flags += ["--config-dir", str(source["path"])]
    return ["-m", *flags, *hydra, *extra, f"hydra.sweep.dir={quote_value(str(sweep_dir))}", RESUME_OVERRIDE, *task]


def _definition(sweep_dir: Path) -> dict:
    """The ``hydra`` node of the sweep's ``multirun.yaml``, checked to be whole; ResumeError naming the file if not.

    Whole: ``hydra.overrides`` holds the ``task`` and ``hydra`` lists, and the job
    config Hydra writes after the ``hydra`` node is there (a file cut short after the
    overrides lacks it).
    """
    path = sweep_dir / SWEEP_MARKER
    try:
        data = read_sweep_file(sweep_dir)
    except (FileNotFoundError, Unreadable) as exc:
        why = str(exc).removeprefix(f"{SWEEP_MARKER}: ") if isinstance(exc, Unreadable) else "gone"
        raise ResumeError(f"--resume: {path}: {why}; the sweep cannot be resumed from it") from None
    hydra = data.get("hydra")
    overrides = hydra.get("overrides") if isinstance(hydra, dict) else None
    lists = isinstance(overrides, dict) and all(isinstance(overrides.get(k), list) for k in ("task", "hydra"))
    if not lists or len(data) < 2:
        missing = "hydra.overrides.task and hydra.overrides.hydra" if not lists else "job config after its hydra node"
        raise ResumeError(f"--resume: {path}: has no {missing} (cut short, or not the YAML Hydra writes); "
                          "the sweep cannot be resumed from it")
    return hydra


def _refuse_links(sweep_dir: Path) -> None:
    """ResumeError naming the first symlink in the sweep folder (a job folder, a file, ``.hydra/``), if any.

    Hydra and heli write through a link (a job folder that points elsewhere gets the
    job's files); links are not followed here, so a linked folder's content is not searched.
    """
    links = []
    for here, dirs, files in os.walk(sweep_dir):
        links += [Path(here) / name for name in (*dirs, *files) if os.path.islink(Path(here) / name)]
    if links:
        more = f" (and {len(links) - 1} more)" if len(links) > 1 else ""
        raise ResumeError(f"--resume: {links[0]} is a symlink (to {os.readlink(links[0])}){more}: a resume writes only "
                          "into real folders inside the sweep; remove the link, or resume a copy of the sweep")
