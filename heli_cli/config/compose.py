"""Check command-line overrides before Hydra runs anything.

Every combination of a sweep is composed with ``hydra.compose`` and built into
an experiment, so that a typo or an out-of-range value is reported as one line
naming the key, before any run folder is created or any job starts.
"""

from __future__ import annotations

import re
from pathlib import Path

from heli_cli.config.build import ConfigError

#: Hydra flags that take a value (the value is not an override).
VALUE_FLAGS = {"--config-dir", "-cd", "--config-path", "-cp", "--config-name", "-cn", "--cfg", "-c",
               "--package", "-p", "--experimental-rerun"}
#: Hydra flags after which nothing is run, so nothing needs checking.
INFO_FLAGS = {"--cfg", "-c", "--info", "-i", "--help", "-h", "--hydra-help", "--shell-completion", "-sc", "--version"}
#: Combinations checked one by one; larger sweeps check each value once.
FULL_CHECK_LIMIT = 256

_CASE = re.compile(r"^(\+{0,2}case)=(\d+(?:,\d+)*)$")


def quote_case(args: list[str]) -> list[str]:
    """``case=1`` -> ``case="1"`` (also ``case=1,2,3``): a group choice must be a string,
    and Hydra's override parser reads a bare 1 as an integer."""
    out = []
    for arg in args:
        m = _CASE.match(arg)
        out.append(f'{m.group(1)}=' + ",".join(f'"{v}"' for v in m.group(2).split(",")) if m else arg)
    return out


def split_args(args: list[str]) -> tuple[list[str], dict[str, str], bool]:
    """(overrides, value flags, whether an info flag is present)."""
    overrides, flags, info = [], {}, False
    i = 0
    while i < len(args):
        arg = args[i]
        if arg in VALUE_FLAGS and i + 1 < len(args):
            flags[arg] = args[i + 1]
            info |= arg in INFO_FLAGS
            i += 2
            continue
        if arg.startswith("-"):
            key = arg.split("=", 1)[0]
            if key in VALUE_FLAGS:
                flags[key] = arg.split("=", 1)[1] if "=" in arg else ""
            info |= key in INFO_FLAGS
        else:
            overrides.append(arg)
        i += 1
    return overrides, flags, info


def _is_hydra(override: str) -> bool:
    key = override.lstrip("+~").split("=", 1)[0]
    return key == "hydra" or key.startswith(("hydra.", "hydra/"))


def _combinations(overrides: list[str]) -> list[list[str]]:
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(overrides)
    combos = BasicSweeper.split_arguments(parsed, None)[0]
    if len(combos) <= FULL_CHECK_LIMIT:
        return combos
    # too many: vary one key at a time around the first combination
    first, checks = combos[0], [combos[0]]
    for o in parsed:
        if o.is_sweep_override():
            key = o.get_key_element()
            for value in o.sweep_string_iterator():
                checks.append([f"{key}={value}" if c.split("=", 1)[0] == key else c for c in first])
    return checks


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


def check_overrides(args: list[str]) -> None:
    """Compose and build every combination the arguments describe; raise ConfigError on the first bad one."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from heli_cli.config.build import build_experiment
    from heli_cli.config.schema import register

    overrides, flags, info = split_args(args)
    if info:
        return
    register()
    config_name = flags.get("--config-name") or flags.get("-cn") or "config"
    config_dir = flags.get("--config-dir") or flags.get("-cd")
    own = [o for o in overrides if not _is_hydra(o)]
    if config_dir:
        if not Path(config_dir).is_dir():
            raise ConfigError("--config-dir", f"not a folder: {config_dir}")
        own.append(f"hydra.searchpath=[file://{Path(config_dir).resolve()}]")
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
            for combo in _combinations(own):
                try:
                    cfg = compose(config_name=config_name, overrides=combo)
                    build_experiment(cfg)
                except ConfigError:
                    raise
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
