"""Markdown and LaTeX text that cannot break its own table: every cell escaped.

Markdown (GitHub pipe tables): a ``|`` inside a cell becomes ``\\|``, a
backslash ``\\\\`` (so a cell ending in a backslash cannot escape the next
delimiter), a ``<`` ``\\<`` (text, not an HTML tag), a line break ``<br>``.
LaTeX: the ten specials ``& % $ # _ { } ~ ^ \\`` and ``| < >`` (which the
default font encoding prints as other glyphs) become their text commands, a
line break a space. Every table or claims writer of heli
goes through these functions, so a cell such as ``max |xi| 0.286`` stays one cell.

Text that is already markup (``**reproduced**`` around escaped text) is marked
``Raw`` and passed through as it is.
"""

from __future__ import annotations

import re


class Raw(str):
    """Markup the writers pass through unescaped: build it only from escaped text (``md_bold``)."""


_LINE_BREAK = re.compile(r"\r\n|\r|\n")
_LATEX = str.maketrans({
    "\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
    "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
    "|": r"\textbar{}", "<": r"\textless{}", ">": r"\textgreater{}", "\n": " ", "\r": " ",
})


def md_escape(value) -> str:
    """``value`` as the text of one Markdown table cell (``Raw`` passes unchanged)."""
    if isinstance(value, Raw):
        return value
    text = str(value).replace("\\", "\\\\").replace("|", "\\|").replace("<", "\\<")
    return _LINE_BREAK.sub("<br>", text)


def md_bold(value) -> Raw:
    """``**value**``, the value escaped."""
    return Raw(f"**{md_escape(value)}**")


def md_row(cells) -> str:
    return "| " + " | ".join(md_escape(c) for c in cells) + " |"


def md_table(header, rows, align=None) -> str:
    """A pipe table: one line per row, every cell escaped; ``align`` per column ``left`` | ``right``.

    Returns the lines joined by newlines, without a trailing one.
    """
    header = list(header)
    align = list(align) if align is not None else ["left"] * len(header)
    rule = "|" + "|".join("---:" if a == "right" else "---" for a in align) + "|"
    return "\n".join([md_row(header), rule, *(md_row(r) for r in rows)])


def latex_escape(value) -> str:
    """``value`` as LaTeX text: specials as text commands, line breaks as spaces (``Raw`` passes unchanged)."""
    if isinstance(value, Raw):
        return value
    return str(value).translate(_LATEX)
