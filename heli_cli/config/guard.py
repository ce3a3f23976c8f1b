"""What an override may touch, checked before Hydra runs anything.

heli refuses, as one line naming the key:
- any ``_target_`` (as a key, or inside a dict value): heli never instantiates
  code it did not ship;
- deleting a node (``~rerun``): every node of heli's config is required;
- any Hydra setting outside a short list: callbacks, logging configs, the search
  path, the output sub-folder and the mode can run code or move files, so only
  the launcher and sweeper presets, their plain fields, the run and sweep folders
  (as plain paths), a per-job ``hydra.sweep.subdir``, ``hydra.job.chdir``,
  ``hydra.job.env_set.NAME`` and ``hydra.verbose`` are open;
- a ``hydra.sweep.subdir`` that is not unique per job (no ``${hydra.job.num}`` or
  ``${hydra.job.id}``) or could leave the sweep folder.

The same rules hold for the overrides of a study file, which may not set the
run or sweep folder at all (``heli experiment`` chooses it).
"""

from __future__ import annotations

import re

from heli_cli.overrides import is_hydra_key, key_of, unquote, value_of
from heli_cli.errors import KeyedError

#: Hydra config groups an override may choose, and the options allowed (all shipped by heli or Hydra).
HYDRA_GROUPS = {
    "hydra/launcher": ("basic", "joblib", "local_parallel", "slurm", "submitit_local", "submitit_slurm", "batched", "slurm_per_job"),
    "hydra/sweeper": ("heli", "basic"),
    "hydra/job_logging": ("none", "disabled", "default"),
    "hydra/hydra_logging": ("none", "disabled", "default"),
}
#: Hydra keys an override may set.
HYDRA_KEYS = ("hydra.run.dir", "hydra.sweep.dir", "hydra.sweep.subdir", "hydra.job.chdir", "hydra.verbose")
#: Launcher fields that run shell commands (submitit's ``setup`` lines, ``srun_args``).
LAUNCHER_SHELL_FIELDS = ("setup", "srun_args")
#: Folder keys a study file may not set.
STUDY_FOLDER_KEYS = ("hydra.run.dir", "hydra.sweep.dir", "hydra.sweep.subdir")

_ENV_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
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
    if "${" in text:
        raise GuardError(key, f"give a plain path, without interpolations: heli must know the folder before Hydra runs, got {text!r}")


def _check_hydra(override: str, key: str, value: str | None) -> None:
    if key in HYDRA_GROUPS:
        allowed = HYDRA_GROUPS[key]
        if unquote(value or "") not in allowed:
            raise GuardError(f"{key}={value}", f"unknown option; allowed: {', '.join(allowed)}")
        return
    if key.startswith("hydra.launcher."):
        field = key.removeprefix("hydra.launcher.").split(".", 1)[0]
        if field in LAUNCHER_SHELL_FIELDS:
            raise GuardError(key, "runs shell commands, which heli does not take from an override")
        return
    if key.startswith("hydra.job.env_set."):
        if not _ENV_NAME.match(key.removeprefix("hydra.job.env_set.")):
            raise GuardError(key, "needs an environment variable name (letters, digits, _)")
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


#: The ``_target_`` of every launcher and sweeper heli allows (the presets of HYDRA_GROUPS).
LAUNCHER_TARGETS = (
    "hydra_plugins.heli_plugins.batched_launcher.BatchedLauncher",
    "hydra_plugins.heli_plugins.slurm_launcher.GroupedSlurmLauncher",
    "hydra._internal.core_plugins.basic_launcher.BasicLauncher",
    "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher",
    "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher",
    "hydra_plugins.hydra_submitit_launcher.submitit_launcher.LocalLauncher",
)
SWEEPER_TARGETS = ("hydra_plugins.heli_plugins.sweeper.HeliSweeper", "hydra._internal.core_plugins.basic_sweeper.BasicSweeper")
CALLBACKS = {"sweep_table": "heli_cli.launch.callbacks.SweepTable",
             "release_job_configs": "heli_cli.launch.callbacks.ReleaseJobConfigs"}


def _logging_code(node, path: str) -> str | None:
    """The first place in a logging config that names a factory (``()``) or a class outside ``logging``."""
    if isinstance(node, dict):
        for k, v in node.items():
            if k == "()" or (k == "class" and not str(v).startswith("logging.")):
                return f"{path}.{k}"
            found = _logging_code(v, f"{path}.{k}")
            if found:
                return found
    return None


def check_hydra_node(hydra_cfg) -> None:
    """The composed ``hydra`` node (after a user's --config-dir too) names only code heli allows."""
    from omegaconf import OmegaConf

    node = OmegaConf.to_container(hydra_cfg, resolve=False)
    launcher = (node.get("launcher") or {}).get("_target_")
    if launcher not in LAUNCHER_TARGETS:
        raise GuardError("hydra.launcher._target_", f"{launcher!r} is not a launcher heli allows; "
                         f"choose hydra/launcher={'|'.join(HYDRA_GROUPS['hydra/launcher'])}")
    for field in LAUNCHER_SHELL_FIELDS:
        if (node.get("launcher") or {}).get(field):
            raise GuardError(f"hydra.launcher.{field}", "runs shell commands, which heli does not take from a config")
    sweeper = (node.get("sweeper") or {}).get("_target_")
    if sweeper not in SWEEPER_TARGETS:
        raise GuardError("hydra.sweeper._target_", f"{sweeper!r} is not a sweeper heli allows; allowed: hydra/sweeper=heli|basic")
    for name, callback in (node.get("callbacks") or {}).items():
        if CALLBACKS.get(name) != (callback or {}).get("_target_"):
            raise GuardError(f"hydra.callbacks.{name}", f"heli runs only its own callbacks ({', '.join(CALLBACKS)})")
    for name in ("job_logging", "hydra_logging"):
        found = _logging_code(node.get(name) or {}, f"hydra.{name}")
        if found:
            raise GuardError(found, "a logging config may use only classes of Python's logging module, no factories")
