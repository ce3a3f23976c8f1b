"""``heli -sc install=bash``: the line Hydra's help advertises (``heli run --hydra-help``), with heli's own script.

heli's completion is typer's (``heli --show-completion``); Hydra's ``-sc`` flag
names the same shells, so ``eval "$(heli -sc install=bash)"`` installs it and
``uninstall=bash`` removes it again.
"""

from __future__ import annotations

from typing import Optional

import typer

from heli_cli.cli.common import fail

#: The shells of Hydra's ``-sc`` flag, and how each removes a completion for heli.
UNINSTALL = {"bash": "complete -r heli", "zsh": "complete -r heli", "fish": "complete -c heli -e"}


def shell_completion(ctx: typer.Context, param, value: Optional[str]) -> None:
    """Print heli's completion script for ``install=SHELL``, or the line that removes it for ``uninstall=SHELL``."""
    if value is None or ctx.resilient_parsing:
        return
    action, _, shell = value.partition("=")
    if action not in ("install", "uninstall") or shell not in UNINSTALL:
        fail(f"-sc: give install=SHELL or uninstall=SHELL, SHELL one of {', '.join(UNINSTALL)} (got {value!r})")
    if action == "uninstall":
        typer.echo(UNINSTALL[shell])
        raise typer.Exit()
    from typer.completion import show_callback

    # typer's script (heli --show-completion SHELL), for the command heli whatever this process was started as; exits
    show_callback(typer.Context(ctx.command, info_name="heli"), param, shell)


def answer_run_completion(environ) -> bool:
    """Answer bash's completion of ``heli run OVERRIDES`` (typer's script: ``_HELI_COMPLETE=complete_bash``) and
    return True, before typer parses anything (its parameter adapters cost more than the answer); False for any
    other completion, which typer answers."""
    import shlex

    if environ.get("_HELI_COMPLETE") != "complete_bash" or not environ.get("COMP_CWORD", "").isdigit():
        return False
    try:
        words = shlex.split(environ.get("COMP_WORDS", ""))
    except ValueError:  # an open quote: typer's own reading
        return False
    index = int(environ["COMP_CWORD"])
    args, incomplete = words[1:index], (words[index] if index < len(words) else "")
    if args[:1] != ["run"] or any(a.startswith("--") and a != "--multirun" for a in args) or incomplete.startswith("-"):
        return False
    from heli_cli.config.completion import complete_words

    typer.echo("\n".join(complete_words(args[1:], incomplete)))
    return True
