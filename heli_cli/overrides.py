"""The override grammar heli reads and writes, in one place.

An override is ``[+|++|~]KEY[@PACKAGE]=VALUE`` (Hydra's syntax): ``key_of`` and
``value_of`` split it, ``is_hydra_key`` tells Hydra's own settings
(``hydra.*``, ``hydra/*``) from heli's, ``unquote`` / ``quote_value`` take
quotes off a value and put them on, ``split_override`` gives the (key, value)
pair a table column gets, ``quote_case`` makes ``case=1`` the group choice it
means, ``split_args`` tells overrides from Hydra's flags, ``label`` is how a
person reads an override list, and ``slug`` / ``override_dirname`` name a
sweep's job folders as Hydra and ``conf/config.yaml`` do. ``split_jobs`` splits a
sweep into its jobs with Hydra's own parser.

Ground floor: nothing of heli is imported (Hydra's parser only inside
``split_jobs``), so the commands that list and tabulate runs import it too.
"""

from __future__ import annotations

import hashlib
import re

#: Hydra flags that take a value (the value is not an override).
VALUE_FLAGS = {"--config-dir", "-cd", "--config-path", "-cp", "--config-name", "-cn", "--cfg", "-c",
               "--package", "-p", "--experimental-rerun"}
#: Hydra flags after which nothing is run, so nothing needs checking.
INFO_FLAGS = {"--cfg", "-c", "--info", "-i", "--help", "-h", "--hydra-help", "--shell-completion", "-sc", "--version"}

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
        if arg in VALUE_FLAGS and i + 1 < len(args):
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
    """Hydra's ``hydra.job.override_dirname`` (``config_loader_impl.get_overrides_dirname``)."""
    excluded = set(exclude_keys)
    lines = sorted(o for o in overrides if key_of(o, package=False) not in excluded)
    return re.sub("[=]", kv_sep, item_sep.join(lines))


def split_jobs(overrides: list[str]) -> list[list[str]]:
    """Each job's overrides, in job order, as Hydra's ``BasicSweeper`` makes them (may raise)."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(overrides)
    return [job for batch in BasicSweeper.split_arguments(parsed, None) for job in batch]
