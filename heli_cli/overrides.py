"""The override grammar heli reads and writes, in one place: ``[+|++|~]KEY[@PACKAGE]=VALUE`` (Hydra's syntax),
its quoting, Hydra's own keys and flags, how a person reads an override list, a sweep's job folder names (as
Hydra and ``conf/config.yaml`` name them), its jobs (Hydra's own parser) and their count.

Ground floor: nothing of heli but its errors is imported (Hydra's parsers only
inside the functions that use them), so the commands that list and tabulate runs
import it too.
"""

from __future__ import annotations

import hashlib
import math
import re

#: Hydra flags that take a value (the value is not an override).
VALUE_FLAGS = {"--config-dir", "-cd", "--config-path", "-cp", "--config-name", "-cn", "--cfg", "-c",
               "--package", "-p", "--experimental-rerun"}
#: Hydra flags after which nothing is run, so nothing needs checking.
INFO_FLAGS = {"--cfg", "-c", "--info", "-i", "--help", "-h", "--hydra-help", "--shell-completion", "-sc", "--version"}
#: The most jobs a sweep may have unless its command says more (``heli run --max-jobs N``): a sweep that
#: large is more often a typo in a range than an intention, and its check alone would take minutes.
MAX_JOBS = 10_000
#: What Hydra's ``--info`` may take as its (optional) value (``--info`` alone: ``all``).
INFO_TOPICS = ("all", "config", "defaults", "defaults-tree", "plugins", "searchpath")

_CASE = re.compile(r"^(\+{0,2}case)=(\d+(?:,\d+)*)$")
_PLAIN = re.compile(r"[A-Za-z0-9_./-]+")


def key_of(override: str, package: bool = True) -> str:
    """``+hydra.launcher.n_jobs=2`` -> ``hydra.launcher.n_jobs``; ``hydra/launcher=joblib`` -> ``hydra/launcher``.

    ``package=False`` also drops a ``@PACKAGE`` (``controller@x=paper`` -> ``controller``),
    the key Hydra's ``override_dirname`` excludes by.
    """
    key = override.split("=", 1)[0].lstrip("+~")
    return key if package else key.split("@", 1)[0]


def value_of(override: str) -> str | None:
    """The text after the first ``=``, quotes kept; None for ``~key`` without a value."""
    return override.split("=", 1)[1] if "=" in override else None


def is_hydra_key(key: str) -> bool:
    return key == "hydra" or key.startswith(("hydra.", "hydra/"))


def is_hydra(override: str) -> bool:
    """The override sets one of Hydra's own settings (``hydra.*``, ``hydra/launcher=...``)."""
    return is_hydra_key(key_of(override))


def unquote(value: str) -> str:
    """``'a b'`` or ``"a b"`` -> ``a b``; any other text as it is."""
    return value[1:-1] if len(value) >= 2 and value[0] == value[-1] and value[0] in "'\"" else value


def quote_value(text: str) -> str:
    """``text`` as a Hydra override value: quoted when it holds anything but ``A-Za-z0-9_./-``."""
    if _PLAIN.fullmatch(text):
        return text
    quote = "'" if "'" not in text else '"'
    return quote + text + quote


def split_override(text: str) -> tuple[str, str | None]:
    """``+disturbance.scale=0.5`` -> (``disturbance.scale``, ``0.5``); quotes around the value go.

    A deletion without a value (``~rerun``) has the value None.
    """
    key, _, value = text.partition("=")
    deleted = key.startswith("~")
    value = unquote(value.strip())
    return key.lstrip("+~"), (None if deleted and not value else value)


def quote_case(args: list[str]) -> list[str]:
    """``case=1`` -> ``case="1"`` (also ``case=1,2,3``): a group choice must be a string,
    and Hydra's override parser reads a bare 1 as an integer."""
    out = []
    for arg in args:
        m = _CASE.match(arg)
        out.append(f'{m.group(1)}=' + ",".join(f'"{v}"' for v in m.group(2).split(",")) if m else arg)
    return out


