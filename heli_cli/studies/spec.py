"""A study file, read and checked before anything runs.

```yaml
description: Cases 1-3 of Section 4            # one line, shown by `heli experiment` without a name
estimate: about 1 min on 2 cores                 # how long it takes, shown by `heli experiment NAME --help`
overrides:                                       # Hydra overrides of the sweep (`heli run -m ...`),
  - case=1,2,3                                   #   one per line: YAML would split [case=1,2,3] at commas
tables:                                          # tables written into <sweep>/tables/
  - name: paper_cases                            # file stem: paper_cases.csv, .md, .tex, ...
    columns: [case, status, rmse_z1_*]           # names or globs, or [default] (as heli table's md) (default: all)
    where: [status=ok]                           # as `heli table --where` (default: none)
    group_by: []                                 # as `heli table --group-by` (default: none)
    sort: [rmse_z1_1]                            # as `heli table --sort` (default: job order)
    desc: false                                  # as `heli table --desc`
    agg: [mean, std]                             # with group_by
    formats: [csv, md, latex]                    # any of csv, parquet, md, latex, json
    precision: 4                                 # decimals in md and latex
post: [print_table]                              # steps of heli_cli.studies.steps.STEPS, in order
```

Studies are found by name among those shipped with heli (the package
``heli_cli.experiments``) and in ``./experiments/NAME.yaml``. A name that both
define is refused: a cloned folder must not replace one of heli's studies
unseen, so neither runs until one is renamed. ``heli experiment NAME`` prints
the file it runs.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from heli_cli.tables.export import FORMATS
from heli_cli.errors import KeyedError
from heli_cli.tables.query import AGGREGATES

LOCAL_DIR = Path("experiments")
_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")
STUDY_KEYS = ("description", "estimate", "overrides", "tables", "post")
TABLE_KEYS = ("name", "columns", "where", "group_by", "agg", "formats", "precision", "sort", "desc")


class StudyError(KeyedError):
    """A bad study file or name; ``key`` names the field."""


@dataclass(frozen=True)
class TableSpec:
    name: str
    columns: tuple[str, ...] = ()
    where: tuple[str, ...] = ()
    group_by: tuple[str, ...] = ()
    agg: tuple[str, ...] = ("mean", "std")
    formats: tuple[str, ...] = ("csv", "md", "latex")
    precision: int = 4
    sort: tuple[str, ...] = ()
    desc: bool = False


@dataclass(frozen=True)
class Study:
    name: str
    path: Path
    description: str = ""
    overrides: tuple[str, ...] = ()
    tables: tuple[TableSpec, ...] = ()
    post: tuple[str, ...] = field(default=())
    estimate: str = ""  #: how long the study takes (``about 20 min on 2 cores``), as its file states it

    @property
    def runs(self) -> int:
        """How many jobs its sweep has (a search: its trials), counted from its overrides."""
        from heli_cli.overrides import quote_case, sweep_job_count

        return sweep_job_count(quote_case(list(self.overrides)))

    def help_text(self) -> str:
        """What ``heli experiment NAME --help`` says of it: what it does, its size and time, its sweep and tables."""
        lines = [f"{self.name}: {self.description}",
                 f"size: {self.runs} run(s); time: {self.estimate or 'not stated in its file'}",
                 f"file: {self.path}", "overrides:", *(f"  {o}" for o in self.overrides)]
        if self.tables:
            lines.append("tables: " + ", ".join(f"{t.name} ({', '.join(t.formats)})" for t in self.tables))
        if self.post:
            lines.append("then: " + ", ".join(self.post))
        return "\n".join(lines)


def _strings(value, key: str) -> tuple[str, ...]:
    if value is None:
        return ()
    if isinstance(value, str):
        return (value,)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        hint = ("; YAML splits a flow list [case=1,2] at its commas: write one override per line "
                "(- case=1,2) or quote it ('case=1,2')") if isinstance(value, list) else ""
        raise StudyError(key, f"must be a list of strings, got {value!r}{hint}")
    return tuple(value)


def _unknown(data: dict, allowed, key: str) -> None:
    for k in data:
        if k not in allowed:
            raise StudyError(f"{key}{k}", f"unknown key; allowed keys: {', '.join(allowed)}")


def _table(data, index: int) -> TableSpec:
    key = f"tables[{index}]"
    if not isinstance(data, dict):
        raise StudyError(key, f"must be a mapping with keys {', '.join(TABLE_KEYS)}")
    _unknown(data, TABLE_KEYS, f"{key}.")
    name = str(data.get("name") or "")
    if not _NAME.match(name):
        raise StudyError(f"{key}.name", f"needs a file-name-safe name (letters, digits, _ . -), got {name!r}")
    formats = _strings(data.get("formats", ["csv", "md", "latex"]), f"{key}.formats")
    for fmt in formats:
        if fmt not in FORMATS:
            raise StudyError(f"{key}.formats", f"unknown format {fmt!r}; allowed: {', '.join(FORMATS)}")
    agg = _strings(data.get("agg", ["mean", "std"]), f"{key}.agg")
    for a in agg:
        if a not in AGGREGATES:
            raise StudyError(f"{key}.agg", f"unknown aggregate {a!r}; allowed: {', '.join(AGGREGATES)}")
    precision = data.get("precision", 4)
    if not isinstance(precision, int) or isinstance(precision, bool) or not 0 <= precision <= 15:
        raise StudyError(f"{key}.precision", f"must be an integer in 0..15, got {precision!r}")
    desc = data.get("desc", False)
    if not isinstance(desc, bool):
        raise StudyError(f"{key}.desc", f"must be true or false, got {desc!r}")
    return TableSpec(name, _strings(data.get("columns"), f"{key}.columns"), _strings(data.get("where"), f"{key}.where"),
                     _strings(data.get("group_by"), f"{key}.group_by"), agg, formats, precision,
                     _strings(data.get("sort"), f"{key}.sort"), desc)


def parse(data, name: str, path: Path) -> Study:
    """Check a loaded study mapping; raise StudyError naming the first bad field."""
    from heli_cli.studies.steps import STEPS

    if not isinstance(data, dict):
        raise StudyError(name, f"{path} must hold a mapping with keys {', '.join(STUDY_KEYS)}")
    _unknown(data, STUDY_KEYS, "")
    overrides = _strings(data.get("overrides"), "overrides")
    if not overrides:
        raise StudyError("overrides", "needs at least one override to sweep, e.g. a line '- case=1,2,3'")
    from heli_cli.config.guard import GuardError, check_overrides_allowed

    try:  # no _target_, no deletions, no callbacks or logging, no folder of its own
        check_overrides_allowed(overrides, study=True)
    except GuardError as exc:
        raise StudyError(f"overrides: {exc.key}", str(exc).removeprefix(f"{exc.key}: ")) from None
    tables = data.get("tables") or []
    if not isinstance(tables, list):
        raise StudyError("tables", "must be a list of tables")
    specs = tuple(_table(t, i) for i, t in enumerate(tables))
    names = [t.name for t in specs]
    if len(set(names)) != len(names):
        raise StudyError("tables", f"table names must differ, got {names}")
    post = _strings(data.get("post"), "post")
    for step in post:
        if step not in STEPS:
            raise StudyError("post", f"unknown step {step!r}; allowed: {', '.join(STEPS)}")
    estimate = data.get("estimate")
    if estimate is not None and not isinstance(estimate, str):
        raise StudyError("estimate", f"must be one line of text (e.g. 'about 20 min on 2 cores'), got {estimate!r}")
    return Study(name, path, str(data.get("description") or ""), overrides, specs, post, estimate or "")


def _files() -> dict[str, list]:
    """Study name -> its files: heli's own first, then ``./experiments/`` (one file found both ways counts once)."""
    found: dict[str, list] = {}
    shipped = resources.files("heli_cli.experiments")
    for entry in sorted(shipped.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".yaml"):
            found[entry.name[:-5]] = [entry]
    if LOCAL_DIR.is_dir():
        for entry in sorted(LOCAL_DIR.glob("*.yaml")):
            files = found.setdefault(entry.stem, [])
            if not any(_same_file(entry, f) for f in files):
                files.append(entry)
    return found


