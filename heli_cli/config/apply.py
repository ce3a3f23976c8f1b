"""A job's value overrides applied to a composed config, and its folder name, as Hydra makes them, through public API.

Hydra composes a config in two steps: the defaults list (config-group choices),
then the value overrides applied to the merged config in order. The second step
is ``OmegaConf.update`` per override (``key=value`` merges into the key in struct
mode; ``+key=value`` adds a key that is absent; ``++key=value`` adds or
overrides; ``~key[=value]`` deletes), with Hydra's error messages: this module
does it on overrides parsed once by Hydra's ``OverridesParser``, so the check,
the sweep's job configs and their plain reading (``config.compose``,
``config.sweep_compose``, ``config.plain``) share one application and Hydra's
wording of its errors (``tests/config/test_apply.py`` compares both with
``hydra.compose``).
"""

from __future__ import annotations

import re
import sys
from textwrap import dedent


def apply_overrides(cfg, overrides) -> None:
    """Apply parsed value overrides (``hydra.core.override_parser.types.Override``) to ``cfg`` in place, in order.

    Raises ``hydra.errors.ConfigCompositionException`` with Hydra's message for one it refuses
    (an unknown key without ``+``, a ``+`` on a key that is set, a ``~`` of a key that is absent or has
    another value, a ``@package`` on a key that is no config group), its cause the OmegaConf error.
    """
    from hydra.errors import ConfigCompositionException
    from omegaconf import OmegaConf
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException

    for override in overrides:
        if override.package is not None:
            raise ConfigCompositionException(f"Override {override.input_line} looks like a config group override, "
                                             f"but config group '{override.key_or_group}' does not exist.")
        key = override.key_or_group
        value = override.value()
        try:
            if override.is_delete():
                _delete(cfg, override, value)
            elif override.is_add():
                if OmegaConf.select(cfg, key, throw_on_missing=False) is None or isinstance(value, (dict, list)):
                    OmegaConf.update(cfg, key, value, merge=True, force_add=True)
                else:
                    raise ConfigCompositionException(dedent(f"""\
                        Could not append to config. An item is already at '{key}'.
                        Either remove + prefix: '{override.input_line[1:]}'
                        Or add a second + to add or override '{key}': '+{override.input_line}'
                        """))
            elif override.is_force_add():
                OmegaConf.update(cfg, key, value, merge=True, force_add=True)
            else:
                try:
                    OmegaConf.update(cfg, key, value, merge=True)
                except (ConfigAttributeError, ConfigKeyError) as ex:
                    raise ConfigCompositionException(f"Could not override '{key}'.\n"
                                                     f"To append to your config use +{override.input_line}") from ex
        except OmegaConfBaseException as ex:
            raise ConfigCompositionException(f"Error merging override {override.input_line}").with_traceback(
                sys.exc_info()[2]) from ex


def _delete(cfg, override, value) -> None:
    from hydra.errors import ConfigCompositionException
    from omegaconf import OmegaConf, open_dict

    key = override.key_or_group
    config_val = OmegaConf.select(cfg, key, throw_on_missing=False)
    if config_val is None:
        raise ConfigCompositionException(f"Could not delete from config. '{key}' does not exist.")
    if value is not None and value != config_val:
        raise ConfigCompositionException(f"Could not delete from config. The value of '{key}' is {config_val} "
                                         f"and not {value}.")
    parent, _, name = key.rpartition(".")
    with open_dict(cfg):
        del (OmegaConf.select(cfg, parent) if parent else cfg)[name]


def override_dirname(overrides, kv_sep: str, item_sep: str, exclude_keys) -> str:
    """``hydra.job.override_dirname`` of parsed overrides: their lines, but those of an excluded key, sorted,
    joined by ``item_sep``, each ``=`` written ``kv_sep`` (as Hydra's ``load_configuration`` sets it)."""
    lines = sorted(o.input_line for o in overrides if o.key_or_group not in exclude_keys)
    return re.sub("[=]", kv_sep, item_sep.join(lines))