def split_args(args: list[str]) -> tuple[list[str], dict[str, str], bool]:
    """A Hydra command line -> (overrides, value flags, whether an info flag is present)."""
    overrides, flags, info = [], {}, False
    i = 0
    while i < len(args):
        arg = args[i]
        if _takes_value(args, i):
            flags[arg] = args[i + 1]
            info |= arg in INFO_FLAGS
            i += 2
            continue
        if arg.startswith("-"):
            key = arg.split("=", 1)[0]
            if key in VALUE_FLAGS:
                flags[key] = value_of(arg) or ""
            info |= key in INFO_FLAGS
        else:
            overrides.append(arg)
        i += 1
    return overrides, flags, info


def _takes_value(args: list[str], i: int) -> bool:
    """Whether ``args[i]`` is a flag followed by its value: one of ``VALUE_FLAGS``, or ``--info`` and a topic."""
    if i + 1 >= len(args):
        return False
    return args[i] in VALUE_FLAGS or (args[i] in ("--info", "-i") and args[i + 1] in INFO_TOPICS)


def label(overrides) -> str:
    """Overrides as a person reads them: ``['case="2"', 'sim.T=10']`` -> ``case=2 sim.T=10``."""
    shown = [str(o).replace('"', "").replace("'", "") for o in overrides]
    return " ".join(shown) if shown else "defaults"


def slug(text: str, limit: int = 80) -> str:
    """A path-safe, readable folder name from Hydra's ``override_dirname`` (the ``heli_slug`` resolver).

    ``controller/nominal=paper,initial.x1=[0.1,-0.2]`` -> ``controller-nominal=paper,initial.x1=0.1_-0.2``:
    ``,`` stays the separator between overrides, inside ``[...]``/``{...}`` it becomes ``_``;
    quotes and brackets go, ``/``, spaces and anything else unsafe become ``-``. A name
    longer than ``limit`` is cut and ends in a hash of the whole text, so it stays distinct.
    """
    out, depth = [], 0
    for ch in text:
        if ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth = max(depth - 1, 0)
        elif ch in "'\"\\":
            continue
        elif ch == "," and depth:
            out.append("_")
        elif ch == ":" and depth:
            out.append("-")
        elif ch.isascii() and (ch.isalnum() or ch in "._=,+-"):
            out.append(ch)
        else:
            out.append("-")
    safe = re.sub(r"-{2,}", "-", "".join(out)).strip("-.") or "default"
    if len(safe) > limit:
        digest = hashlib.sha1(text.encode()).hexdigest()[:8]
        safe = safe[: limit - 9].rstrip("-.") + "-" + digest
    return safe


def override_dirname(overrides, kv_sep: str = "=", item_sep: str = ",", exclude_keys=()) -> str:
    """Hydra's ``hydra.job.override_dirname``, as Hydra's config loader makes it (tests/test_overrides.py checks it)."""
    excluded = set(exclude_keys)
    lines = sorted(o for o in overrides if key_of(o, package=False) not in excluded)
    return re.sub("[=]", kv_sep, item_sep.join(lines))


def split_jobs(overrides: list[str], config_loader=None) -> list[list[str]]:
    """Each job's overrides, in job order, as Hydra's basic sweeper makes them: one list of ``key=value`` per key
    (a sweep's values in its order, a key given twice at its first place with its last values), their product
    with the last key varying fastest. HydraException for a sweep without a list of values (an interval).
    ``config_loader``: Hydra's, which lists a group's options for a ``glob(...)`` (none: a glob is refused)."""
    import itertools

    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    values: dict[str, list[str]] = {}
    for override in OverridesParser.create(config_loader=config_loader).parse_overrides(overrides):
        key = override.get_key_element()
        if not override.is_sweep_override():
            values[key] = [f"{key}={override.get_value_element_as_str()}"]
        elif override.is_discrete_sweep():
            values[key] = [f"{key}={value}" for value in override.sweep_string_iterator()]
        else:
            raise HydraException(f"BasicSweeper does not support sweep type : {override.value_type.name}")
    return [list(job) for job in itertools.product(*values.values())]


