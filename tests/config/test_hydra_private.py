"""The private third-party API heli uses stands in one module per library, and fails loudly when the pin moves.

``heli_cli/config/hydra_private.py`` holds what Hydra's public API lacks (its app
object, its callbacks); everything else reaches Hydra and OmegaConf through their
public modules. These tests pin the Hydra release, the symbols and their signatures
those uses rely on, and scan the package's imports, so an upgrade or a new private
use shows here first.
"""

from __future__ import annotations

import ast
import inspect

import pytest

from paths import ROOT

#: Modules of a library's private API, and private names reached through a public module.
PRIVATE_MODULES = ("hydra._internal", "omegaconf._utils", "omegaconf._impl")
PRIVATE_NAMES = ("_apply_overrides_to_config", "_parse_overrides_and_create_caching_repo", "_run_hydra", "_flush_loggers",
                 "get_omega_conf_dumper", "_query")
#: Where the package may still reach Hydra privately: heli's own module for it, and what other work of issue 25
#: replaces (the basic sweeper's job split and Hydra's argument parser, the heli sweeper's base class, the
#: completion plugin's ``_query``).
ALLOWED = {"heli_cli/config/hydra_private.py": 3, "heli_cli/overrides.py": 2, "hydra_plugins/heli_plugins/sweeper.py": 1,
           "heli_cli/config/options.py": 1}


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
    return uses


def test_the_package_reaches_hydra_and_omegaconf_privately_only_where_allowed():
    files = [*sorted((ROOT / "heli_cli").rglob("*.py")), *sorted((ROOT / "hydra_plugins").rglob("*.py"))]
    found = {str(f.relative_to(ROOT)): n for f in files if (n := _private_uses(f))}
    assert all(found[name] <= ALLOWED.get(name, 0) for name in found), found
    assert found.get("heli_cli/config/hydra_private.py") == ALLOWED["heli_cli/config/hydra_private.py"]


def test_the_pinned_hydra_is_installed():
    import hydra

    from heli_cli.config.hydra_private import PINNED_HYDRA

    assert hydra.__version__ == PINNED_HYDRA, "check every use in heli_cli/config/hydra_private.py, then move the pin"


def test_the_private_symbols_have_the_signatures_heli_calls():
    from hydra._internal.callbacks import Callbacks
    from hydra._internal.hydra import Hydra
    from hydra._internal.utils import create_automatic_config_search_path

    assert list(inspect.signature(create_automatic_config_search_path).parameters) == [
        "calling_file", "calling_module", "config_path"]
    assert list(inspect.signature(Hydra.create_main_hydra2).parameters) == ["task_name", "config_search_path"]
    for method, params in (("run", ["config_name", "task_function", "overrides"]),
                           ("multirun", ["config_name", "task_function", "overrides"]),
                           ("compose_config", ["config_name", "overrides", "run_mode", "with_log_configuration"])):
        assert list(inspect.signature(getattr(Hydra, method)).parameters)[1:len(params) + 1] == params, method
    assert list(inspect.signature(Callbacks).parameters) == ["config"]
    for hook in ("on_run_start", "on_run_end", "on_multirun_start", "on_multirun_end", "on_job_start", "on_job_end"):
        assert callable(getattr(Callbacks, hook)), hook


def test_the_app_searches_a_config_dir_before_the_config_store(tmp_path):
    from hydra.core.global_hydra import GlobalHydra

    from heli_cli.config.hydra_private import hydra_app
    from heli_cli.launch.task import CONFIG_PATH

    GlobalHydra.instance().clear()
    try:
        app = hydra_app(CONFIG_PATH, str(tmp_path))
        assert GlobalHydra.instance().hydra is app
        sources = [(s.provider, s.path) for s in app.config_loader.get_search_path().get_path()]
    finally:
        GlobalHydra.instance().clear()
    assert sources[0] == ("hydra", "pkg://hydra.conf") and ("main", CONFIG_PATH) in sources
    assert sources[-2:] == [("command-line", f"file://{tmp_path}"), ("schema", "structured://")]
    with pytest.raises(ValueError, match="--config-dir: .* is not a folder"):
        hydra_app(CONFIG_PATH, str(tmp_path / "missing"))
    assert not GlobalHydra.instance().is_initialized()


def test_the_callbacks_are_those_of_the_config():
    from omegaconf import OmegaConf

    from heli_cli.config.hydra_private import run_callbacks

    cfg = OmegaConf.create({"hydra": {"callbacks": {"a": {"_target_": "hydra.experimental.callback.Callback"}}}})
    callbacks = run_callbacks(cfg)
    callbacks.on_run_start(config=cfg, config_name="config")  # the base class does nothing, and says nothing
    assert [type(c).__name__ for c in callbacks.callbacks] == ["Callback"]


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
