"""The private third-party API heli uses stands in one module per library, at most 5 uses in all, by the strict count.

The count (``private_uses``) takes every occurrence in ``heli_cli/`` and ``hydra_plugins/``, code, strings, docstrings
and comments alike, of a private name or module of Hydra, OmegaConf, rerun or numba: an import from a private module
or of a private name; an attribute ``obj._name``, ``self._name`` in a class built on a library's class included, that
heli does not define; a string that is such a name (``getattr(obj, "_name")``, a tuple of names); a mention
``Thing._name``, ``_Thing.name`` or a dotted ``hydra._internal...`` path in any text; a word ending in ``_internal``,
``_utils`` or ``_impl``; and the functions of private modules heli once imported (``KNOWN_PRIVATE``). A private
name is one the libraries' installed sources define with one leading underscore (``library_private_names``). As a
script (``PYTHONPATH=tests python tests/config/test_hydra_private.py``) this file prints each use, file:line.

What stands: ``heli_cli/config/hydra_private.py`` makes Hydra's app object through public API
(``initialize_config_module``, ``GlobalHydra``, a search-path plugin for ``--config-dir``); its methods (``run``,
``multirun``, ``compose_config``, ``config_loader``) are those of a class in Hydra's private package, named once in
that module's docstring, and pinned here. Rerun's two private names and its native module (``UNDOCUMENTED``) stand
in ``heli_cli/sinks/rerun_private.py`` (tests/sinks/test_rerun_private.py); numba's runtime, which its cached kernel
is loaded with, in ``heli_cli/sim/numba_private.py`` (tests/sim/test_numba_private.py).
"""

from __future__ import annotations

import ast
import functools
import inspect
import re
import site
import sys
from pathlib import Path

import pytest

from paths import ROOT

#: The libraries whose private API is counted (their top-level packages).
LIBRARIES = ("hydra", "omegaconf", "rerun", "rerun_bindings", "numba")
#: Modules the libraries do not document for users, though named without an underscore: rerun's native bindings and
#: numba's runtime (NRT), both documented only as internals.
UNDOCUMENTED = ("rerun.bindings", "rerun_bindings", "numba.core.runtime")
#: Functions of Hydra's and OmegaConf's private modules, public-looking, that heli imported before it had its own.
KNOWN_PRIVATE = ("get_args_parser", "create_main_hydra2", "create_automatic_config_search_path",
                 "get_omega_conf_dumper", "_run_hydra", "_flush_loggers", "BasicSweeper", "BasicLauncher")
#: Where the package uses private API, and how many times: one module per library.
ALLOWED = {"heli_cli/config/hydra_private.py": 1, "heli_cli/sinks/rerun_private.py": 3, "heli_cli/sim/numba_private.py": 1}
#: The most private uses the whole package may make.
MOST = 5

_DEFINED = re.compile(r"(?:\bdef|\bclass)\s+(_[A-Za-z]\w*)|\.(_[A-Za-z]\w*)\s*=(?!=)|^[ \t]*(_[A-Za-z]\w*)\s*[:=](?!=)",
                      re.M)
_MENTION = re.compile(r"([A-Za-z]\w*)\.(_[A-Za-z]\w*)")
_MODULE_PATH = re.compile(r"(?<![\w.])(?:%s)(?:\.\w+)+" % "|".join(LIBRARIES))
_MODULE_WORD = re.compile(r"\b\w*_(?:internal|utils|impl)\b")
_LEADING = re.compile(r"(?<![\w.])(_[A-Za-z]\w*)(?=[.(])")  # ``_Cache.disable``, ``_run_hydra()``


def _is_private(name: str) -> bool:
    """One leading underscore; not a dunder, nor a name Hydra documents for configs (``_target_``, ``_convert_``)."""
    return name.startswith("_") and not name.startswith("__") and not name.endswith("_")


@functools.lru_cache(maxsize=1)
def library_private_names() -> frozenset:
    """Every name the libraries' installed sources define with one leading underscore (functions, classes,
    attributes, module variables, private modules)."""
    names = set()
    for folder in map(Path, site.getsitepackages()):
        for library in LIBRARIES:
            for path in (folder / library).rglob("*.py*"):
                if path.suffix not in (".py", ".pyi") or "tests" in path.parts:
                    continue
                names.update(p for p in path.relative_to(folder).with_suffix("").parts if _is_private(p))
                for match in _DEFINED.finditer(path.read_text(encoding="utf-8", errors="replace")):
                    names.add(next(group for group in match.groups() if group))
    return frozenset(n for n in names if _is_private(n))


