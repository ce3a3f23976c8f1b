"""The ``plant`` group: Table 1 parameters, checked into ``PlantParams``."""

from __future__ import annotations

import math
from dataclasses import fields, make_dataclass

from heli_cli.config.values import positive
from heli_cli.errors import ConfigError
from heli_cli.model.plant import NON_NEGATIVE, POSITIVE, PlantParams

#: Table 1 parameters; the values (and units) are ``heli_cli.model.plant.PlantParams``'s defaults.
PlantConfig = make_dataclass("PlantConfig", [(f.name, float, f.default) for f in fields(PlantParams)])
PlantConfig.__module__ = __name__  # importable by name: Hydra pickles the composed config


def build_plant(cfg, key: str = "plant") -> PlantParams:
    """Table 1 parameters; inertias and mass must be positive, the rest finite."""
    values = {name: float(cfg[name]) for name in PlantParams.names()}
    for name in POSITIVE:
        positive(values[name], f"{key}.{name}")
    for name in NON_NEGATIVE:
        positive(values[name], f"{key}.{name}", allow_zero=True)
    for name, v in values.items():
        if not math.isfinite(v):
            raise ConfigError(f"{key}.{name}", f"must be finite, got {v}")
    return PlantParams(**values)
