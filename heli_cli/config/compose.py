"""Check command-line overrides before Hydra runs anything.

Every combination of a sweep is composed with Hydra's config loader and built into
an experiment, so that a typo or an out-of-range value is reported as one line
naming the key, before any run folder is created or any job starts. A sweep of
more than ``MAX_JOBS`` jobs (counted, not made) is refused unless the caller
raises the limit (``heli run --max-jobs N``).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from heli_cli.config.plain import PlainJobs, PlainNode
from heli_cli.errors import ConfigError, KeyedError
from heli_cli.overrides import (MAX_JOBS, is_hydra, parse_hydra_args, search_bounds, search_sweeper, split_args,
                                split_jobs, sweep_job_count)

#: A sweep of at least this many jobs shows the progress of its check (on a terminal).
CHECK_PROGRESS_MIN = 200


class _Composer:
    """Hydra's composition of many override lists at the cost of one per distinct set of group choices.

    Hydra composes the defaults list (config-group choices) and then applies the
    value overrides to the merged config in struct mode. This does the same two
    steps, composing once per set of group choices (Hydra's ``load_configuration``, as the launch composes it) and
    applying each list's value overrides to a copy (``config.apply``), with the
    overrides parsed by Hydra's ``OverridesParser`` and a key told from a config
    group by the groups Hydra's config loader lists, so the result is Hydra's, key for key.
    """

    def __init__(self, config_name: str, hydra_overrides: list[str], keep=None):
        from hydra.core.global_hydra import GlobalHydra
        from hydra.core.override_parser.overrides_parser import OverridesParser

        self.config_name = config_name
        self.hydra_overrides = hydra_overrides  #: the launch's Hydra overrides, composed before each set of choices
        self.keep = keep  #: called with each set of choices' ``composition_key`` and its pickled config, or None
        self.parser = OverridesParser.create()
        self.loader = GlobalHydra.instance().config_loader()
        self.groups: dict[str, bool] = {}
        self.group_names: dict[str, frozenset] = {}  #: per parent group ("" at the top): the groups in it
        self.parsed: dict[str, object] = {}
        self.bases: dict[tuple[str, ...], bytes] = {}
        self.keys_checked: set[tuple[str, ...]] = set()
        self.launchers: dict[tuple[str, ...], str] = {}  #: per set of choices: its Hydra launcher's ``_target_``
        self.directions = None  #: the sweeper's ``direction`` in the last set of choices composed
        self.plain = PlainJobs(self._base)

    def _base(self, choices: tuple):
        """A fresh copy of the job config of these group choices (composed once)."""
        import pickle

        if choices not in self.bases:
            self._compose(list(choices))
        return pickle.loads(self.bases[choices])

    def _group_exists(self, key: str) -> bool:
        """Whether ``key`` (``controller``, ``hydra/launcher``) is a config group of the search path."""
        from hydra.core.object_type import ObjectType

        parent, _, name = key.rpartition("/")
        if parent not in self.group_names:
            self.group_names[parent] = frozenset(self.loader.get_group_options(
                parent, results_filter=ObjectType.GROUP, config_name=self.config_name, overrides=self.hydra_overrides))
        return name in self.group_names[parent]

    def _group_options(self, key: str) -> list[str]:
        """The options of config group ``key``, sorted, as Hydra's sweeper lists them."""
        from hydra.core.object_type import ObjectType

        return self.loader.get_group_options(key, results_filter=ObjectType.CONFIG, config_name=self.config_name,
                                             overrides=self.hydra_overrides)

    def _is_group(self, override) -> bool:
        key = override.key_or_group
        if key not in self.groups:
            self.groups[key] = self._group_exists(key)
        return self.groups[key] and not isinstance(override.value(), dict)

    def _parse(self, line: str):
        """One override parsed by Hydra's grammar (parsing is the slow part: a sweep repeats its values)."""
        if line not in self.parsed:
            self.parsed[line] = self.parser.parse_override(line)
        return self.parsed[line]

    def _compose(self, overrides: list[str]):
        import pickle

        from hydra.types import RunMode
        from omegaconf import open_dict

        from heli_cli.config.apply import apply_overrides
        from heli_cli.config.guard import check_hydra_node

        parsed = [self._parse(line) for line in overrides]
        choices = tuple(o.input_line for o in parsed if self._is_group(o))
        values = [o for o in parsed if not self._is_group(o)]
        if choices not in self.bases:
            # the very composition the sweep's launcher makes of these choices (config_name, overrides, app)
            overrides_ = [*self.hydra_overrides, *choices]
            key = composition_key(self.loader, self.config_name, overrides_)
            base = self.loader.load_configuration(config_name=self.config_name, overrides=overrides_,
                                                  run_mode=RunMode.RUN, from_shell=False)
            check_hydra_node(base.hydra)  # a group option from a user's --config-dir may set hydra.* too
            self.directions = base.hydra.sweeper.get("direction")
            self.launchers[choices] = str(base.hydra.launcher.get("_target_", ""))
            if self.keep is not None:
                self.keep(key, tuple((name, os.environ.get(name)) for name in base.hydra.job.env_copy),
                          pickle.dumps(base))
            with open_dict(base):
                del base["hydra"]
            self.bases[choices] = pickle.dumps(base)  # a pickled copy loads faster than a deepcopy
        cfg = pickle.loads(self.bases[choices])
        apply_overrides(cfg, values)
        return cfg, choices, values

    def expand_globs(self, overrides: list[str]) -> list[str]:
        """Each ``GROUP=glob(...)`` as the list of options it selects (``case=glob(*)`` -> ``case="1","2","3"``).

        The options are those Hydra's sweeper would select (the group's, filtered by
        the glob), less heli's schema bases, which are no options. A glob on a key
        that is no config group, or one that selects nothing, is refused naming the key.
        """
        from hydra.core.override_parser.types import Glob

        from heli_cli.config.options import SCHEMA_PREFIX

        out = []
        for line in overrides:
            parsed = self._parse(line) if "glob(" in line else None
            if parsed is None or not isinstance(parsed.value(), Glob):
                out.append(line)
                continue
            key, text = parsed.key_or_group, line.split("=", 1)
            if not self._group_exists(key):
                raise ConfigError(key, f"{text[1]} selects among a config group's options, and {key} is a value; "
                                       "sweep a value over a list (a,b,c) or a range(start,stop,step)")
            known = [o for o in self._group_options(key) if not o.startswith(SCHEMA_PREFIX)]
            chosen = parsed.value().filter(known)
            if not chosen:
                raise ConfigError(key, f"{text[1]} selects no option; options: {', '.join(known)}")
            out.append(text[0] + "=" + ",".join(f'"{o}"' for o in chosen))
        return out

    def compose(self, overrides: list[str]):
        """The job config of ``overrides``, as ``hydra.compose`` gives it (without the ``hydra`` node)."""
        return self._compose(overrides)[0]

    def check(self, overrides: list[str]) -> CheckedJob:
        """Build the run plan of one job; raise ConfigError naming the key.

        Unknown keys can come only from the group options (checked once per set of
        choices) or from ``+``/``++`` overrides (checked in every job that has one).
        """
        from heli_cli.config.plan import check_plan

        parsed = [self._parse(line) for line in overrides]
        choices = tuple(o.input_line for o in parsed if self._is_group(o))
        values = [o for o in parsed if not self._is_group(o)]
        if choices in self.keys_checked:  # no key to walk: the plain containers suffice
            plain = self.plain.job(choices, values)
            if plain is not None:
                return CheckedJob(overrides, plain, *check_plan(PlainNode(plain), check_keys=False),
                                  self.launchers.get(choices, ""))
        cfg, choices, values = self._compose(overrides)
        appends = any(o.is_add() or o.is_force_add() for o in values)
        experiment, study = check_plan(cfg, check_keys=appends or choices not in self.keys_checked)
        self.keys_checked.add(choices)
        return CheckedJob(overrides, self.plain.job(choices, values), experiment, study, self.launchers.get(choices, ""))


def composition_key(loader, config_name: str, overrides: list[str]) -> tuple:
    """What Hydra's ``load_configuration`` result depends on, but for the environment (``hydra.job.env_copy``):
    the config name, the override list in order, the loader's search path and the working directory
    (``hydra.runtime.cwd``). A kept composition serves only a composition with the same key."""
    path = tuple((element.provider, element.path) for element in loader.get_search_path().get_path())
    return config_name, tuple(overrides), path, os.getcwd()


@dataclass(frozen=True)
class CheckedJob:
    """One job of a sweep that passed the check (``check_overrides(on_job=...)``)."""

    overrides: list[str]
    plain: dict | None  #: the job config as plain containers (``PlainJobs``), or None where only composing gives it
    experiment: object  #: its ``config.experiment.Experiment``
    study: object  #: its Monte Carlo ``StudySettings``, or None
    launcher: str  #: the ``_target_`` of the sweep's Hydra launcher


def one_line(exc: BaseException) -> str:
    """A Hydra / OmegaConf composition error as one line naming the key."""
    from hydra.errors import MissingConfigException
    from omegaconf.errors import OmegaConfBaseException

    if isinstance(exc, ConfigError):
        return str(exc)
    if isinstance(exc, MissingConfigException):
        text = str(exc)
        m = re.search(r"Could not find '([^']+)'", text)
        options = re.findall(r"^\t(\S+)$", text, flags=re.M)
        if m:
            group, _, name = m.group(1).rpartition("/")
            allowed = [o for o in options if not o.startswith("base_")]
            return (f"{group}={name}: unknown option" + _did_you_mean(name, allowed)
                    + (f"; allowed: {', '.join(allowed)}" if allowed else ""))
    cause = exc
    while cause.__cause__ is not None and not isinstance(cause, OmegaConfBaseException):
        cause = cause.__cause__
    if isinstance(cause, OmegaConfBaseException):
        key = getattr(cause, "full_key", None) or "config"
        message = str(cause).splitlines()[0]
        obj = getattr(cause, "object_type", None)
        fields = getattr(obj, "__dataclass_fields__", None)
        if "not in" in message and fields:
            message += _did_you_mean(key.rpartition(".")[2], list(fields)) + f"; allowed keys: {', '.join(fields)}"
        return f"{key}: {message}"
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    answers = [re.sub(r"^\d+\.\s*", "", line) for line in lines[1:] if re.match(r"\d+\.", line)]
    if answers and len(answers) == len(lines) - 1:  # a question and its numbered answers (Hydra's hints): all of them
        return f"{lines[0]}: {'; '.join(a[:1].lower() + a[1:] for a in answers)}"
    return " ".join(lines[:2]) if lines else type(exc).__name__


def _did_you_mean(word: str, allowed: list[str]) -> str:
    """``" (did you mean controller?)"`` for the allowed word nearest ``word`` (``difflib``), or ``""``."""
    import difflib

    nearest = difflib.get_close_matches(word, allowed, n=1)
    return f" (did you mean {nearest[0]}?)" if nearest else ""


def check_allowed(args: list[str], study: bool = False, split: tuple | None = None, parsed=None) -> None:
    """The guard alone (``heli_cli.config.guard``), on the override strings: raise ConfigError naming the key.

    ``split``: ``overrides.split_args(args)``, and ``parsed``: Hydra's parse of ``args``
    (``overrides.parse_hydra_args``), when the caller has them."""
    from heli_cli.config.guard import GuardError, check_overrides_allowed

    from heli_cli.config.hydra_args import args_parser

    overrides, _, info = split_args(args) if split is None else split
    if parsed is None:
        parse_hydra_args(args, args_parser())  # an unknown flag, or one without its value
    if info:
        return
    try:
        check_overrides_allowed(overrides, study=study)
    except GuardError as exc:
        raise ConfigError(exc.key, str(exc).removeprefix(f"{exc.key}: ")) from exc


def check_overrides(args: list[str], study: bool = False, on_job=None, max_jobs: int = MAX_JOBS,
                    split: tuple | None = None, launch_tail: tuple[str, ...] = (), keep=None) -> list[str]:
    """Check every job the arguments describe before anything runs; raise KeyedError on the first bad one.

    First the guard (``heli_cli.config.guard``: no ``_target_``, no deletions, only
    the Hydra settings heli allows); then the sweep's size, counted from its
    overrides (more than ``max_jobs`` jobs is refused, naming ``--max-jobs``); then
    every combination of the sweep is composed (see ``_Composer``: a few milliseconds
    each) with the Hydra settings (their ``hydra`` node checked by
    ``guard.check_hydra_node``) and built into an experiment, with a progress bar on
    a terminal for a long sweep. A search sweep (``hydra/sweeper=optuna``) samples its
    ``hydra.sweeper.n_trials`` jobs as it runs: its swept keys are checked at their
    bounds instead (``overrides.search_bounds``), and its ``objective`` must be set.
    ``on_job``: called with each job's ``CheckedJob`` as it passes (``launch.checked_sweep.CheckedSweep.checked``);
    ``split``: ``overrides.split_args(args)``, when the caller has it (``launch.run.RunRequest``).
    Each set of group choices is composed as the sweep's launcher composes it: in Hydra's app of the launch
    (``hydra_private.hydra_app``), after the Hydra overrides of ``args`` and ``launch_tail`` (what the launch
    appends: ``hydra.mode=MULTIRUN``); ``keep``: called with its ``composition_key``, the values of its
    ``hydra.job.env_copy`` variables and the pickled config (``launch.checked_sweep.CheckedSweep.keep``).

    Returns ``args`` with every ``glob(...)`` written out as its options (what
    Hydra's sweeper will make of it), for the launch.
    """
    from hydra.core.global_hydra import GlobalHydra

    from heli_cli.config.guard import GuardError
    from heli_cli.config.hydra_private import hydra_app
    from heli_cli.config.schema import register

    split = split_args(args) if split is None else split
    overrides, flags, info = split
    if info:
        return args
    check_allowed(args, study=study, split=split)
    register()
    config_name = flags.get("--config-name") or flags.get("-cn") or "config"
    config_dir = flags.get("--config-dir") or flags.get("-cd")
    if config_dir and not Path(config_dir).is_dir():
        raise ConfigError("--config-dir", f"not a folder: {config_dir}")
    # the Hydra settings compose with every set of group choices: hydra/launcher=nope or
    # hydra.launcher.n_jobs=two is refused here, and check_hydra_node sees the launcher they choose
    hydra_overrides = [*(o for o in overrides if is_hydra(o)), *launch_tail]
    GlobalHydra.instance().clear()
    try:
        hydra_app("pkg://heli_cli.conf", config_dir or None)
        composer = _Composer(config_name, hydra_overrides, keep=keep)
        expanded = composer.expand_globs(overrides)
        own = [o for o in expanded if not is_hydra(o)]
        search = search_sweeper(expanded) is not None
        jobs = sweep_job_count(expanded)
        if jobs > max_jobs:
            raise KeyedError("--max-jobs", f"the sweep has {jobs:,} jobs, more than the limit of {max_jobs:,}; "
                                           f"check its values, or pass --max-jobs {jobs} to run them all")
        combos = search_bounds(own) if search else split_jobs(own)
        if search:
            _check_objective(composer.compose(combos[0]), composer.directions)
        with _check_progress(len(combos)) as advance:
            for combo in combos:
                try:
                    checked = composer.check(combo)
                except ConfigError:
                    raise
                except GuardError as exc:
                    raise ConfigError(exc.key, str(exc).removeprefix(f"{exc.key}: ")) from exc
                except Exception as exc:
                    raise ConfigError("override", one_line(exc)) from exc
                if on_job is not None:
                    on_job(checked)
                advance()
    except KeyedError:
        raise
    except Exception as exc:
        raise ConfigError("override", one_line(exc)) from exc
    finally:
        GlobalHydra.instance().clear()
    written_out = {old: new for old, new in zip(overrides, expanded) if old != new}
    return [written_out.get(arg, arg) for arg in args]


def _check_objective(cfg, directions) -> None:
    """A search sweep (``hydra/sweeper=optuna``) minimises its jobs' ``objective``: one must be set, one metric per
    ``hydra.sweeper.direction``."""
    from omegaconf import ListConfig

    from heli_cli.config.plan import check_objective
    from heli_cli.metrics.labels import OBJECTIVES

    objective = check_objective(cfg)
    if objective is None:
        raise ConfigError("objective", "a search sweep (hydra/sweeper=optuna) minimises a metric: set objective=NAME; "
                                       f"allowed: {', '.join(OBJECTIVES)}")
    wanted = len(directions) if isinstance(directions, (list, tuple, ListConfig)) else 1
    given = 1 if isinstance(objective, str) else len(objective)
    if wanted != given:
        raise ConfigError("objective", f"names {given} metric(s) and hydra.sweeper.direction {wanted}: give one "
                                       "metric per direction (objective=[rmse_z1,control_energy] with "
                                       "hydra.sweeper.direction=[minimize,minimize])")


def _check_progress(jobs: int):
    """A progress bar over the sweep's check (``sinks.terminal.count_bar``) when it is long; yields ``advance()``."""
    from contextlib import nullcontext

    if jobs < CHECK_PROGRESS_MIN:
        return nullcontext(lambda: None)
    from heli_cli.sinks.terminal import count_bar

    return count_bar(jobs, "checking the sweep's jobs")


def compose_config(*overrides: str, config_name: str = "config"):
    """heli's config composed with Hydra overrides, for use from Python (tests, notebooks).

    Write the case as a string here: ``compose_config('case="2"', "sim.T=5")``.
    """
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from heli_cli.config.schema import register

    register()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
            return compose(config_name=config_name, overrides=list(overrides))
    finally:
        GlobalHydra.instance().clear()