def hydra_order(args: list[str]) -> list[str]:
    """``args`` as Hydra's argument parser reads them: the overrides first, then the flags (with their values).

    Hydra's parser takes the overrides as one positional list, so an override after
    a flag that follows an override is "unrecognized"; a user writes flags anywhere.
    The overrides keep their order (a later one wins), and so do the flags.
    """
    overrides, flags = [], []
    i = 0
    while i < len(args):
        arg = args[i]
        if _takes_value(args, i):
            flags += args[i:i + 2]
            i += 2
            continue
        (flags if arg.startswith("-") else overrides).append(arg)
        i += 1
    return [*overrides, *flags]


def parse_hydra_args(args: list[str], parser):
    """Hydra's parse of a command line (its ``argparse`` namespace), flags and overrides in any order.

    ``parser`` reads ``hydra.main``'s flags (``config.hydra_args.args_parser()``); its ``error`` is replaced here.

    Raises ``KeyedError`` naming the flag for one Hydra does not know or a flag
    without its value (Hydra's parser would print its usage and exit).
    """
    from heli_cli.errors import KeyedError

    def refuse(message: str):
        flag = re.match(r"argument (\S+?)(?:/\S+)?: (.*)$", message)
        if flag:
            raise KeyedError(flag.group(1), flag.group(2))
        unknown = message.removeprefix("unrecognized arguments: ").split()
        raise KeyedError(unknown[0] if unknown else "arguments", "not an option of heli run (see heli run --help)")

    parser.error = refuse  # argparse's own would print the usage and exit
    return parser.parse_args(hydra_order(args))


