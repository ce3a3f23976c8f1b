"""Test helper: ``heli ARGS`` as the ``heli`` script runs it (``heli_cli.cli.app.main``), in this process.

For tests of what heli prints and its exit code where the process itself is not the point: a
subprocess costs ~1.3 s of imports. Each behaviour about the process keeps a real subprocess test
(``tests/cli/test_cli.py``, ``tests/cli/test_cli_help.py``, ``tests/test_startup.py``).
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
from dataclasses import dataclass


@dataclass
class Done:
    returncode: int
    stdout: str
    stderr: str


def heli_main(*args: str, cwd=None) -> Done:
    """Run ``main()`` with ``sys.argv = ["heli", *args]`` (in ``cwd``); what a subprocess.run would report.

    An exception other than ``SystemExit`` propagates: in a subprocess it would be a traceback.
    """
    from heli_cli.cli.app import main

    out, err = io.StringIO(), io.StringIO()
    argv = sys.argv
    code = 0
    with contextlib.chdir(cwd or os.getcwd()), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        sys.argv = ["heli", *args]
        try:
            main()
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        finally:
            sys.argv = argv
    return Done(code, out.getvalue(), err.getvalue())
