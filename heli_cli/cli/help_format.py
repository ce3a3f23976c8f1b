"""heli's help pages: a flag (``--desc``, ``--help``) shows no ``<bool>`` type, and ``[default: ...]`` in a help text
stays.

typer writes each option's type beside it (``<str>``, ``<int>``), flags too; a
parameter with a metavar shows that instead, so each flag gets an empty one. typer
reads help texts as Rich markup, where ``[default: md]`` is a tag and vanishes
("csv or md ."): a help text's brackets are escaped. Both on the group's own
options and on every command the group hands out.
"""

from __future__ import annotations

from rich.markup import escape
from typer.core import TyperGroup


def _tidy(params) -> None:
    for param in params:
        if getattr(param, "is_flag", False) and param.metavar is None:
            param.metavar = ""
        text = getattr(param, "help", None)
        if text and "[" in text and "\\[" not in text:  # not escaped yet (a command's params come back each call)
            param.help = escape(text)


class HeliGroup(TyperGroup):
    """A typer group whose help pages and its commands' show flags without a type (``typer.Typer(cls=...)``)."""

    def get_params(self, ctx):
        params = super().get_params(ctx)
        _tidy(params)
        return params

    def get_command(self, ctx, cmd_name: str):
        command = super().get_command(ctx, cmd_name)
        if command is not None:
            _tidy(command.get_params(ctx))  # also the help option, made once per command
        return command
