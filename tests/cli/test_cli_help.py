"""Completion, --version and -h: the command line explains itself (issue 16, item 3)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from pathlib import Path

import heli_cli

HELI = [sys.executable, "-m", "heli_cli"]
#: the installed entry point, as a shell calls it (its completion variable is named after it: _HELI_COMPLETE)
HELI_SCRIPT = str(Path(sys.executable).with_name("heli"))


def complete_like_bash(line: str) -> list[str]:
    """What bash's completion function gets: heli called with COMP_WORDS / COMP_CWORD set (typer's protocol).

    bash splits words at ``=`` (COMP_WORDBREAKS), so ``case=`` arrives as ``case`` ``=``.
    """
    words = line.replace("=", " = ").split() if " = " not in line else line.split()
    cword = len(words) if line.endswith((" ", "=")) else len(words) - 1
    env = {**os.environ, "_HELI_COMPLETE": "complete_bash", "COMP_WORDS": " ".join(words), "COMP_CWORD": str(cword)}
    out = subprocess.run([HELI_SCRIPT], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def test_tab_after_run_offers_the_groups_and_the_keys():
    offered = complete_like_bash("heli run ")
    assert {"case=", "controller.", "disturbance=", "sim."} <= set(offered)
    assert not any(o.startswith("hydra") for o in offered)  # Hydra's keys only when asked for


def test_tab_after_a_group_offers_its_options_and_no_schema_names():
    offered = complete_like_bash("heli run controller=")
    assert offered == ["full", "lqr", "no_blf", "no_sat_comp", "pd"]


def test_tab_on_a_key_prefix_offers_the_keys_after_earlier_overrides():
    offered = complete_like_bash("heli run case=2 -m sim.d")
    assert set(offered) == {"sim.dt=", "sim.divergence_threshold="}


def test_hydras_own_query_works_through_heli_run():
    env = {**os.environ, "COMP_LINE": "heli run disturbance="}
    out = subprocess.run([*HELI, "run", "-sc", "query=bash"], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert set(out.stdout.split()) == {f"disturbance={o}" for o in
                                       ("noise", "none", "paper", "paper_gusts", "paper_plus_pulse", "pulse")}


def test_version():
    out = subprocess.run([*HELI, "--version"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.startswith(f"heli {heli_cli.__version__} (")


@pytest.mark.parametrize("command", [[], ["run"], ["table"], ["runs"], ["plot"], ["view"], ["verify"], ["experiment"]])
def test_dash_h_is_dash_dash_help(command):
    """As the shell runs heli for the top level and ``run``; the other commands through the same ``main`` in this
    process (tests/in_process.py)."""
    if command in ([], ["run"]):
        short = subprocess.run([*HELI, *command, "-h"], capture_output=True, text=True, timeout=60)
        long = subprocess.run([*HELI, *command, "--help"], capture_output=True, text=True, timeout=60)
    else:
        from in_process import heli_main

        short, long = heli_main(*command, "-h"), heli_main(*command, "--help")
    assert short.returncode == long.returncode == 0 and short.stdout == long.stdout and "Usage" in short.stdout


def test_run_help_lists_groups_and_options_not_schema_names():
    out = subprocess.run([*HELI, "run", "--help"], capture_output=True, text=True, timeout=60,
                         env={**os.environ, "COLUMNS": "200"}).stdout
    assert "controller: full, lqr, no_blf, no_sat_comp, pd" in out and "disturbance: noise, none" in out
    assert "base_" not in out
    assert out.count("heli run ") >= 2  # two examples


def test_a_bad_override_beside_cfg_is_one_line(tmp_path):
    out = subprocess.run([*HELI, "run", "--cfg", "job", "controller=nope"], cwd=tmp_path, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "controller=nope: unknown option" in out.stderr
    assert not (tmp_path / "outputs").exists()