def _heli_names(nodes) -> set:
    """Every name heli defines: functions, classes, arguments, attributes and variables it assigns."""
    names = set()
    for node in nodes:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.arg):
            names.add(node.arg)
        elif isinstance(node, (ast.Attribute, ast.Name)) and isinstance(node.ctx, ast.Store):
            names.add(node.attr if isinstance(node, ast.Attribute) else node.id)
        elif isinstance(node, ast.alias) and node.asname:
            names.add(node.asname)
    return names


def _private_module(module: str | None) -> bool:
    parts = (module or "").split(".")
    undocumented = any(".".join(parts[:k]) in UNDOCUMENTED for k in range(1, len(parts) + 1))
    return parts[0] in LIBRARIES and (undocumented or any(_is_private(p) or _MODULE_WORD.fullmatch(p) for p in parts))


def _code_uses(nodes, heli: set, private: frozenset) -> dict:
    """Imports, attributes and name strings in the code: {(line, private name): what}."""
    found = {}
    by_name = {id(n.args[1]) for n in nodes if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)
               and n.func.id in ("getattr", "hasattr", "setattr", "delattr") and len(n.args) > 1}
    held = {id(element) for n in nodes if isinstance(n, (ast.Tuple, ast.List, ast.Set)) for element in n.elts}
    held |= {id(n.value) for n in nodes if isinstance(n, (ast.Assign, ast.AnnAssign))}
    for node in nodes:
        if isinstance(node, ast.ImportFrom):
            library = (node.module or "").split(".")[0] in LIBRARIES
            for alias in node.names:
                if (_private_module(node.module) or _private_module(f"{node.module}.{alias.name}")
                        or library and (_is_private(alias.name) or alias.name in KNOWN_PRIVATE)):
                    found[node.lineno, alias.name] = f"from {node.module} import {alias.name}"
        elif isinstance(node, ast.Import):
            found.update({(node.lineno, a.name): f"import {a.name}" for a in node.names if _private_module(a.name)})
        elif isinstance(node, ast.ClassDef) and any(ast.unparse(b).split(".")[-1] not in heli for b in node.bases):
            inside = list(ast.walk(node))
            own = _heli_names(inside)  # a library's subclass: a self._name it does not define is the library's
            found.update({(n.lineno, n.attr): f"self.{n.attr}" for n in inside
                          if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name)
                          and n.value.id in ("self", "cls") and n.attr in private and n.attr not in own})
        elif isinstance(node, ast.Attribute) and (node.attr in private or node.attr in KNOWN_PRIVATE):
            on_self = isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")
            if not on_self and node.attr not in heli:
                found[node.lineno, node.attr] = f".{node.attr}"
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in private and (
                id(node) in by_name or id(node) in held and node.value not in heli):  # getattr(x, "_name"), names
            found[node.lineno, node.value] = repr(node.value)
    return found


def _text_uses(source: str, import_lines: set, heli: set, private: frozenset) -> dict:
    """Mentions anywhere in the text but import lines (docstrings, comments, strings, code): overlapping matches
    (``hydra._internal.x``) are one mention. {(line, private name): what}."""
    spans = [(m.start(2), m.end(2), m.start()) for m in _MENTION.finditer(source)
             if m.group(2) in private and m.group(1) not in heli]
    spans += [(*m.span(), m.start()) for m in _MODULE_PATH.finditer(source) if _private_module(m.group(0))]
    spans += [(*m.span(), m.start()) for m in _MODULE_WORD.finditer(source)]
    spans += [(*m.span(), m.start()) for m in _LEADING.finditer(source) if m.group(1) in private
              and m.group(1) not in heli]
    merged: list[list[int]] = []
    for begin, finish, shown in sorted(spans, key=lambda span: span[2]):
        if merged and shown <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], finish)
        else:
            merged.append([shown, finish, begin])
    found = {}
    for shown, finish, begin in merged:
        line = source.count("\n", 0, shown) + 1
        if line not in import_lines:
            found[line, source[begin:finish].split(".")[-1] if source[begin] == "_" else source[shown:finish]] = \
                source[shown:finish]
    return found


