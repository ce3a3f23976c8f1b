"""A sweep job's config as Hydra's ``load_sweep_config`` gives it, at the cost of one composition per set of
group choices: the batched launcher's and the heli sweeper's (``SweepComposer``).

What ``config.compose._Composer`` does for the check before Hydra runs, this does for the configs
Hydra's launcher hands its jobs, with their ``hydra`` node; ``config.plain.PlainJobs`` reads them as
plain containers where that is exact.
"""

from __future__ import annotations

import re

from heli_cli.config.compose import _Composer, composition_key
from heli_cli.config.plain import PlainJobs, strings


class SweepComposer(_Composer):
    """Hydra's ``load_sweep_config`` (a sweep job's config with its ``hydra`` node) at the cost of one
    composition per distinct set of group choices.

    Hydra's ``load_sweep_config`` composes the primary config with the sweep's Hydra overrides
    and the job's overrides (``RunMode.RUN``). What differs between two jobs with the same group choices
    is only: the value overrides applied to the merged config (in order, in struct mode), the job's
    ``hydra.overrides.task`` and ``hydra.job.override_dirname``. So the config is composed once per set
    of choices (with Hydra's loader, so ``hydra.runtime.choices``, ``config_sources``, ... are Hydra's)
    and each job gets a copy with its values applied and those two keys set as Hydra sets them.
    ``tests/launch/test_batched_launcher.py`` checks the result against ``load_sweep_config`` key for key.
    Job lists with a Hydra override (never made by the basic sweeper) go to Hydra's own loader.
    ``kept``: a set of choices that ``heli run``'s check composed with the same inputs (``compose.composition_key``)
    is taken from it (``launch.checked_sweep.CheckedSweep``), not composed again.
    """

    def __init__(self, config_loader, master_config, kept=None):
        from omegaconf import OmegaConf

        from hydra.core.override_parser.overrides_parser import OverridesParser

        self.master = master_config
        self.kept = kept  #: what ``heli run``'s check composed (``launch.checked_sweep.CheckedSweep``), or None
        self.loader = config_loader
        self.config_name = master_config.hydra.job.config_name
        self.hydra_overrides = list(OmegaConf.to_container(master_config.hydra.overrides.hydra))
        self.parser = OverridesParser.create()
        self.groups, self.group_names, self.parsed, self.bases, self.hydra_refs = {}, {}, {}, {}, {}
        self.hydra_nodes: dict[tuple[str, ...], bytes | None] = {}  #: per set of choices: its Hydra config, pickled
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
        import pickle

        from omegaconf import OmegaConf

        from heli_cli.config.yaml_text import Fragments

        split = self._split(overrides)
        node = None if split is None else self.hydra_nodes.get(split[1])
        if node is None:
            return None
        if ("hydra",) + split[1] not in self.texts:
            base = OmegaConf.to_container(pickle.loads(node).hydra, resolve=False, enum_to_str=True)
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
        from omegaconf import OmegaConf

        parsed = [self._parse(line) for line in overrides]
        choices = tuple(o.input_line for o in parsed if self._is_group(o))
        if choices not in self.hydra_refs:
            job = self._base(choices)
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
        split = self._split(overrides)
        if split is None:
            return self.sweep_config(overrides)[1]
        return self._job(split[1], split[2])

    def _job(self, choices: tuple, values: list):
        """The job config of these group choices with these parsed value overrides applied, as Hydra applies them."""
        from omegaconf import OmegaConf

        from heli_cli.config.apply import apply_overrides

        job = self._base(choices)
        apply_overrides(job, values)
        OmegaConf.copy_cache(from_config=self.master, to_config=job)
        return job

    def hydra_config(self, overrides: list[str], num: int, output_dir: str | None = None):
        """The Hydra config of job ``num`` (``sweep_config``'s ``hydra`` node) without composing it again, or
        None where only ``sweep_config`` gives it (a Hydra override; a node that refers to job keys, or an
        override with an interpolation, which the node's ``overrides.task`` and folder name would hold).

        It is ``{"hydra": node}``, as ``HydraConfig.set_config`` makes it, read-only, with the job's
        ``overrides.task``, ``job.override_dirname``, ``job.id``, ``job.num`` and ``runtime.output_dir``
        (``output_dir``; missing if None, until ``run_job`` sets it, as in Hydra's sweep config) set:
        the job's own object, a copy of its set of choices' node (the job's value overrides apply to
        job keys only, so that node is the same for every job of its choices but for those keys).
        Nothing another job holds is written.
        """
        import pickle

        from omegaconf import OmegaConf

        from heli_cli.config.apply import override_dirname

        parsed, choices, node = self._shared_node(overrides)
        if node is None:
            return None
        hydra_cfg = pickle.loads(node)  # writable: set directly, no context whose exit walks a node a signal cut short
        hydra = hydra_cfg.hydra
        hydra.overrides.task = list(overrides)
        naming = hydra.job.config.override_dirname
        hydra.job.override_dirname = override_dirname(parsed, kv_sep=naming.kv_sep, item_sep=naming.item_sep,
                                                      exclude_keys=naming.exclude_keys)
        hydra.job.id = num
        hydra.job.num = num
        hydra.runtime.output_dir = "???" if output_dir is None else output_dir
        OmegaConf.set_readonly(hydra, True)
        return hydra_cfg

    def job_dir(self, overrides: list[str], num: int, subdir: str) -> str | None:
        """The folder of job ``num`` (``hydra.sweep.dir``/``hydra.sweep.subdir``) without setting up its Hydra
        config, where ``hydra_config`` gives one whose ``subdir`` is ``subdir`` (heli's own:
        ``<num>_<slug of override_dirname>``) and whose ``dir`` is a plain path; else None."""
        import os
        import pickle

        from omegaconf import OmegaConf

        from heli_cli.config.apply import override_dirname
        from heli_cli.overrides import slug

        parsed, choices, node = self._shared_node(overrides)
        if node is None:
            return None
        if ("dirs",) + choices not in self.texts:
            hydra = pickle.loads(node).hydra
            sweep = OmegaConf.to_container(hydra.sweep, resolve=False)
            naming = OmegaConf.to_container(hydra.job.config.override_dirname, resolve=False)
            plain = sweep.get("subdir") == subdir and "${" not in str(sweep.get("dir"))
            self.texts[("dirs",) + choices] = (str(sweep["dir"]), naming) if plain else None
        dirs = self.texts[("dirs",) + choices]
        if dirs is None:
            return None
        root, naming = dirs
        name = override_dirname(parsed, kv_sep=naming["kv_sep"], item_sep=naming["item_sep"],
                                exclude_keys=naming["exclude_keys"])
        return os.path.abspath(os.path.join(root, f"{num}_{slug(name)}"))  # as batched._run_dir makes it

    def _shared_node(self, overrides: list[str]):
        """(parsed overrides, group choices, the pickled Hydra config of its set of choices) for ``hydra_config``
        and ``job_dir``; the config is None where only ``sweep_config`` gives it (see ``hydra_config``)."""
        split = self._split(overrides)
        if split is None or any("${" in line for line in overrides):  # in the node, it would resolve there alone
            return None, None, None
        parsed, choices, _ = split
        if choices not in self.hydra_nodes:
            self.hydra_nodes[choices] = self._hydra_node(overrides)
        return parsed, choices, self.hydra_nodes[choices]

    def _hydra_node(self, overrides: list[str]) -> bytes | None:
        """The Hydra config of these group choices (``{"hydra": node}``, writable, with the sweep's resolver
        cache), pickled (a job's copy loads faster than a deepcopy), or None if the node refers to a key
        outside it (only the full config resolves it)."""
        import pickle

        from omegaconf import OmegaConf, open_dict

        full, _ = self.sweep_config(overrides, job=False)
        node = OmegaConf.to_container(full.hydra, resolve=False)
        if not _refers_only_to_hydra(node):
            return None
        with open_dict(full):
            for key in [k for k in full if k != "hydra"]:
                del full[key]
        OmegaConf.set_readonly(full.hydra, False)
        return pickle.dumps(full)

    def sweep_config(self, overrides: list[str], job: bool = True):
        """``(sweep config, job config)``: what ``load_sweep_config(master, overrides)`` gives, and the same
        without its ``hydra`` node (what the task function receives), as two independent objects
        (``job=False``: None for the second, for a check that needs only the first)."""
        import pickle

        from hydra.types import RunMode
        from omegaconf import OmegaConf, open_dict, read_write

        from heli_cli.config.apply import apply_overrides, override_dirname

        parsed = [self._parse(line) for line in overrides]
        if any(o.is_hydra_override() or o.is_sweep_override() for o in parsed):
            full = self.loader.load_sweep_config(self.master, list(overrides))
            return full, _without_hydra(full) if job else None
        choices = tuple(o.input_line for o in parsed if self._is_group(o))
        values = [o for o in parsed if not self._is_group(o)]
        if choices not in self.bases:
            overrides_ = [*self.hydra_overrides, *choices]
            kept = None if self.kept is None else self.kept.composed(composition_key(self.loader, self.config_name,
                                                                                     overrides_))
            base = pickle.loads(kept) if kept is not None else self.loader.load_configuration(
                config_name=self.config_name, overrides=overrides_, run_mode=RunMode.RUN)
            self.bases[choices] = (kept or pickle.dumps(base), pickle.dumps(_without_hydra(base)))
        full = pickle.loads(self.bases[choices][0])
        apply_overrides(full, values)
        job = self._job(choices, values) if job else None
        hydra = full.hydra
        with read_write(hydra), open_dict(hydra):
            hydra.overrides.task = list(overrides)
            naming = hydra.job.config.override_dirname
            hydra.job.override_dirname = override_dirname(parsed, kv_sep=naming.kv_sep, item_sep=naming.item_sep,
                                                          exclude_keys=naming.exclude_keys)
        OmegaConf.copy_cache(from_config=self.master, to_config=full)
        return full, job


#: What an interpolation in the ``hydra`` node may name for the node alone to resolve it: its own keys
#: and resolvers that read no config key (Hydra's own ``${hydra:...}`` reads the Hydra config).
_HYDRA_ONLY = re.compile(r"\$\{(?!hydra\.|hydra:|now:|heli_slug:)")


def _refers_only_to_hydra(node) -> bool:
    return all(_HYDRA_ONLY.search(text) is None for text in strings(node))


def _without_hydra(cfg):
    """A deep copy of ``cfg`` without its ``hydra`` node (as Hydra's ``run_job`` hands it to the task)."""
    import copy

    from omegaconf import open_dict, read_write

    out = copy.deepcopy(cfg)
    with read_write(out), open_dict(out):
        del out["hydra"]
    return out
