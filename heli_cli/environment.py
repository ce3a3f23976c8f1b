"""The environment: the one heli started with, what programs heli starts get, and what a job may set.

Hydra applies a job's ``hydra.job.env_set`` to ``os.environ`` while the job
runs. A config is data: it must not choose the dynamic loader, the path, git's
config or the shell of a program heli starts. So every program heli starts (git,
the Rerun viewer) gets ``program_env()``: this process's environment as it was
when heli's modules were first imported, before any job ran, never a job's, with
Rerun's usage analytics off (``RERUN_ANALYTICS_OFF``). And
a job may set only the variables of ``JOB_ENV_RULE`` (``config.guard`` checks
them wherever ``env_set`` can come from).
"""

from __future__ import annotations

import os
import re

#: "1" when the sweep is being resumed (``heli run --resume``): a finished job is skipped.
RESUME_ENV = "HELI_RESUME"
#: The number of jobs of the sweep, for the ``k/N`` of each job's line.
JOBS_ENV = "HELI_SWEEP_JOBS"

#: The variables a job may set through ``hydra.job.env_set``: heli's own, and the thread counts of
#: the numeric libraries (``OMP_NUM_THREADS``, ``NUMBA_NUM_THREADS``, ``VECLIB_MAXIMUM_THREADS``, ...).
JOB_ENV_NAMES = (RESUME_ENV, JOBS_ENV)
_THREAD_COUNT = re.compile(r"[A-Z][A-Z0-9_]*_(?:NUM|MAX|MAXIMUM)_THREADS")
JOB_ENV_RULE = f"{', '.join(JOB_ENV_NAMES)} or a thread count (NAME_NUM_THREADS, NAME_MAX_THREADS, NAME_MAXIMUM_THREADS)"
#: What such a variable may hold: a count, or a comma-separated list of counts (OpenMP's nested levels).
_COUNTS = re.compile(r"[0-9]+(?:,[0-9]+)*")

#: This process's environment before any job ran: taken when this module is first imported, which the
#: module of Hydra's task does at its own import (``launch/task.py``).
_AT_START = dict(os.environ)


def job_may_set(name: str) -> bool:
    """Whether a job's ``hydra.job.env_set`` may set the variable ``name`` (``JOB_ENV_RULE``)."""
    return name in JOB_ENV_NAMES or _THREAD_COUNT.fullmatch(name) is not None


def is_count(value) -> bool:
    """Whether ``value`` is what a job's variable may hold: digits, or digits separated by commas."""
    return _COUNTS.fullmatch(str(value)) is not None


#: Rerun's usage analytics are off in a program heli starts (the viewer), as heli turns MLflow's telemetry
#: off: rerun-sdk 0.41's viewer records none where ``CI`` is set, whatever its value, unless
#: ``FORCE_RERUN_ANALYTICS`` asks for them. Otherwise its first start in a home prints the analytics banner
#: and writes ``~/.config/rerun/analytics.json`` (tests/cli/test_rerun_analytics.py).
RERUN_ANALYTICS_OFF = ("CI", "1")
RERUN_ANALYTICS_FORCED = "FORCE_RERUN_ANALYTICS"


def program_env() -> dict[str, str]:
    """The environment of a program heli starts (a copy): this process's at its start, Rerun's analytics off."""
    env = {k: v for k, v in _AT_START.items() if k != RERUN_ANALYTICS_FORCED}
    env.setdefault(*RERUN_ANALYTICS_OFF)
    return env


def git_env() -> dict[str, str]:
    """``program_env`` for git: no ``GIT_*`` variable (a ``GIT_CONFIG_COUNT`` could name a hook), no system config."""
    env = {k: v for k, v in _AT_START.items() if not k.startswith("GIT_")}
    env["GIT_CONFIG_NOSYSTEM"] = "1"
    return env