def private_uses(files) -> dict[str, list[tuple[int, str]]]:
    """Each file's private uses of the libraries, by the count above: {path: [(line, what), ...]}."""
    sources = {f: f.read_text(encoding="utf-8") for f in files}
    nodes = {f: list(ast.walk(ast.parse(source))) for f, source in sources.items()}
    heli, private = _heli_names(n for each in nodes.values() for n in each), library_private_names()
    found = {}
    for f in files:
        import_lines = {line for n in nodes[f] if isinstance(n, (ast.Import, ast.ImportFrom))
                        for line in range(n.lineno, n.end_lineno + 1)}
        uses = {**_text_uses(sources[f], import_lines, heli, private), **_code_uses(nodes[f], heli, private)}
        if uses:
            name = str(f.relative_to(ROOT)) if f.is_relative_to(ROOT) else str(f)
            found[name] = sorted((line, what) for (line, _), what in uses.items())
    return found


def package_files() -> list[Path]:
    return [*sorted((ROOT / "heli_cli").rglob("*.py")), *sorted((ROOT / "hydra_plugins").rglob("*.py"))]


def test_the_package_uses_private_api_only_in_its_modules_for_it_and_at_most_five_times():
    found = private_uses(package_files())
    assert {path: len(uses) for path, uses in found.items()} == ALLOWED, found
    assert sum(map(len, found.values())) <= MOST


USES = '''"""A module of uses: ``FunctionCache._load_overload`` and ``hydra._internal.core_plugins`` in a docstring."""
from hydra._internal.utils import a, b
import omegaconf._utils
from numba.core.caching import FunctionCache
from omegaconf import _utils
from rerun import bindings
from numba.core.runtime import rtsys
x = rr.RecordingStream._from_native(n)  # a comment on config_loader_impl
c = getattr(d, "_cache", None)
NAMES = ("_load_overload", "_guard_against_spurious_io_errors")
TARGET = "hydra._internal.core_plugins.basic_sweeper.BasicSweeper"  # numba's _Cache.disable


class Loader(FunctionCache):
    def load_overload(self, sig, target_context):
        with self._guard_against_spurious_io_errors():
            return self._load_overload(sig, target_context)


class Own:
    def __init__(self):
        self._cache = {}

    def get(self):
        return self._cache, self._mine
'''
PUBLIC = '''"""Heli's own underscores: ``Own._plan``, ``_target_``, z1_k, ``{col}_n``; hydra.core.utils is public."""
from hydra import compose
from hydra.core.utils import JobReturn
from numba.core import config
y = obj.run
t = {"_target_": "hydra_plugins.heli_plugins.sweeper.HeliSweeper"}
code = sys._getframe(1)


class Own:
    _plan = None

    def run(self):
        return self._plan, self._mine
'''


def test_the_scan_sees_each_kind_of_private_use(tmp_path):
    (tmp_path / "uses.py").write_text(USES)
    (tmp_path / "public.py").write_text(PUBLIC)
    found = private_uses([tmp_path / "uses.py", tmp_path / "public.py"])
    assert list(found) == [str(tmp_path / "uses.py")], found
    assert [what for _, what in found[str(tmp_path / "uses.py")]] == [
        "FunctionCache._load_overload", "hydra._internal.core_plugins",  # the docstring
        "from hydra._internal.utils import a", "from hydra._internal.utils import b", "import omegaconf._utils",
        "from omegaconf import _utils", "from rerun import bindings", "from numba.core.runtime import rtsys",
        "._from_native", "config_loader_impl", "'_cache'",
        "'_guard_against_spurious_io_errors'", "'_load_overload'", "_Cache", "hydra._internal.core_plugins.basic_sweeper.BasicSweeper",
        "self._guard_against_spurious_io_errors", "self._load_overload"]


def test_the_pinned_hydra_is_installed():
    import hydra

    from heli_cli.config.hydra_private import PINNED_HYDRA

    assert hydra.__version__ == PINNED_HYDRA, "check every use in heli_cli/config/hydra_private.py, then move the pin"


def test_the_app_s_methods_have_the_signatures_heli_calls():
    from hydra._internal.hydra import Hydra

    for method, params in (("run", ["config_name", "task_function", "overrides"]),
                           ("multirun", ["config_name", "task_function", "overrides"]),
                           ("compose_config", ["config_name", "overrides", "run_mode", "with_log_configuration"])):
        assert list(inspect.signature(getattr(Hydra, method)).parameters)[1:len(params) + 1] == params, method


