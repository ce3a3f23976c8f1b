"""Check command-line overrides before Hydra runs anything.

Every combination of a sweep is composed with ``hydra.compose`` and built into
an experiment, so that a typo or an out-of-range value is reported as one line
naming the key, before any run folder is created or any job starts.
"""

from __future__ import annotations

import re
from pathlib import Path

from heli_cli.config.plain import PlainJobs
from heli_cli.errors import ConfigError
from heli_cli.overrides import is_hydra, split_args, split_jobs


class _Composer:
    """Hydra's composition of many override lists at the cost of one per distinct set of group choices.

    Hydra composes the defaults list (config-group choices) and then applies the
    value overrides to the merged config in struct mode
    (``ConfigLoaderImpl._apply_overrides_to_config``). This does the same two
    steps, composing once per set of group choices and applying each list's value
    overrides to a copy, with Hydra's own classification (``Overrides``) and
    override functions, so the result is Hydra's, key for key.
    """

    def __init__(self, config_name: str, search_path: list[str]):
        from hydra.core.global_hydra import GlobalHydra
        from hydra.core.override_parser.overrides_parser import OverridesParser

        self.config_name = config_name
        self.search_path = search_path
        self.parser = OverridesParser.create()
        self.loader = GlobalHydra.instance().hydra.config_loader
        self.repo = self.loader._parse_overrides_and_create_caching_repo(config_name, search_path)[1]
        self.groups: dict[str, bool] = {}
        self.parsed: dict[str, object] = {}
        self.bases: dict[tuple[str, ...], bytes] = {}
        self.keys_checked: set[tuple[str, ...]] = set()
        self.plain = PlainJobs(self._base)

    def _base(self, choices: tuple):
        """A fresh copy of the job config of these group choices (composed once)."""
        import pickle

        if choices not in self.bases:
            self._compose(list(choices))
        return pickle.loads(self.bases[choices])

    def _is_group(self, override) -> bool:
        key = override.key_or_group
        if key not in self.groups:
            self.groups[key] = bool(self.repo.group_exists(key))
        return self.groups[key] and not isinstance(override.value(), dict)

    def _parse(self, line: str):
        """One override parsed by Hydra's grammar (parsing is the slow part: a sweep repeats its values)."""
        if line not in self.parsed:
            self.parsed[line] = self.parser.parse_override(line)
        return self.parsed[line]

    def _compose(self, overrides: list[str]):
        import pickle

        from hydra import compose
        from hydra._internal.config_loader_impl import ConfigLoaderImpl
        from omegaconf import open_dict

        from heli_cli.config.guard import check_hydra_node

        parsed = [self._parse(line) for line in overrides]
        choices = tuple(o.input_line for o in parsed if self._is_group(o))
        values = [o for o in parsed if not self._is_group(o)]
        if choices not in self.bases:
            base = compose(config_name=self.config_name, overrides=[*choices, *self.search_path], return_hydra_config=True)
            check_hydra_node(base.hydra)  # a group option from a user's --config-dir may set hydra.* too
            with open_dict(base):
                del base["hydra"]
            self.bases[choices] = pickle.dumps(base)  # a pickled copy loads 4x faster than a deepcopy
        cfg = pickle.loads(self.bases[choices])
        ConfigLoaderImpl._apply_overrides_to_config(values, cfg)
        return cfg, choices, values

    def compose(self, overrides: list[str]):
        """The job config of ``overrides``, as ``hydra.compose`` gives it (without the ``hydra`` node)."""
        return self._compose(overrides)[0]

    def check(self, overrides: list[str]) -> None:
        """Build the run plan of one job; raise ConfigError naming the key.

        Unknown keys can come only from the group options (checked once per set of
        choices) or from ``+``/``++`` overrides (checked in every job that has one).
        """
        from heli_cli.config.plan import check_plain, check_plan

        parsed = [self._parse(line) for line in overrides]
        choices = tuple(o.input_line for o in parsed if self._is_group(o))
        values = [o for o in parsed if not self._is_group(o)]
        if choices in self.keys_checked:  # no key to walk: the plain containers suffice
            plain = self.plain.job(choices, values)
            if plain is not None:
                return check_plain(plain)
        cfg, choices, values = self._compose(overrides)
        appends = any(o.is_add() or o.is_force_add() for o in values)
        check_plan(cfg, check_keys=appends or choices not in self.keys_checked)
        self.keys_checked.add(choices)


