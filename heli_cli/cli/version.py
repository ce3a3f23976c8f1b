"""``heli --version`` and ``heli version``: heli's version and the commit of its source, and (``heli version``) the
versions of the libraries a run's results depend on.

The commit is read as a run's provenance reads it (``launch/job.py``): git in heli's
source folder with heli's own environment (``environment.git_env``), bounded by a
timeout; this module does not import the run's machinery, so the answer stays fast.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import typer

#: git as heli calls it: no optional locks, no fsmonitor hook (``launch/job.py: GIT``).
GIT = ("git", "--no-optional-locks", "-c", "core.fsmonitor=false")
#: The distributions whose versions ``heli version`` lists.
LIBRARIES = ("numpy", "scipy", "numba", "pandas", "hydra-core", "omegaconf", "rerun-sdk", "typer")


def _git(*args: str) -> str | None:
    """``git ARGS`` in heli's source folder (at most 5 s), or None."""
    import heli_cli
    from heli_cli.environment import git_env

    try:
        out = subprocess.run([*GIT, *args], cwd=Path(heli_cli.__file__).parent, env=git_env(), stdin=subprocess.DEVNULL,
                             capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def version_line() -> str:
    """``heli 0.1.0 (commit 1b5f79c, uncommitted changes)``; ``(no git checkout)`` for an installed wheel."""
    import heli_cli

    commit = _git("rev-parse", "--short=12", "HEAD")
    if not commit:
        return f"heli {heli_cli.__version__} (no git checkout)"
    dirty = _git("status", "--porcelain", "--untracked-files=no")
    return f"heli {heli_cli.__version__} (commit {commit}{', uncommitted changes' if dirty else ''})"


def library_versions() -> list[str]:
    """``python 3.11.9``, ``numpy 2.2.1``, ...: the interpreter and ``LIBRARIES`` (``not installed`` where absent)."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    lines = [f"python {platform.python_version()}"]
    for name in LIBRARIES:
        try:
            lines.append(f"{name} {version(name)}")
        except PackageNotFoundError:
            lines.append(f"{name} not installed")
    return lines


def version() -> None:
    """heli's version and commit, then the versions of Python and the libraries a run depends on."""
    typer.echo(version_line())
    for line in library_versions():
        typer.echo(f"  {line}")
