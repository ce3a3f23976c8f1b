"""What an override and the composed ``hydra`` node may touch, checked before Hydra runs anything.

heli refuses, as one line naming the key:
- any ``_target_`` (as a key, or inside a dict value): heli never instantiates
  code it did not ship;
- deleting a node (``~rerun``): every node of heli's config is required;
- any Hydra setting outside a short list: callbacks, logging configs, the search
  path, the output sub-folder and the mode can run code or move files, so only
  the launcher and sweeper presets (Optuna's sweeper and sampler presets too, when
  installed), their plain fields, the run and sweep folders
  (as plain paths), a per-job ``hydra.sweep.subdir``, ``hydra.job.chdir``,
  ``hydra.job.env_set.NAME`` and ``hydra.verbose`` are open;
- a ``hydra.sweep.subdir`` that is not unique per job (no ``${hydra.job.num}`` or
  ``${hydra.job.id}``) or could leave the sweep folder;
- a variable a job may not set (``hydra.job.env_set``): an allow-list, as a
  deny-list can always miss one (the loader's ``LD_*``, ``PYTHON*``, ``GIT_*``,
  ``PATH``, ``HOME``, ``TMPDIR``, a library's cache folder). A job may set heli's
  own ``HELI_RESUME`` and ``HELI_SWEEP_JOBS`` and the thread counts of the
  numeric libraries (``OMP_NUM_THREADS``, ``NUMBA_NUM_THREADS``, ...), to digits
  (``heli_cli.environment.JOB_ENV_RULE``);
- a launcher field that could put a line into a Slurm script or move its files:
  a newline or other control character in any field, shell lines (``setup``,
  ``teardown``, ``srun_args``), an sbatch option in ``additional_parameters``
  that redirects the job's files, commands or environment (``SBATCH_DENIED``),
  a ``submitit_folder`` outside the sweep folder.

The composed node (``check_hydra_node``: what a user's ``--config-dir`` or a
resumed sweep's ``multirun.yaml`` brings) is held to the same rules, and
besides: only the launchers, sweepers (and Optuna's samplers, without a storage or
a custom search space) and callbacks heli allows, Hydra's logging
presets as they are (a handler of one's own could truncate any file), the
snapshot in heli's own ``.hydra`` sub-folder, and a plain ``hydra.job.name``
(it names the job's log file and its Slurm job).

The same rules hold for the overrides of a study file, which may not set the
run or sweep folder at all (``heli experiment`` chooses it).
"""

from __future__ import annotations

import functools
import re

from heli_cli.environment import JOB_ENV_RULE, is_count, job_may_set
from heli_cli.errors import KeyedError
from heli_cli.overrides import is_hydra_key, key_of, unquote, value_of

#: Hydra config groups an override may choose, and the options allowed (all shipped by heli or Hydra).
HYDRA_GROUPS = {
    "hydra/launcher": ("basic", "joblib", "local_parallel", "slurm", "submitit_local", "submitit_slurm", "batched", "slurm_per_job"),
    "hydra/sweeper": ("heli", "basic", "optuna"),
    "hydra/sweeper/sampler": ("tpe", "random", "cmaes", "nsgaii", "motpe", "grid"),
    "hydra/job_logging": ("none", "disabled", "default"),
    "hydra/hydra_logging": ("none", "disabled", "default"),
}
#: The sweepers heli takes that a plugin brings, each with the module it needs and how to install it.
#: Hydra's nevergrad and ax sweepers are not among them: their plugins pin numpy<1.20 and ax-platform<0.2.1,
#: which do not install beside heli's numpy 2.
SWEEPER_PLUGINS = {"optuna": ("hydra_plugins.hydra_optuna_sweeper", "pip install 'heli[tune]'")}
#: Sweeper fields an override may set (``hydra.sweeper.FIELD``, and any ``hydra.sweeper.sampler.FIELD``). Not
#: ``params`` and ``search_space`` (a search space goes on the command line: ``controller.c1=interval(5,20)``),
#: not Optuna's ``storage`` (a database URL: a file anywhere) nor ``custom_search_space`` (a Python function it calls).
SWEEPER_FIELDS = ("max_batch_size", "n_trials", "n_jobs", "direction", "study_name", "max_failure_rate", "sampler")
#: Hydra keys an override may set.
HYDRA_KEYS = ("hydra.run.dir", "hydra.sweep.dir", "hydra.sweep.subdir", "hydra.job.chdir", "hydra.verbose")
#: Launcher fields that run shell commands (submitit's ``setup`` and ``teardown`` lines, ``srun_args``).
LAUNCHER_SHELL_FIELDS = ("setup", "teardown", "srun_args")
#: sbatch options ``additional_parameters`` may not set, nor any abbreviation or extension of them: they move the
#: job's files (``output``, ``error``, ``input``, ``chdir``, ``open-mode``), give it commands or an environment
#: (``wrap``, ``export``, ``get-user-env``, ``container``, ``bb``), change its user, or break the array heli submits
#: (``array``, ``wait``: sbatch would block until the job ends).
SBATCH_DENIED = ("output", "error", "input", "chdir", "open-mode", "wrap", "export", "get-user-env", "container", "bb",
                 "uid", "gid", "array", "wait")