class SweepComposer(_Composer):
    """Hydra's ``load_sweep_config`` (a sweep job's config with its ``hydra`` node) at the cost of one
    composition per distinct set of group choices.

    ``ConfigLoaderImpl.load_sweep_config`` composes the primary config with the sweep's Hydra overrides
    and the job's overrides (``RunMode.RUN``). What differs between two jobs with the same group choices
    is only: the value overrides applied to the merged config (in order, in struct mode), the job's
    ``hydra.overrides.task`` and ``hydra.job.override_dirname``. So the config is composed once per set
    of choices (with Hydra's loader, so ``hydra.runtime.choices``, ``config_sources``, ... are Hydra's)
    and each job gets a copy with its values applied and those two keys set as Hydra sets them.
    ``tests/test_batched_launcher.py`` checks the result against ``load_sweep_config`` key for key.
    Job lists with a Hydra override (never made by the basic sweeper) go to Hydra's own loader.
    """

    def __init__(self, config_loader, master_config):
        from omegaconf import OmegaConf

        self.master = master_config
        self.loader = config_loader
        self.config_name = master_config.hydra.job.config_name
        self.hydra_overrides = list(OmegaConf.to_container(master_config.hydra.overrides.hydra))
        from hydra.core.override_parser.overrides_parser import OverridesParser

        self.parser = OverridesParser.create()
        self.repo = self.loader._parse_overrides_and_create_caching_repo(self.config_name, self.hydra_overrides)[1]
        self.groups, self.parsed, self.bases, self.hydra_refs = {}, {}, {}, {}
        self.hydra_nodes: dict[tuple[str, ...], object] = {}  #: per set of choices: its Hydra config, or None
        self.keys_checked: set[tuple[str, ...]] = set()
        self.plain = PlainJobs(self._base)
        self.texts: dict = {}  #: per set of choices: its ``Fragments``; per ("hydra", *choices): its Hydra node's

    def _base(self, choices: tuple):
        """A fresh copy of the job config (without ``hydra``) of these group choices (composed once)."""
        import pickle

        if choices not in self.bases:
            self.sweep_config(list(choices), job=False)
        return pickle.loads(self.bases[choices][1])

    def plain_job(self, overrides: list[str]) -> dict | None:
        """The job config of ``overrides`` as plain containers (``PlainJobs``), or None (``job_config`` gives it)."""
        split = self._split(overrides)
        return None if split is None else self.plain.job(split[1], split[2])

    def fragments(self, overrides: list[str]):
        """The ``Fragments`` of this job's set of group choices (its base's texts), or None without a plain job."""
        from heli_cli.config.yaml_text import Fragments

        split = self._split(overrides)
        base = None if split is None else self.plain.bases.get(split[1])
        if base is None:
            return None
        if split[1] not in self.texts:
            self.texts[split[1]] = Fragments(base)
        return self.texts[split[1]]

    def hydra_yaml(self, overrides: list[str]):
        """``to_yaml`` of the Hydra config ``hydra_config`` gives for ``overrides``, as a function of that config
        (it changes from job to job in five keys only, so the rest is dumped once), or None without one."""
        from omegaconf import OmegaConf

        from heli_cli.config.yaml_text import Fragments

        split = self._split(overrides)
        hydra_cfg = None if split is None else self.hydra_nodes.get(split[1])
        if hydra_cfg is None:
            return None
        if ("hydra",) + split[1] not in self.texts:
            base = OmegaConf.to_container(hydra_cfg.hydra, resolve=False, enum_to_str=True)
            self.texts[("hydra",) + split[1]] = (base, Fragments(base, nest="hydra"))
        base, fragments = self.texts[("hydra",) + split[1]]

        def text(config) -> str:
            node = config.hydra
            job = dict(base["job"], id=node.job.id, num=node.job.num, override_dirname=node.job.override_dirname)
            runtime = dict(base["runtime"], output_dir=node.runtime.output_dir)
            overrides_ = dict(base["overrides"], task=list(node.overrides.task))
            return fragments.dump(dict(base, job=job, runtime=runtime, overrides=overrides_))

        return text

    def validate(self, overrides: list[str]) -> None:
        """Raise what composing the job would raise (the sweeper's check of its batch), composing only if needed."""
        if self.plain_job(overrides) is None:
            self.job_config(overrides)

    def reads_hydra(self, overrides: list[str]) -> bool:
        """Whether the job config refers to the Hydra config (``${hydra:...}``), which only its own run sets."""
        import pickle

        from omegaconf import OmegaConf

        parsed = [self._parse(line) for line in overrides]
        choices = tuple(o.input_line for o in parsed if self._is_group(o))
        if choices not in self.bases:
            self.sweep_config(overrides)
        if choices not in self.hydra_refs:
            job = pickle.loads(self.bases[choices][1])
            self.hydra_refs[choices] = "${hydra:" in str(OmegaConf.to_container(job, resolve=False))
        return self.hydra_refs[choices] or any("hydra:" in line for line in overrides)

    def _split(self, overrides: list[str]):
        """(parsed overrides, group choices, value overrides), or None for a list with a Hydra override."""
        parsed = [self._parse(line) for line in overrides]
        if any(o.is_hydra_override() or o.is_sweep_override() for o in parsed):
            return None
        return parsed, tuple(o.input_line for o in parsed if self._is_group(o)), [o for o in parsed if not self._is_group(o)]

    def must_check_keys(self, overrides: list[str]) -> bool:
        """Whether this job's plan must walk its schema keys (``build_plan(check_keys=...)``): unknown keys come
        only from group options (walked once per set of choices, ``keys_are_known``) or ``+``/``++`` overrides."""
        split = self._split(overrides)
        return split is None or split[1] not in self.keys_checked or any(o.is_add() or o.is_force_add() for o in split[2])

    def keys_are_known(self, overrides: list[str]) -> None:
        """A plan of these overrides passed the schema-key walk: their set of choices adds no unknown key."""
        split = self._split(overrides)
        if split is not None and not any(o.is_add() or o.is_force_add() for o in split[2]):
            self.keys_checked.add(split[1])

    def job_config(self, overrides: list[str]):
        """The job config of ``overrides`` (``sweep_config``'s second half) alone: a check that the list composes."""
        from hydra._internal.config_loader_impl import ConfigLoaderImpl
        import pickle

        from omegaconf import OmegaConf

        split = self._split(overrides)
        if split is None:
            return self.sweep_config(overrides)[1]
        _, choices, values = split
        if choices not in self.bases:
            self.sweep_config(overrides, job=False)
        job = pickle.loads(self.bases[choices][1])
        ConfigLoaderImpl._apply_overrides_to_config(values, job)
        OmegaConf.copy_cache(from_config=self.master, to_config=job)
        return job

    def hydra_config(self, overrides: list[str], num: int):
        """The Hydra config of job ``num`` (``sweep_config``'s ``hydra`` node) without a copy of the node, or
        None where only ``sweep_config`` gives it (a Hydra override; a node that refers to job keys, or an
        override with an interpolation, which the node's ``overrides.task`` and folder name would hold).

        It is ``{"hydra": node}``, as ``HydraConfig.set_config`` makes it, with the job's
        ``overrides.task``, ``job.override_dirname``, ``job.id`` and ``job.num`` set: one object per
        set of group choices, set again for each job, so it holds until the next call (read-only
        meanwhile). The job's value overrides apply to job keys only, so the ``hydra`` node is the
        same for every job of its choices but for those four keys (and the ``runtime.output_dir``
        that ``run_job`` sets).
        """
        from hydra._internal.config_loader_impl import get_overrides_dirname
        from omegaconf import read_write

        split = self._split(overrides)
        if split is None or any("${" in line for line in overrides):  # in the node, it would resolve there alone
            return None
        parsed, choices, _ = split
        if choices not in self.hydra_nodes:
            self.hydra_nodes[choices] = self._hydra_node(overrides)
        hydra_cfg = self.hydra_nodes[choices]
        if hydra_cfg is None:
            return None
        hydra = hydra_cfg.hydra
        with read_write(hydra):
            hydra.overrides.task = list(overrides)
            naming = hydra.job.config.override_dirname
            hydra.job.override_dirname = get_overrides_dirname(overrides=parsed, kv_sep=naming.kv_sep,
                                                               item_sep=naming.item_sep, exclude_keys=naming.exclude_keys)
            hydra.job.id = num
            hydra.job.num = num
            hydra.runtime.output_dir = "???"  # missing until run_job sets it, as in Hydra's sweep config
        return hydra_cfg

    def _hydra_node(self, overrides: list[str]):
        """The Hydra config of these group choices (``{"hydra": node}``, read-only, with the sweep's resolver
        cache), or None if the node refers to a key outside it (only the full config resolves it)."""
        from omegaconf import OmegaConf, open_dict

        full, _ = self.sweep_config(overrides, job=False)
        node = OmegaConf.to_container(full.hydra, resolve=False)
        if not _refers_only_to_hydra(node):
            return None
        with open_dict(full):
            for key in [k for k in full if k != "hydra"]:
                del full[key]
        OmegaConf.set_readonly(full.hydra, True)
        return full

    def sweep_config(self, overrides: list[str], job: bool = True):
        """``(sweep config, job config)``: what ``load_sweep_config(master, overrides)`` gives, and the same
        without its ``hydra`` node (what the task function receives), as two independent objects
        (``job=False``: None for the second, for a check that needs only the first)."""
        import pickle

        from hydra._internal.config_loader_impl import ConfigLoaderImpl, get_overrides_dirname
        from hydra.types import RunMode
        from omegaconf import OmegaConf, open_dict, read_write

        parsed = [self._parse(line) for line in overrides]
        if any(o.is_hydra_override() or o.is_sweep_override() for o in parsed):
            full = self.loader.load_sweep_config(self.master, list(overrides))
            return full, _without_hydra(full) if job else None
        choices = tuple(o.input_line for o in parsed if self._is_group(o))
        values = [o for o in parsed if not self._is_group(o)]
        if choices not in self.bases:
            base = self.loader.load_configuration(config_name=self.config_name, overrides=[*self.hydra_overrides, *choices],
                                                  run_mode=RunMode.RUN)
            self.bases[choices] = (pickle.dumps(base), pickle.dumps(_without_hydra(base)))
        full_bytes, job_bytes = self.bases[choices]
        full = pickle.loads(full_bytes)
        ConfigLoaderImpl._apply_overrides_to_config(values, full)
        if job:
            job = pickle.loads(job_bytes)
            ConfigLoaderImpl._apply_overrides_to_config(values, job)
            OmegaConf.copy_cache(from_config=self.master, to_config=job)
        else:
            job = None
        hydra = full.hydra
        with read_write(hydra), open_dict(hydra):
            hydra.overrides.task = list(overrides)
            naming = hydra.job.config.override_dirname
            hydra.job.override_dirname = get_overrides_dirname(overrides=parsed, kv_sep=naming.kv_sep,
                                                               item_sep=naming.item_sep, exclude_keys=naming.exclude_keys)
        OmegaConf.copy_cache(from_config=self.master, to_config=full)
        return full, job


