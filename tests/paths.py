"""Where the tests find the repository: one definition for every folder of tests/ (pytest's ``pythonpath``)."""

from __future__ import annotations

from pathlib import Path

#: tests/, beside its helpers (in_process.py, file_limits.py) and data/.
TESTS = Path(__file__).resolve().parent
#: The repository: README.md, conf/, docs/, heli_cli/.
ROOT = TESTS.parent