@pytest.mark.parametrize("with_config_dir", [False, True])
def test_the_app_is_hydra_main_s_with_its_search_path(tmp_path, with_config_dir):
    """``hydra_app`` makes what ``hydra.main`` makes: Hydra's app class, for the task ``heli``, on the search path of
    ``create_automatic_config_search_path`` with a ``--config-dir`` put before the ConfigStore (``_run_hydra``)."""
    from hydra._internal.hydra import Hydra
    from hydra._internal.utils import create_automatic_config_search_path
    from hydra.core.config_search_path import SearchPathQuery
    from hydra.core.global_hydra import GlobalHydra

    from heli_cli.config.hydra_private import hydra_app
    from heli_cli.launch.task import CONFIG_PATH

    config_dir = tmp_path if with_config_dir else None
    expected = create_automatic_config_search_path(None, None, CONFIG_PATH)
    if config_dir is not None:
        expected.prepend(provider="command-line", path=f"file://{config_dir}", anchor=SearchPathQuery(provider="schema"))
    GlobalHydra.instance().clear()
    try:
        app = hydra_app(CONFIG_PATH, None if config_dir is None else str(config_dir))
        assert type(app) is Hydra and GlobalHydra.instance().hydra is app
        entries = [(e.provider, e.path) for e in expected.get_path()]
        assert [(e.provider, e.path) for e in app.config_loader.get_search_path().get_path()] == entries
        assert [(s.provider, s.full_path()) for s in app.config_loader.get_sources()] == entries
        assert (config_dir is None) is (("command-line", f"file://{config_dir}") not in entries)
    finally:
        GlobalHydra.instance().clear()
    GlobalHydra.instance().clear()
    later = hydra_app(CONFIG_PATH)  # a --config-dir is the one app's only
    try:
        assert "command-line" not in [e.provider for e in later.config_loader.get_search_path().get_path()]
    finally:
        GlobalHydra.instance().clear()


def test_a_config_dir_that_is_no_folder_is_named(tmp_path):
    from heli_cli.config.hydra_private import hydra_app
    from heli_cli.launch.task import CONFIG_PATH

    with pytest.raises(ValueError, match="--config-dir: .* is not a folder"):
        hydra_app(CONFIG_PATH, str(tmp_path / "missing"))


def test_the_flags_heli_reads_are_hydras():
    """``overrides.split_args`` and ``hydra_order`` know which of Hydra's flags take a value and which only print:
    Hydra's parser wants a value after each value flag, and takes each other info flag alone."""
    from heli_cli.config.hydra_args import args_parser
    from heli_cli.overrides import INFO_FLAGS, VALUE_FLAGS

    def refuse(message):
        raise ValueError(message)

    parser = args_parser()
    parser.error = refuse
    for flag in sorted(VALUE_FLAGS):
        with pytest.raises(ValueError, match="expected one argument"):
            parser.parse_args([flag])
    for flag in sorted(INFO_FLAGS - VALUE_FLAGS - {"--help", "-h", "--version"}):  # those two print and exit
        assert parser.parse_args([flag]) is not None, flag
    assert parser.parse_args(["--info"]).info == "all" and parser.parse_args(["--info", "plugins"]).info == "plugins"


class _Told:
    """A callback that writes down each hook it is called with (``told``), and fails the hooks in ``fails``."""

    told: list = []

    def __init__(self, name: str, fails: tuple = ()):
        self.name, self.fails = name, fails

    def __getattr__(self, hook):
        if not hook.startswith("on_"):
            raise AttributeError(hook)

        def call(**kwargs):
            _Told.told.append((self.name, hook, sorted(kwargs)))
            if hook in self.fails:
                raise RuntimeError(f"{self.name} fails")
        return call


def test_the_run_callbacks_are_hydras_callbacks():
    """``launch.task.RunCallbacks`` instantiates ``hydra.callbacks`` and calls each hook as Hydra's ``Callbacks``
    does: the same callbacks in the same order (the end hooks in reverse), the same arguments, a failing callback
    the same warning."""
    import warnings

    from hydra._internal.callbacks import Callbacks
    from omegaconf import OmegaConf

    from heli_cli.launch.task import RunCallbacks

    cfg = OmegaConf.create({"hydra": {"callbacks": {
        name: {"_target_": f"{__name__}._Told", "name": name, "fails": ["on_job_start"] if name == "b" else []}
        for name in ("c", "a", "b")}}})
    calls = (("on_run_start", {"config": cfg, "config_name": "config"}),
             ("on_job_start", {"config": cfg, "task_function": print}),
             ("on_job_end", {"config": cfg, "job_return": None}),
             ("on_run_end", {"config": cfg, "config_name": "config", "job_return": None}))
    seen = []
    for kind in (Callbacks, RunCallbacks):
        _Told.told = []
        with warnings.catch_warnings(record=True) as warned:
            warnings.simplefilter("always")
            callbacks = kind(cfg)
            for hook, kwargs in calls:
                getattr(callbacks, hook)(**kwargs)
        seen.append((_Told.told, [str(w.message) for w in warned]))
    assert seen[1] == seen[0]
    assert [name for name, hook, _ in seen[1][0] if hook == "on_job_end"] == ["b", "a", "c"]
    assert seen[1][1] == ["Callback _Told.on_job_start raised RuntimeError: b fails"]
    assert RunCallbacks(OmegaConf.create({"hydra": {}})).callbacks == Callbacks(OmegaConf.create({"hydra": {}})).callbacks