#: What an interpolation in the ``hydra`` node may name for the node alone to resolve it: its own keys
#: and resolvers that read no config key (Hydra's own ``${hydra:...}`` reads the Hydra config).
_HYDRA_ONLY = re.compile(r"\$\{(?!hydra\.|hydra:|now:|heli_slug:)")


def _refers_only_to_hydra(node) -> bool:
    if isinstance(node, str):
        return _HYDRA_ONLY.search(node) is None
    if isinstance(node, dict):
        return all(_refers_only_to_hydra(v) for v in node.values())
    if isinstance(node, list):
        return all(_refers_only_to_hydra(v) for v in node)
    return True


def _without_hydra(cfg):
    """A deep copy of ``cfg`` without its ``hydra`` node (as Hydra's ``run_job`` hands it to the task)."""
    import copy

    from omegaconf import open_dict, read_write

    out = copy.deepcopy(cfg)
    with read_write(out), open_dict(out):
        del out["hydra"]
    return out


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
            allowed = ", ".join(o for o in options if not o.startswith("base_"))
            return f"{group}={name}: unknown option" + (f"; allowed: {allowed}" if allowed else "")
    cause = exc
    while cause.__cause__ is not None and not isinstance(cause, OmegaConfBaseException):
        cause = cause.__cause__
    if isinstance(cause, OmegaConfBaseException):
        key = getattr(cause, "full_key", None) or "config"
        message = str(cause).splitlines()[0]
        obj = getattr(cause, "object_type", None)
        fields = getattr(obj, "__dataclass_fields__", None)
        if "not in" in message and fields:
            message += f"; allowed keys: {', '.join(fields)}"
        return f"{key}: {message}"
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return " ".join(lines[:2]) if lines else type(exc).__name__