def _same_file(local: Path, shipped) -> bool:
    """Whether ``local`` is the shipped file itself (heli run from its own source folder)."""
    try:
        return local.resolve() == Path(str(shipped)).resolve()
    except OSError:
        return False


def available() -> dict[str, Path | resources.abc.Traversable]:
    """Study name -> file, heli's own and those in ``./experiments/`` (a name both define: heli's; ``load`` refuses it)."""
    return {name: files[0] for name, files in _files().items()}


def load(name: str) -> Study:
    """The study called ``name`` (a name, not a path)."""
    import yaml

    if not _NAME.match(name):
        raise StudyError("NAME", f"a study name has letters, digits, _ . - only, got {name!r}")
    studies = _files()
    if name not in studies:
        raise StudyError("NAME", f"unknown study {name!r}; allowed: {', '.join(studies) or '(none)'}")
    if len(studies[name]) > 1:
        shipped, local = studies[name][0], studies[name][1].absolute()
        raise StudyError("NAME", f"{name!r} is both heli's study ({shipped}) and {local}: rename {local} to run it "
                         "(heli runs neither rather than guess)")
    (source,) = studies[name]
    try:
        data = yaml.safe_load(source.read_text())
    except yaml.YAMLError as exc:
        raise StudyError(name, f"{source} is not valid YAML: {str(exc).splitlines()[0]}") from None
    return parse(data, name, Path(str(source)))