#: Folder keys a study file may not set.
STUDY_FOLDER_KEYS = ("hydra.run.dir", "hydra.sweep.dir", "hydra.sweep.subdir")

#: A newline, carriage return, tab or any other control character: a line of its own in a script.
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")
_SBATCH_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]*")
#: A submitit folder inside the sweep: ``${hydra.sweep.dir}`` and plain names (``%j``, ``%A`` are Slurm's).
_SUBMITIT_FOLDER = re.compile(r"\$\{hydra\.sweep\.dir\}(?:/[A-Za-z0-9_.%-]+)+")
_JOB_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")
#: What a sub-folder pattern may hold: safe characters and the job's own interpolations.
_SUBDIR_PART = re.compile(r"\$\{hydra\.job\.(?:num|id)\}|\$\{heli_slug:\$\{hydra\.job\.override_dirname\}\}|[A-Za-z0-9_.,=+-]+")


class GuardError(KeyedError):
    """An override heli refuses to hand to Hydra."""


def _has_target(value) -> bool:
    if isinstance(value, dict):
        return any(k == "_target_" or _has_target(v) for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return any(_has_target(v) for v in value)
    return False


def _check_text(key: str, value) -> None:
    """No newline or other control character in ``value`` (a text, or the texts inside a list or mapping)."""
    if isinstance(value, dict):
        for k, v in value.items():
            if _CONTROL.search(str(k)):
                raise GuardError(key, f"a name may not hold a newline or another control character, got {k!r}")
            _check_text(f"{key}.{k}", v)
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _check_text(f"{key}[{i}]", v)
    elif isinstance(value, str) and _CONTROL.search(value):
        raise GuardError(key, f"may not hold a newline or another control character (it reaches a job script or a "
                         f"command line), got {value!r}")


def _check_env(name: str, value) -> None:
    """A variable a job may set through ``hydra.job.env_set`` (``environment.JOB_ENV_RULE``), to a count."""
    key = f"hydra.job.env_set.{name}"
    if not job_may_set(name):
        raise GuardError(key, f"a job may not set this variable; allowed: {JOB_ENV_RULE}")
    if not is_count(value):
        raise GuardError(key, f"must be a count (digits, or digits separated by commas), got {value!r}")


def _check_subdir(value: str) -> None:
    text = unquote(value)
    if "${hydra.job.num}" not in text and "${hydra.job.id}" not in text:
        raise GuardError("hydra.sweep.subdir", f"must differ per job: include ${{hydra.job.num}} or ${{hydra.job.id}}, got {text!r}")
    if _SUBDIR_PART.sub("", text):
        raise GuardError("hydra.sweep.subdir", "may hold only letters, digits, _ . , = + - and ${hydra.job.num}, "
                         "${hydra.job.id}, ${heli_slug:${hydra.job.override_dirname}} (one folder inside the sweep), "
                         f"got {text!r}")


def _check_folder(key: str, value: str) -> None:
    text = unquote(value)
    if not text.strip():
        raise GuardError(key, "needs a folder path")
    _check_text(key, text)
    if "${" in text:
        raise GuardError(key, f"give a plain path, without interpolations: heli must know the folder before Hydra runs, got {text!r}")


def _check_installed(sweeper: str) -> None:
    """A sweeper that a plugin brings is installed, or one line says how to install it."""
    import importlib.util

    module, install = SWEEPER_PLUGINS.get(sweeper, (None, None))
    if module is not None and importlib.util.find_spec(module) is None:
        raise GuardError(f"hydra/sweeper={sweeper}", f"needs {module.rsplit('.', 1)[-1].replace('_', '-')}, "
                         f"which is not installed: {install}")


def _check_hydra(override: str, key: str, value: str | None) -> None:
    if key in HYDRA_GROUPS:
        allowed = HYDRA_GROUPS[key]
        choice = unquote(value or "")
        if choice not in allowed:
            raise GuardError(f"{key}={value}", f"unknown option; allowed: {', '.join(allowed)}")
        if key == "hydra/sweeper":
            _check_installed(choice)
        return
    if key.startswith("hydra.sweeper."):
        field = key.removeprefix("hydra.sweeper.").split(".", 1)[0]
        if field not in SWEEPER_FIELDS:
            raise GuardError(key, f"not a sweeper field heli takes from the command line; allowed: "
                             f"{', '.join(SWEEPER_FIELDS[:-1])}, sampler.FIELD")
        _check_text(key, value or "")
        return
    if key.startswith("hydra.launcher."):
        field = key.removeprefix("hydra.launcher.").split(".", 1)[0]
        if field in LAUNCHER_SHELL_FIELDS:
            raise GuardError(key, "runs shell commands, which heli does not take from an override")
        _check_text(key, value or "")
        return
    if key.startswith("hydra.job.env_set."):
        _check_env(key.removeprefix("hydra.job.env_set."), unquote(value or ""))
        return
    if key not in HYDRA_KEYS:
        raise GuardError(key, "not a Hydra setting heli takes from the command line; allowed: "
                         f"{', '.join(HYDRA_GROUPS)} (presets), hydra.launcher.FIELD, {', '.join(HYDRA_KEYS)}, "
                         "hydra.job.env_set.NAME")
    if value is None:
        raise GuardError(key, "needs a value")
    if key == "hydra.sweep.subdir":
        _check_subdir(value)
    elif key in ("hydra.run.dir", "hydra.sweep.dir"):
        _check_folder(key, value)


def check_override(override: str, study: bool = False) -> None:
    """Raise GuardError if heli must not hand ``override`` to Hydra."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    key = key_of(override)
    if override.startswith("~"):
        hint = "; set its keys instead (e.g. rerun.enabled=false)" if not is_hydra_key(key) else ""
        raise GuardError(key, f"cannot be deleted: every node of heli's config is required{hint}")
    if "_target_" in key:
        raise GuardError(key, "unknown key (heli never instantiates a _target_ from the command line or a study file)")
    value = value_of(override)
    if value is not None and "_target_" in value:
        try:
            parsed = OverridesParser.create().parse_override(override)
            target = _has_target(parsed.value())
        except Exception:  # unparseable: Hydra reports it; a stray _target_ text is refused anyway
            target = True
        if target:
            raise GuardError(key, "a value with a _target_ is refused (heli never instantiates a _target_ from "
                             "the command line or a study file)")
    if study and key in STUDY_FOLDER_KEYS:
        raise GuardError(key, "a study file may not choose its folder: heli experiment writes into "
                         "outputs/experiments/NAME/ (pass hydra.sweep.dir on the command line instead)")
    if is_hydra_key(key):
        _check_hydra(override, key, value)


def check_overrides_allowed(overrides, study: bool = False) -> None:
    """``check_override`` for each override (not for Hydra flags such as ``-m``)."""
    for override in overrides:
        if not override.startswith("-"):
            check_override(override, study=study)


#: The ``_target_`` of every launcher and sweeper heli allows (the presets of HYDRA_GROUPS), but Hydra's own basic
#: ones, read from Hydra's presets (``_hydra_basic``).
LAUNCHER_TARGETS = (
    "hydra_plugins.heli_plugins.batched_launcher.BatchedLauncher",
    "hydra_plugins.heli_plugins.slurm_launcher.GroupedSlurmLauncher",
    "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher",
    "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher",
    "hydra_plugins.hydra_submitit_launcher.submitit_launcher.LocalLauncher",
)
SWEEPER_TARGETS = ("hydra_plugins.heli_plugins.sweeper.HeliSweeper",
                   "hydra_plugins.hydra_optuna_sweeper.optuna_sweeper.OptunaSweeper")
#: The ``_target_`` of every Optuna sampler heli allows (the presets of ``hydra/sweeper/sampler``).
SAMPLER_TARGETS = tuple(f"optuna.samplers.{name}Sampler" for name in ("TPE", "Random", "CmaEs", "NSGAII", "MOTPE", "Grid"))
CALLBACKS = {"sweep_table": "heli_cli.launch.callbacks.SweepTable",
             "release_job_configs": "heli_cli.launch.callbacks.ReleaseJobConfigs"}


def check_hydra_node(hydra_cfg) -> None:
    """The composed ``hydra`` node (after a user's --config-dir, a resumed sweep's settings) keeps heli's rules."""
    from omegaconf import OmegaConf

    node = OmegaConf.to_container(hydra_cfg, resolve=False)
    _check_launcher(hydra_cfg, node.get("launcher") or {})
    _check_sweeper(node.get("sweeper") or {})
    for name, callback in (node.get("callbacks") or {}).items():
        if CALLBACKS.get(name) != (callback or {}).get("_target_"):
            raise GuardError(f"hydra.callbacks.{name}", f"heli runs only its own callbacks ({', '.join(CALLBACKS)})")
    for name in ("job_logging", "hydra_logging"):
        if node.get(name) not in _logging_presets(name):
            raise GuardError(f"hydra.{name}", f"heli takes only Hydra's presets as shipped (hydra/{name}="
                             f"{'|'.join(HYDRA_GROUPS['hydra/' + name])}): a logging config of one's own could "
                             "write any file")
    _check_job(node.get("job") or {})
    _check_output_subdir(node.get("output_subdir"))


@functools.lru_cache(maxsize=1)
def _hydra_basic() -> tuple[str, str]:
    """The ``_target_`` of Hydra's basic launcher and sweeper, as Hydra's own presets name them, read as data: the
    ``basic`` options of ``hydra/launcher`` and ``hydra/sweeper`` that Hydra stores in its ConfigStore (provider
    ``hydra``) when its plugin scan loads them (imported here: that loads Hydra, which a completion or a table does
    not need)."""
    from hydra.core.config_store import ConfigStore
    from hydra.core.plugins import Plugins

    Plugins.instance()
    store = ConfigStore.instance()
    presets = [store.load(f"hydra/{group}/basic.yaml") for group in ("launcher", "sweeper")]
    if any(preset.provider != "hydra" for preset in presets):
        raise RuntimeError("Hydra's basic launcher or sweeper preset is not Hydra's own: check hydra-core's install")
    launcher, sweeper = (str(preset.node["_target_"]) for preset in presets)
    return launcher, sweeper


def _check_sweeper(sweeper: dict) -> None:
    """The sweeper is one heli allows; inside it, only an Optuna sampler preset's ``_target_``, neither Optuna's
    ``storage`` (a file anywhere) nor its ``custom_search_space`` (a function it calls), and one direction,
    ``minimize``, or a list of them (``objective``: a failed job's +inf must be the worst value)."""
    target = sweeper.get("_target_")
    if target not in (*SWEEPER_TARGETS, _hydra_basic()[1]):
        raise GuardError("hydra.sweeper._target_", f"{target!r} is not a sweeper heli allows; allowed: "
                         f"hydra/sweeper={'|'.join(HYDRA_GROUPS['hydra/sweeper'])}")
    for name in ("storage", "custom_search_space"):
        if sweeper.get(name) is not None:
            raise GuardError(f"hydra.sweeper.{name}", "must be null: heli keeps a study in memory and calls no "
                             "function a config names")
    direction = sweeper.get("direction", "minimize")
    directions = direction if isinstance(direction, (list, tuple)) and direction else [direction]
    if any(getattr(d, "name", d) != "minimize" for d in directions):  # Optuna's structured config holds an enum
        raise GuardError("hydra.sweeper.direction", f"must be minimize (or a list of minimize, one per objective), "
                         f"got {direction!r}: a job returns its objective for the sweeper to minimise, and +inf "
                         "when it failed or left the envelope")
    sampler = sweeper.get("sampler")
    if isinstance(sampler, dict):
        if sampler.get("_target_") not in SAMPLER_TARGETS:
            raise GuardError("hydra.sweeper.sampler._target_", f"{sampler.get('_target_')!r} is not a sampler heli "
                             f"allows; choose hydra/sweeper/sampler={'|'.join(HYDRA_GROUPS['hydra/sweeper/sampler'])}")
        sampler = {k: v for k, v in sampler.items() if k != "_target_"}
    if _has_target({k: v for k, v in sweeper.items() if k not in ("_target_", "sampler")}) or _has_target(sampler):
        raise GuardError("hydra.sweeper", "a _target_ inside the sweeper is refused (heli never instantiates code "
                         "a config names)")


def _check_launcher(hydra_cfg, launcher: dict) -> None:
    """The launcher is one heli allows, and no field of it can add a line to a script or move its files."""
    target = launcher.get("_target_")
    if target not in (*LAUNCHER_TARGETS, _hydra_basic()[0]):
        raise GuardError("hydra.launcher._target_", f"{target!r} is not a launcher heli allows; "
                         f"choose hydra/launcher={'|'.join(HYDRA_GROUPS['hydra/launcher'])}")
    for field in LAUNCHER_SHELL_FIELDS:
        if launcher.get(field):
            raise GuardError(f"hydra.launcher.{field}", "runs shell commands, which heli does not take from a config")
    folder = launcher.get("submitit_folder")
    if folder is not None and not _inside_sweep(str(folder)):
        raise GuardError("hydra.launcher.submitit_folder", "must stay inside the sweep folder: ${hydra.sweep.dir}/NAME"
                         f"[/NAME...] (letters, digits, _ . % -), got {folder!r}")
    check_launcher_fields(_resolved(hydra_cfg.launcher, launcher))


def _inside_sweep(folder: str) -> bool:
    return _SUBMITIT_FOLDER.fullmatch(folder) is not None and ".." not in folder.split("/")


def _resolved(node, raw: dict) -> dict:
    """``node`` as plain data with its interpolations resolved, as the launcher gets it; ``raw`` if one cannot be yet."""
    from omegaconf import OmegaConf

    try:
        return OmegaConf.to_container(node, resolve=True)
    except Exception:  # e.g. a ${hydra.job.num}, known only in a job: the texts as written are checked
        return raw


def check_launcher_fields(fields: dict) -> None:
    """No launcher field holds a control character; ``additional_parameters`` holds plain sbatch options heli allows.

    Also called by heli's Slurm launcher on the parameters it hands submitit.
    """
    for name, value in fields.items():
        key = f"hydra.launcher.{name}"
        if name == "additional_parameters":
            _check_sbatch_options(key, value or {})
        else:
            _check_text(key, value)


def _check_sbatch_options(key: str, options) -> None:
    if not isinstance(options, dict):
        raise GuardError(key, f"must be a mapping of sbatch options to values, got {options!r}")
    for name, value in options.items():
        flag = str(name).replace("_", "-")
        if not _SBATCH_NAME.fullmatch(flag):
            raise GuardError(key, f"an sbatch option name holds letters, digits, - and _ only, got {name!r}")
        where = f"{key}.{name}"
        if any(flag.startswith(d) or d.startswith(flag) for d in SBATCH_DENIED):
            raise GuardError(where, "heli does not pass an sbatch option that moves the job's files, gives it commands "
                             f"or an environment, or changes its array; refused: {', '.join(SBATCH_DENIED)} "
                             "(and their abbreviations)")
        if value is not True and (isinstance(value, bool) or not isinstance(value, (str, int, float))):
            raise GuardError(where, f"must be a text or a number (or true for a bare flag), got {value!r}")
        _check_text(where, value)


def _check_job(job: dict) -> None:
    """``hydra.job``: a plain name, and only the variables a job may set."""
    name = job.get("name")
    if name is not None and not _JOB_NAME.fullmatch(str(name)):
        raise GuardError("hydra.job.name", f"must be a plain name (letters, digits, _ . -; it names the job's log file "
                         f"and its Slurm job), got {name!r}")
    for variable, value in (job.get("env_set") or {}).items():
        _check_env(str(variable), value)


def _check_output_subdir(subdir) -> None:
    """The snapshot goes into heli's own ``.hydra`` sub-folder of the run (anything else could land anywhere)."""
    from heli_cli.sinks.run_folder import SNAPSHOT

    if subdir != SNAPSHOT:
        raise GuardError("hydra.output_subdir", f"must be heli's own {SNAPSHOT} (the run's snapshot, inside its "
                         f"folder), got {subdir!r}")


@functools.lru_cache(maxsize=None)
def _logging_presets(group: str) -> tuple:
    """The logging configs of the presets heli allows in ``group`` (``job_logging``, ``hydra_logging``), as plain data."""
    from importlib import resources

    from omegaconf import OmegaConf

    folder = resources.files("hydra.conf").joinpath("hydra", group)
    return tuple(OmegaConf.to_container(OmegaConf.create(folder.joinpath(f"{preset}.yaml").read_text()))
                 for preset in HYDRA_GROUPS[f"hydra/{group}"])
