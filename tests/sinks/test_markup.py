"""Markdown and LaTeX writers escape every cell: the output is parsed back, not searched for strings.

The parsers here follow the formats' own rules, not heli's writer: a GitHub pipe
table splits a row at every ``|`` not escaped by a backslash (a backslash escapes
the next character, also another backslash); a LaTeX tabular row splits at
every ``&`` not escaped the same way, and ``%`` starts a comment unless escaped.
"""

import math
import re
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

from heli_cli.sinks.markup import md_bold, md_table
from heli_cli.studies.claims import Claim, check_claims, claims_markdown
from heli_cli.tables import export

HOSTILE = ["max |xi| 0.286", "ends in a backslash \\", "a\\|b", "two\nlines", "|", "", "& % $ # _ { } ~ ^ \\",
           "<br> and **bold**", "win\r\nline"]


def md_cells(line: str) -> list[str]:
    """One pipe-table row -> its raw cell texts (GFM: split at unescaped |, outer pipes dropped)."""
    line = line.strip()
    cells, cell, i, closed = [], "", 0, False
    while i < len(line):
        closed = line[i] == "|"
        if line[i] == "\\" and i + 1 < len(line):
            cell += line[i:i + 2]
            i += 2
            continue
        if closed:
            cells.append(cell)
            cell = ""
        else:
            cell += line[i]
        i += 1
    if not closed:
        cells.append(cell)
    if line.startswith("|"):
        cells = cells[1:]
    return [c.strip() for c in cells]


def md_unescape(cell: str) -> str:
    """A cell's text as a reader sees it: backslash escapes resolved, <br> a line break."""
    return re.sub(r"\\(.)|<br>", lambda m: m.group(1) if m.group(1) is not None else "\n", cell)


def md_tables(text: str) -> list[list[list[str]]]:
    """Every pipe table in ``text``: its rows (header first, rule dropped) as cell lists."""
    tables, current = [], None
    for line in text.splitlines():
        if line.startswith("|"):
            if current is None:
                current = []
                tables.append(current)
            current.append(md_cells(line))
        else:
            current = None
    for table in tables:
        assert len(table) >= 2 and all(re.fullmatch(r":?-+:?", c) for c in table[1]), table[:2]
        del table[1]
    return tables


def assert_rectangular(text: str, expected_tables: int | None = None) -> list:
    tables = md_tables(text)
    if expected_tables is not None:
        assert len(tables) == expected_tables
    for table in tables:
        width = len(table[0])
        assert [len(row) for row in table] == [width] * len(table), table
    return tables


def test_markdown_table_of_hostile_text_reads_back_cell_for_cell():
    frame = pd.DataFrame({"evidence | why": HOSTILE, "n": list(range(len(HOSTILE)))})
    (table,) = assert_rectangular(export.to_markdown(frame), 1)
    assert [md_unescape(c) for c in table[0]] == ["evidence | why", "n"]
    assert [md_unescape(r[0]) for r in table[1:]] == [h.replace("\r\n", "\n").strip() for h in HOSTILE]
    assert [r[1] for r in table[1:]] == [str(i) for i in range(len(HOSTILE))]


def test_md_table_escapes_cells_but_keeps_marked_bold():
    text = md_table(["a", "b"], [[md_bold("x | y"), "p|q"]])
    (table,) = assert_rectangular(text, 1)
    assert table[1] == ["**x \\| y**", "p\\|q"]


def test_claims_markdown_has_four_cells_per_row_with_bars_in_the_evidence():
    t = np.arange(0, 2.0001, 0.01)
    from tests.studies.test_claims import make

    run = make(t, np.zeros((t.size, 2)), np.zeros((t.size, 2)))
    claims = check_claims(run, run, run)
    assert any("|xi|" in c.evidence for c in claims)  # the text that broke the table
    claims.append(Claim("odd", "text with | and\na line break", False, "a | b | c", "why | not"))
    (table,) = assert_rectangular(claims_markdown(claims, header="# Claims"), 1)
    assert table[0] == ["claim", "verdict", "evidence", "why not"]
    assert len(table) == 1 + len(claims)
    assert [md_unescape(r[2]) for r in table[1:]] == [c.evidence for c in claims]
    assert md_unescape(table[-1][0]) == "text with | and\na line break"
    assert table[-1][1] == "**not reproduced**"


