"""The run plan: the composed config turned, once, into the typed objects a run needs.

The Hydra task builds one ``RunPlan`` per job (``build_plan``); the job, the
Monte Carlo runner and the sinks take its parts and never read the config again:

- ``experiment``: the closed loop, its initial state, the solver settings and the
  settling criterion of the metrics (``config.build.Experiment``);
- ``study``: the Monte Carlo settings, or None for a single run;
- ``output``: what the run folder gets (time series, recording and its settings,
  the terminal summary);
- ``identity``: the config hash and the seeds, for provenance and resume, and the
  run's labels (name, tags, notes: ``config/identity.py``), which the hash leaves out.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

from omegaconf import OmegaConf

from heli_cli.config.build import Experiment, build_experiment
from heli_cli.config.identity import KEYS as LABEL_KEYS
from heli_cli.config.identity import RunLabels, labels_of
from heli_cli.config.plain import PlainNode
from heli_cli.config.yaml_text import ConfigText, to_yaml
from heli_cli.errors import ConfigError
from heli_cli.montecarlo.settings import StudySettings, build_study

#: The top-level keys the config hash leaves out: the run's labels, and the metric a search minimises.
UNHASHED = (*LABEL_KEYS, "objective")


@dataclass(frozen=True)
class RecordingSettings:
    """The Rerun recording of a run (``rerun`` config node)."""

    max_points: int  #: samples per series at most; a longer run is decimated in the recording only
    config_yaml: str  #: the resolved job config, shown beside the plots


@dataclass(frozen=True)
class OutputSettings:
    """What a run writes besides ``metrics.json`` (``output`` and ``rerun`` nodes)."""

    timeseries: bool  #: ``timeseries.parquet`` (a study: ``mc_worst_timeseries.parquet``)
    summary: bool  #: the summary table (a sweep: one line per job) on the terminal
    recording: RecordingSettings | None  #: ``recording.rrd``, or None for no recording


@dataclass(frozen=True)
class RunIdentity:
    config_hash: str  #: sha256 of the resolved job config without its ``hydra`` node and labels, 16 hex digits
    seeds: dict  #: the seeds of the run: ``rbf``, ``disturbance``, ``sensors`` where they apply
    labels: RunLabels = RunLabels()  #: name, tags, notes


@dataclass(frozen=True)
class RunPlan:
    experiment: Experiment
    study: StudySettings | None
    output: OutputSettings
    identity: RunIdentity


def config_hash(cfg, text: ConfigText | None = None) -> str:
    """sha256 of the resolved job config (without the ``hydra`` node), first 16 hex digits.

    The run's labels (``name``, ``tags``, ``notes``) and ``objective`` are left out
    (``UNHASHED``): they name the experiment or say what a search reads of it, they
    are not part of it. A config without them (a run made before they existed)
    hashes as it did then. ``text``: the config's ``ConfigText``, if
    the caller has it (the same hash, from its one container conversion).
    """
    text = ConfigText(cfg) if text is None else text
    if text.plain is not None:
        yaml_text = text.plain_sorted(without=UNHASHED)
    else:
        kept = [k for k in cfg.keys() if k not in UNHASHED]
        if len(kept) != len(cfg):
            cfg = OmegaConf.masked_copy(cfg, kept)
        yaml_text = to_yaml(cfg, resolve=True, sort_keys=True)
    return hashlib.sha256(yaml_text.encode()).hexdigest()[:16]


def _seeds(cfg) -> dict:
    seeds = {"rbf": int(cfg.controller.rbf.seed)} if "rbf" in cfg.controller else {}
    if "seed" in cfg.disturbance:
        seeds["disturbance"] = int(cfg.disturbance.seed)
    if cfg.get("sensors") is not None and cfg.sensors.kind != "ideal":
        seeds["sensors"] = int(cfg.sensors.seed)
    return seeds


def _max_points(cfg) -> int:
    max_points = int(cfg.rerun.max_points)
    if max_points < 2:
        raise ConfigError("rerun.max_points", f"must be >= 2 (samples per series), got {max_points}")
    return max_points


def check_objective(cfg) -> str | tuple[str, ...] | None:
    """The config's ``objective``: None, one of ``metrics.labels.OBJECTIVES``, or a non-empty list of them (a
    multi-objective search), returned as a tuple; else ConfigError naming the key."""
    from heli_cli.metrics.labels import OBJECTIVES

    objective = cfg.get("objective")
    if objective is None:
        return None
    names = (objective,) if isinstance(objective, str) else tuple(objective) if _is_list(objective) else None
    if not names:
        raise ConfigError("objective", f"must be a metric or a list of metrics, got {objective!r}; allowed: "
                          f"{', '.join(OBJECTIVES)}")
    for name in names:
        if name not in OBJECTIVES:
            raise ConfigError("objective", f"{name!r} is not a metric a sweep minimises; allowed: {', '.join(OBJECTIVES)}")
    return objective if isinstance(objective, str) else names


def _is_list(value) -> bool:
    from omegaconf import ListConfig

    return isinstance(value, (list, tuple, ListConfig))


def build_output(cfg, text: ConfigText | None = None) -> OutputSettings:
    text = ConfigText(cfg) if text is None else text
    recording = RecordingSettings(_max_points(cfg), text.resolved()) if cfg.rerun.enabled else None
    return OutputSettings(timeseries=bool(cfg.output.timeseries), summary=bool(cfg.output.summary), recording=recording)


def build_plan(cfg, check_keys: bool = True, text: ConfigText | None = None, built: tuple | None = None) -> RunPlan:
    """Check and build everything a job needs from its composed config; raise ConfigError naming the key.

    ``check_keys=False`` skips the schema-key walk (for a caller that knows no key was added);
    ``text``: the config's ``ConfigText``, when the caller writes the config's text too (a sweep job's snapshot);
    ``built``: ``check_plan``'s ``(experiment, study)`` of this same config (a sweep's check built them), which
    the plan takes instead of building them again (their key walk and range checks passed there).
    """
    text = ConfigText(cfg) if text is None else text
    node = cfg if text.plain is None else PlainNode(text.plain)
    if built is None:
        experiment = build_experiment(cfg, check_keys=check_keys, plain=text.plain)
        study = build_study(node.mc, experiment)
    else:
        experiment, study = built
    check_objective(node)
    identity = RunIdentity(config_hash(cfg, text), _seeds(node), labels_of(node))
    return RunPlan(experiment, study, build_output(node, text), identity)


def check_plan(cfg, check_keys: bool = True) -> tuple[Experiment, StudySettings | None]:
    """``build_plan`` without what only a running job needs (the hash, the config text): the sweep check.

    ``cfg`` may be a ``PlainNode`` (a job read from plain containers, ``config.plain.PlainJobs``).
    Returns the plan's experiment and study (a sweep may start simulating it: ``launch.checked_sweep``)."""
    text = ConfigText(cfg)
    node = cfg if text.plain is None else PlainNode(text.plain)
    experiment = build_experiment(cfg, check_keys=check_keys, plain=text.plain)
    study = build_study(node.mc, experiment)
    _max_points(node)
    check_objective(node)
    return experiment, study