def check_allowed(args: list[str], study: bool = False) -> None:
    """The guard alone (``heli_cli.config.guard``), on the override strings: raise ConfigError naming the key."""
    from heli_cli.config.guard import GuardError, check_overrides_allowed

    overrides, _, info = split_args(args)
    if info:
        return
    try:
        check_overrides_allowed(overrides, study=study)
    except GuardError as exc:
        raise ConfigError(exc.key, str(exc).removeprefix(f"{exc.key}: ")) from exc


def check_overrides(args: list[str], study: bool = False) -> None:
    """Check every job the arguments describe before anything runs; raise ConfigError on the first bad one.

    First the guard (``heli_cli.config.guard``: no ``_target_``, no deletions, only
    the Hydra settings heli allows); then every combination of the sweep is composed
    (see ``_Composer``: a few milliseconds each) with the Hydra settings (their
    ``hydra`` node checked by ``guard.check_hydra_node``) and built into an experiment.
    """
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from heli_cli.config.guard import GuardError
    from heli_cli.config.schema import register

    overrides, flags, info = split_args(args)
    if info:
        return
    check_allowed(args, study=study)
    register()
    config_name = flags.get("--config-name") or flags.get("-cn") or "config"
    config_dir = flags.get("--config-dir") or flags.get("-cd")
    own = [o for o in overrides if not is_hydra(o)]
    search_path = []
    if config_dir:
        if not Path(config_dir).is_dir():
            raise ConfigError("--config-dir", f"not a folder: {config_dir}")
        search_path.append(f"hydra.searchpath=[file://{Path(config_dir).resolve()}]")
    # the Hydra settings compose with every set of group choices: hydra/launcher=nope or
    # hydra.launcher.n_jobs=two is refused here, and check_hydra_node sees the launcher they choose
    search_path += [o for o in overrides if is_hydra(o)]
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
            composer = _Composer(config_name, search_path)
            for combo in split_jobs(own):
                try:
                    composer.check(combo)
                except ConfigError:
                    raise
                except GuardError as exc:
                    raise ConfigError(exc.key, str(exc).removeprefix(f"{exc.key}: ")) from exc
                except Exception as exc:
                    raise ConfigError("override", one_line(exc)) from exc
    except ConfigError:
        raise
    except Exception as exc:
        raise ConfigError("override", one_line(exc)) from exc
    finally:
        GlobalHydra.instance().clear()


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
