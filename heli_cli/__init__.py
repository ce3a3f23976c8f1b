"""heli: constrained adaptive control experiments on a 2-DOF helicopter.

Variable names in the physics modules follow the source paper (x1, x2, z1, z2,
xi, kbar, ...); see ``docs/paper-reading.md`` for how its typos are read.

From Python: ``compose_config``, ``simulate``, ``load_run``, ``runs`` (``heli_cli/api.py``),
imported on first use so that ``import heli_cli`` (and ``heli --help``) stays light.
"""

__version__ = "0.1.0"

#: The names of ``heli_cli/api.py`` this package hands out, imported on first use.
LAZY = ("compose_config", "simulate", "load_run", "runs", "Run")
__all__ = [*LAZY, "__version__"]


def __dir__() -> list[str]:
    """The module's names with the lazy ones, which exist before their first use (tab completion, ``dir``)."""
    return sorted({*globals(), *LAZY})


def __getattr__(name: str):
    if name in LAZY:
        from heli_cli import api

        return getattr(api, name)
    raise AttributeError(f"module 'heli_cli' has no attribute {name!r}")
