"""Write tests/data/composed_configs.json: every group option and case, composed and resolved.

Run once on the tree *before* a refactor of the config defaults (issue 12, item 5);
``tests/config/test_config_defaults.py`` then checks the refactored tree composes the same.
Usage: python tests/data/make_composed_snapshot.py
"""

from __future__ import annotations

import json
from pathlib import Path

from omegaconf import OmegaConf

from heli_cli.config.compose import compose_config

CONF = Path(__file__).resolve().parents[2] / "conf"
OUT = Path(__file__).with_name("composed_configs.json")


def option_overrides() -> list[list[str]]:
    """One override list per option of every group, plus each case with every other option."""
    singles = []
    for path in sorted(CONF.rglob("*.yaml")):
        rel = path.relative_to(CONF)
        if len(rel.parts) < 2 or rel.parts[0] == "hydra":
            continue
        group = "/".join(rel.parts[:-1])
        singles.append(f'{group}="{path.stem}"')
    cases = [o for o in singles if o.startswith("case=")]
    lists = [[o] for o in singles]
    lists += [[c, o] for c in cases for o in singles if not o.startswith(("case=", "controller="))]
    return lists


def snapshot() -> dict[str, str]:
    return {" ".join(ov): OmegaConf.to_yaml(compose_config(*ov), resolve=True) for ov in option_overrides()}


if __name__ == "__main__":
    data = snapshot()
    OUT.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    print(f"{len(data)} configs -> {OUT}")
