"""The command line of ``hydra.main`` as an ``argparse.ArgumentParser``: heli's copy of Hydra's flags.

``heli run`` reads its arguments as ``hydra.main`` would (``overrides.parse_hydra_args``) before it
calls Hydra, and Hydra keeps its own parser in a private module. This one has the same actions, flag
for flag (option strings, value count, choices, defaults): ``tests/config/test_hydra_args.py`` compares
the two, so a Hydra upgrade that adds or changes a flag fails there. Hydra's ``--help`` and
``--hydra-help`` texts are Hydra's own: ``hydra.main`` prints them.
"""

from __future__ import annotations

import argparse

from heli_cli.overrides import INFO_TOPICS

#: What ``--cfg`` may print.
CFG_CHOICES = ("job", "hydra", "all")


def args_parser() -> argparse.ArgumentParser:
    """A new parser of ``hydra.main``'s flags and the overrides (``overrides``: the positional list)."""
    import hydra

    parser = argparse.ArgumentParser(add_help=False, description="Hydra")
    parser.add_argument("--help", "-h", action="store_true", help="Application's help")
    parser.add_argument("--hydra-help", action="store_true", help="Hydra's help")
    parser.add_argument("--version", action="version", help="Show Hydra's version and exit",
                        version=f"Hydra {hydra.__version__}")
    parser.add_argument("overrides", nargs="*",
                        help="Any key=value arguments to override config values (use dots for.nested=overrides)")
    parser.add_argument("--cfg", "-c", choices=list(CFG_CHOICES), help="Show config instead of running [job|hydra|all]")
    parser.add_argument("--resolve", action="store_true",
                        help="Used in conjunction with --cfg, resolve config interpolations before printing.")
    parser.add_argument("--package", "-p", help="Config package to show")
    parser.add_argument("--run", "-r", action="store_true", help="Run a job")
    parser.add_argument("--multirun", "-m", action="store_true",
                        help="Run multiple jobs with the configured launcher and sweeper")
    parser.add_argument("--shell-completion", "-sc", action="store_true", help="Install or Uninstall shell completion")
    parser.add_argument("--config-path", "-cp", help="Overrides the config_path specified in hydra.main()")
    parser.add_argument("--config-name", "-cn", help="Overrides the config_name specified in hydra.main()")
    parser.add_argument("--config-dir", "-cd", help="Adds an additional config dir to the config search path")
    parser.add_argument("--experimental-rerun", help="Rerun a job from a previous config pickle")
    parser.add_argument("--info", "-i", const="all", nargs="?", action="store", choices=list(INFO_TOPICS),
                        help=f"Print Hydra information [{'|'.join(INFO_TOPICS)}]")
    return parser
