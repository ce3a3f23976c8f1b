"""The private third-party API heli uses stands in one module per library, and fails loudly when the pin moves.

No module of the package imports a private module of Hydra or OmegaConf or reaches a private name of theirs:
``heli_cli/config/hydra_private.py`` makes Hydra's app object through public API (``initialize_config_module``,
``GlobalHydra``, a search-path plugin for ``--config-dir``), and calls its methods (``run``, ``multirun``,
``compose_config``, ``config_loader``), those of a class in ``hydra._internal``. Rerun's private names stand in
``heli_cli/sinks/rerun_private.py`` (tests/sinks/test_rerun_private.py), numba's in ``heli_cli/sim/numba_private.py``
(tests/sim/test_numba_private.py). These tests scan the package for every private name of the three, pin the Hydra
release, the app's methods and its search path, so an upgrade or a new private use shows here first.
"""

from __future__ import annotations

import ast
import inspect

import pytest

from paths import ROOT

#: Modules of a library's private API, and private names reached through a public module (Hydra's and OmegaConf's,
#: rerun's ``RecordingStream._from_native`` and ``Blueprint._log_to_stream``, numba's ``Dispatcher._cache``,
#: ``FunctionCache._load_overload`` and ``FunctionCache._guard_against_spurious_io_errors``).
PRIVATE_MODULES = ("hydra._internal", "omegaconf._utils", "omegaconf._impl")
PRIVATE_NAMES = ("_apply_overrides_to_config", "_parse_overrides_and_create_caching_repo", "_run_hydra", "_flush_loggers",
                 "get_omega_conf_dumper", "_query", "create_main_hydra2", "create_automatic_config_search_path",
                 "get_args_parser", "BasicSweeper", "_from_native", "_log_to_stream", "_cache", "_load_overload",
                 "_guard_against_spurious_io_errors")
#: Where the package uses a private name, and how many: one module per library.
ALLOWED = {"heli_cli/sinks/rerun_private.py": 2}
#: The most private uses the whole package may make.
MOST = 5


def _private_uses(path) -> int:
    uses = 0
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith(PRIVATE_MODULES):
            uses += len(node.names)
        elif isinstance(node, ast.ImportFrom):
            uses += sum(alias.name in PRIVATE_NAMES for alias in node.names)
        elif isinstance(node, ast.Import):
            uses += sum(alias.name.startswith(PRIVATE_MODULES) for alias in node.names)
        elif isinstance(node, ast.Attribute) and node.attr in PRIVATE_NAMES:
            uses += 1
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("getattr", "hasattr")
              and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant) and node.args[1].value in PRIVATE_NAMES):
            uses += 1
    return uses


def test_the_package_uses_private_api_only_in_its_modules_for_it_and_at_most_five_times():
    files = [*sorted((ROOT / "heli_cli").rglob("*.py")), *sorted((ROOT / "hydra_plugins").rglob("*.py"))]
    found = {str(f.relative_to(ROOT)): n for f in files if (n := _private_uses(f))}
    assert found == ALLOWED
    assert sum(found.values()) <= MOST


def test_the_scan_sees_each_kind_of_private_use(tmp_path):
    written = tmp_path / "uses.py"
    written.write_text("from hydra._internal.utils import a, b\nimport omegaconf._utils\n"
                       "from hydra._internal.hydra import Hydra\nx = rr.RecordingStream._from_native(n)\n"
                       "c = getattr(d, '_cache', None)\nfrom hydra import compose\ny = obj.run\n")
    assert _private_uses(written) == 6  # a, b, omegaconf._utils, Hydra, _from_native, _cache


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