# --- LaTeX -------------------------------------------------------------------------------------------------------

_COMMANDS = {"textbackslash": "\\", "textasciitilde": "~", "textasciicircum": "^", "textbar": "|", "textless": "<",
             "textgreater": ">"}


def latex_split(row: str) -> list[str]:
    """A tabular row (without its trailing \\\\) -> cells, split at & not escaped by a backslash."""
    cells, cell, i = [], "", 0
    while i < len(row):
        if row[i] == "\\" and i + 1 < len(row):
            cell += row[i:i + 2]
            i += 2
            continue
        if row[i] == "&":
            cells.append(cell)
            cell = ""
        elif row[i] == "%":
            raise AssertionError(f"an unescaped % comments out the rest of the row: {row!r}")
        else:
            cell += row[i]
        i += 1
    return [c.strip() for c in [*cells, cell]]


def latex_unescape(cell: str) -> str:
    return re.sub(r"\\([a-z]+)\{\}|\\([&%$#_{}])", lambda m: _COMMANDS[m.group(1)] if m.group(1) else m.group(2), cell)


def latex_rows(tex: str) -> list[list[str]]:
    body = tex.split(r"\toprule", 1)[1].split(r"\bottomrule", 1)[0].replace(r"\midrule", "")
    rows = [r.strip() for r in body.split("\\\\\n") if r.strip()]
    return [latex_split(r) for r in rows]


def test_latex_rows_split_into_the_header_count_and_read_back():
    frame = pd.DataFrame({"evidence_& %": HOSTILE, "x": [0.5] * len(HOSTILE)})
    tex = export.to_latex(frame, precision=2, caption="50 % of runs & more_")
    rows = latex_rows(tex)
    assert [len(r) for r in rows] == [2] * (1 + len(HOSTILE))
    assert [latex_unescape(c) for c in rows[0]] == ["evidence_& %", "x"]
    expected = [" ".join(h.replace("\r\n", "\n").split("\n")).strip() for h in HOSTILE]  # line breaks become spaces
    assert [" ".join(latex_unescape(r[0]).split()) for r in rows[1:]] == [" ".join(e.split()) for e in expected]
    for cell in (c for r in rows for c in r):  # no special left unescaped (braces only from the text commands)
        bare = re.sub(r"\\(text[a-z]+\{\}|[&%$#_{}])", "", cell)
        assert not re.search(r"[&%$#_{}~^\\]", bare), cell
    caption = re.search(r"\\caption\{(.*)\}", tex).group(1)
    assert latex_unescape(caption) == "50 % of runs & more_"


@pytest.mark.skipif(shutil.which("pdflatex") is None, reason="pdflatex not installed (the tokenizer test above still runs)")
def test_latex_table_of_hostile_text_compiles(tmp_path):
    frame = pd.DataFrame({"evidence_& %": HOSTILE, "x": [0.5] * len(HOSTILE), "n": list(range(len(HOSTILE)))})
    doc = ("\\documentclass{article}\n\\usepackage[T1]{fontenc}\n\\usepackage{booktabs}\n\\begin{document}\n"
           + export.to_latex(frame, precision=2, caption="50 % & more") + "\\end{document}\n")
    (tmp_path / "t.tex").write_text(doc)
    done = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "-no-shell-escape", "t.tex"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout[-2000:]
    assert (tmp_path / "t.pdf").stat().st_size > 0
    if shutil.which("pdftotext"):
        text = subprocess.run(["pdftotext", "t.pdf", "-"], cwd=tmp_path, capture_output=True, text=True, timeout=60).stdout
        packed = re.sub(r"\s+", "", text)  # pdftotext drops some spaces between symbols
        assert all(re.sub(r"\s+", "", h) in packed for h in HOSTILE), text


def test_metrics_markdown_of_a_recording_stays_two_columns():
    from heli_cli.sinks.rerun_sink import metrics_markdown

    (table,) = assert_rectangular(metrics_markdown({"a|b": 1.0, "status": "x | y", "nan": math.nan}), 1)
    assert [md_unescape(r[0]) for r in table[1:]] == ["a|b", "status", "nan"]
