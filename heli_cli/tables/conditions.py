"""The ``--where`` grammar, read from plain strings (never eval'd): ``KEY=VALUE``, ``KEY!=VALUE``, ``KEY<VALUE``,
``KEY<=VALUE``, ``KEY>VALUE``, ``KEY>=VALUE``. Applied to a table by ``tables.query``, to the run index by
``tables.index``; this module needs no pandas, so a query of the index does not import it."""

from __future__ import annotations

import re
from dataclasses import dataclass

from heli_cli.errors import KeyedError
from heli_cli.overrides import unquote

OPERATORS = ("!=", "<=", ">=", "=", "<", ">")
_CONDITION = re.compile(r"^\s*([^!<>=\s]+)\s*(!=|<=|>=|==|=|<|>)\s*(.*?)\s*$")


class QueryError(KeyedError):
    """A bad --where / --columns / --group-by / --agg; ``key`` names the option."""


@dataclass(frozen=True)
class Condition:
    column: str
    op: str
    value: str

    def __str__(self) -> str:
        return f"{self.column}{self.op}{self.value}"


def parse_condition(text: str) -> Condition:
    m = _CONDITION.match(text)
    if not m:
        raise QueryError("--where", f"cannot read {text!r}; write KEY=VALUE, KEY!=VALUE, KEY<VALUE, KEY<=VALUE, KEY>VALUE or KEY>=VALUE")
    column, op, value = m.groups()
    op = "=" if op == "==" else op
    return Condition(column, op, unquote(value))


def split_list(text: str | list[str] | None) -> list[str]:
    """``"a, b,c"`` -> ``["a", "b", "c"]``; a repeated option's texts (a list) -> all their items, in order."""
    texts = [text] if isinstance(text, str) else text or []
    return [p.strip() for t in texts for p in t.split(",") if p.strip()]