def test_strings_are_quoted_as_omegaconf_quotes_them():
    """``yaml_text`` quotes a string as ``OmegaConf.to_yaml`` does (its own copy of omegaconf's rule, no private import):
    YAML 1.1 bools, ints and floats in any spelling Python reads, and nothing else."""
    import hypothesis.strategies as st
    from hypothesis import given, settings
    from omegaconf import OmegaConf

    from heli_cli.config.yaml_text import to_yaml

    tricky = ["y", "Yes", "OFF", "on", "true", "null", "~", "1", "-2", "0x1f", "1_000", "1e3", "1.5E-3", ".5", "inf",
              "-Infinity", "nan", "NaN", " 1 ", "1,5", "٣", "1.0.0", "", "a: b", "# c", "yes please", "0o7", "+1"]
    cfg = OmegaConf.create({"texts": tricky, "keyed": {t or "empty": t for t in tricky}})
    assert to_yaml(cfg) == OmegaConf.to_yaml(cfg)

    @settings(max_examples=30, deadline=None)
    @given(st.lists(st.text(alphabet=st.sampled_from("0123456789.eE+-_ xyYnNoOfFtTruals:#'\"\\٣"), max_size=8), max_size=6))
    def same(texts):
        node = OmegaConf.create({"texts": texts})
        assert to_yaml(node) == OmegaConf.to_yaml(node)

    same()


def test_hydra_s_private_class_names_stand_only_in_heli_s_module_for_hydra():
    """A ``_target_`` of Hydra's own plugins names a private module: that text stands in ``config/hydra_private.py``
    alone (docstrings and comments elsewhere say "Hydra's basic launcher" instead)."""
    files = [*sorted((ROOT / "heli_cli").rglob("*.py")), *sorted((ROOT / "hydra_plugins").rglob("*.py"))]
    named = sorted(str(f.relative_to(ROOT)) for f in files if "hydra._internal" in f.read_text(encoding="utf-8"))
    assert named == ["heli_cli/config/hydra_private.py"]


def test_the_guard_allows_hydra_s_basic_launcher_and_sweeper_by_the_names_hydra_s_presets_give():
    """The names come from Hydra's presets (``hydra/launcher=basic``, ``hydra/sweeper=basic``), not from heli's text:
    they are the classes Hydra's plugin scan finds, and a name beside them is refused."""
    from hydra.core.plugins import Plugins
    from hydra.plugins.launcher import Launcher
    from hydra.plugins.sweeper import Sweeper
    from omegaconf import OmegaConf

    from heli_cli.config.guard import GuardError, _check_launcher, _check_sweeper, _hydra_basic

    basic_launcher, basic_sweeper = _hydra_basic()
    for target, kind in ((basic_launcher, Launcher), (basic_sweeper, Sweeper)):
        found = {f"{c.__module__}.{c.__qualname__}" for c in Plugins.instance().discover(kind)}
        assert target in found and target.startswith("hydra.") and target.rsplit(".", 1)[1].startswith("Basic")
    _check_sweeper({"_target_": basic_sweeper})
    launcher = {"_target_": basic_launcher}
    _check_launcher(OmegaConf.create({"launcher": launcher}), launcher)
    with pytest.raises(GuardError, match="hydra.sweeper._target_"):
        _check_sweeper({"_target_": basic_sweeper + "X"})
    with pytest.raises(GuardError, match="hydra.launcher._target_"):
        bad = {"_target_": basic_launcher.replace("basic_launcher", "basic")}
        _check_launcher(OmegaConf.create({"launcher": bad}), bad)


if __name__ == "__main__":
    uses = private_uses(package_files())
    for path, lines in uses.items():
        for line, what in lines:
            print(f"{path}:{line}: {what}")
    print(f"{sum(map(len, uses.values()))} private uses")