def count_jobs(overrides: list[str]) -> int:
    """How many jobs Hydra's basic sweeper makes of these overrides, without making them (may raise).

    The product of each key's number of values: a list's length, a range's
    (``range(1,100000000)`` is counted, not expanded); a key given twice counts
    its last override, as the sweeper keeps it. A ``glob(...)`` needs the config's
    groups (``config.compose`` turns it into the list of options first): ValueError.
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser

    sizes: dict[str, int] = {}
    for override in OverridesParser.create().parse_overrides(overrides):
        sizes[override.get_key_element()] = _values(override)
    return math.prod(sizes.values())


def _values(override) -> int:
    """The number of values one parsed override sweeps over (1 for a plain value); KeyedError for a sweep that
    has no list of values (an interval, a range with step 0)."""
    from decimal import Decimal

    from hydra.core.override_parser.types import ChoiceSweep, Glob, RangeSweep

    from heli_cli.errors import KeyedError

    if not override.is_sweep_override():
        return 1
    key, value, text = override.key_or_group, override.value(), override.input_line.split("=", 1)[-1]
    if isinstance(value, ChoiceSweep):
        return len(value.list)
    if isinstance(value, RangeSweep):
        if value.step == 0:
            raise KeyedError(key, f"{text}: a range's step must not be 0")
        steps = value.range()
        if isinstance(steps, range):
            return len(steps)
        return max(math.ceil((Decimal(steps.stop) - Decimal(steps.start)) / Decimal(steps.step)), 0)
    if isinstance(value, Glob):
        raise ValueError(f"{override.input_line}: a glob is counted once its group's options are known")
    raise KeyedError(key, f"{text}: a sweep of a list of values is a,b,c or range(start,stop,step); "
                          "an interval has no such list")


#: The sweepers that search a space (each job's values sampled from the swept keys' choices, ranges and intervals)
#: rather than run the grid of its lists: a sweep on one runs ``hydra.sweeper.n_trials`` jobs.
SEARCH_SWEEPERS = ("optuna",)


def search_sweeper(overrides: list[str]) -> str | None:
    """The search sweeper the command line chooses (``hydra/sweeper=optuna``: ``SEARCH_SWEEPERS``), or None."""
    chosen = _last_value([o for o in overrides if not o.startswith("~")], "hydra/sweeper")
    return chosen if chosen in SEARCH_SWEEPERS else None


def _last_value(overrides: list[str], key: str) -> str | None:
    """The value the last override of ``key`` gives it (unquoted), or None when no override sets it."""
    given = [unquote(value_of(o) or "") for o in overrides if key_of(o) == key]
    return given[-1] if given else None


def sweep_job_count(overrides: list[str]) -> int:
    """How many jobs a sweep of these overrides makes, counted without making them: a search sweeper's trials
    (``search_trials``), else the grid of the non-Hydra overrides (``count_jobs``)."""
    if search_sweeper(overrides) is not None:
        return search_trials(overrides)
    return count_jobs([o for o in overrides if not is_hydra(o)])


def search_trials(overrides: list[str]) -> int:
    """How many jobs a search sweep runs: its last ``hydra.sweeper.n_trials=N``, else the sweeper's default;
    with ``hydra/sweeper/sampler=grid``, at most the grid's size (Optuna's grid sampler stops there)."""
    given = _last_value(overrides, "hydra.sweeper.n_trials")
    if given is not None:
        if not given.isdigit():
            from heli_cli.errors import KeyedError

            raise KeyedError("hydra.sweeper.n_trials", f"must be a whole number of jobs, got {given!r}")
        trials = int(given)
    else:
        from hydra_plugins.hydra_optuna_sweeper.config import OptunaSweeperConf

        trials = OptunaSweeperConf.n_trials
    if _last_value(overrides, "hydra/sweeper/sampler") == "grid":
        trials = min(trials, count_jobs([o for o in overrides if not is_hydra(o)]))
    return trials


def search_bounds(overrides: list[str]) -> list[list[str]]:
    """The jobs that check a search space once at its bounds: the first job has every swept key at its first
    value (a choice's first, a range's or interval's low end); then one job for each other value of one key (each
    of a choice's values, a range's last step, an interval's high end), the other keys at their first value.
    Not the grid: a search samples its jobs, so a key's bounds are what can be checked before it runs."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import ChoiceSweep, IntervalSweep, RangeSweep

    from heli_cli.errors import KeyedError

    parsed = OverridesParser.create().parse_overrides(overrides)
    values: list[list[str]] = []
    for override in parsed:
        key, value = override.input_line.split("=", 1)[0], override.value()
        if not override.is_sweep_override():
            ends = [override.get_value_element_as_str()]
        elif isinstance(value, ChoiceSweep):
            ends = list(override.sweep_string_iterator())
        elif isinstance(value, IntervalSweep):
            ends = [str(value.start), str(value.end)]
        elif isinstance(value, RangeSweep):  # Optuna's range ends at the last step at or below its stop
            from decimal import Decimal

            start, stop, step = (Decimal(str(x)) for x in (value.start, value.stop, value.step))
            if step <= 0 or stop < start:
                raise KeyedError(override.key_or_group, f"{override.input_line.split('=', 1)[1]}: a search's range "
                                 "goes up from its start to its stop, with a step above 0")
            last = start + step * ((stop - start) // step)
            ends = [str(value.start), str(type(value.start + value.step)(last))]
        else:  # a glob: config.compose writes it out as its options first
            raise ValueError(f"{override.input_line}: a glob is checked once its group's options are known")
        values.append([f"{key}={v}" for v in dict.fromkeys(ends)])
    first = [v[0] for v in values]
    return [first] + [first[:i] + [other] + first[i + 1:] for i, v in enumerate(values) for other in v[1:]]
