"""The Markdown tables committed under experiments/examples/ parse as a reader parses them: every row has the
header's cell count (a bar inside a cell, as in ``max |xi|``, is escaped as the writers escape it)."""

from __future__ import annotations

import pytest

from paths import ROOT
from tests.sinks.test_markup import md_tables

EXAMPLES = sorted((ROOT / "experiments" / "examples").rglob("*.md"))


def test_there_are_committed_examples():
    assert any(p.name == "claims.md" for p in EXAMPLES)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: str(p.relative_to(ROOT / "experiments" / "examples")))
def test_every_row_has_the_header_cell_count(path):
    for table in md_tables(path.read_text()):
        header = len(table[0])
        wrong = [(i, len(row)) for i, row in enumerate(table[1:], start=1) if len(row) != header]
        assert not wrong, f"{path.name}: rows (index, cells) {wrong} under a {header}-cell header"
