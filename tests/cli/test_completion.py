"""Completion of ``heli run`` (issue 28): bash's ``case=<TAB>`` lists the options, fast; Hydra's advertised line works."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from heli_cli.config.completion import complete_words
from in_process import heli_main


def _bash_completion(line: str, index: int) -> subprocess.CompletedProcess:
    """What typer's bash script asks ``heli`` for the word ``index`` of ``line`` (bash splits at ``=``)."""
    env = {**os.environ, "_HELI_COMPLETE": "complete_bash", "COMP_WORDS": line, "COMP_CWORD": str(index)}
    script = "import sys; sys.argv[0] = 'heli'; from heli_cli.cli.app import main; main()"
    return subprocess.run([sys.executable, "-X", "importtime", "-c", script], env=env, capture_output=True,
                          text=True, timeout=60)


def test_bash_lists_a_groups_options_after_the_equals_sign_without_hydra():
    done = _bash_completion("heli run case =", 3)
    assert done.returncode == 0
    assert done.stdout.split() == ["1", "2", "3"]
    imported = {line.rpartition("|")[2].strip() for line in done.stderr.splitlines()}
    assert not {"hydra", "omegaconf", "numpy"} & imported  # nothing composed, nothing heavy per keystroke


@pytest.mark.parametrize(("words", "incomplete", "expected"), [
    (["case"], "=", ["1", "2", "3"]),
    (["case", "="], "", ["1", "2", "3"]),
    (["case", "=", "1"], "controller=n", ["controller=no_blf", "controller=no_sat_comp"]),
    (["-m"], "controller.rbf.", ["controller.rbf.box.", "controller.rbf.nodes=", "controller.rbf.seed=",
                                 "controller.rbf.width="]),
    ([], "sim.d", ["sim.divergence_threshold=", "sim.dt="]),
    ([], "controller.nominal.M", ["controller.nominal.M_o="]),
    ([], "hydra/l", ["hydra/launcher="]),
    (["hydra/launcher", "="], "lo", ["local_parallel"]),
    ([], "hydra.sweep.d", ["hydra.sweep.dir="]),
    ([], "h", []),  # Hydra's own only for a word that starts with hydra
])
def test_groups_options_and_keys_are_offered(words, incomplete, expected):
    assert complete_words(words, incomplete) == expected


def test_every_group_and_top_level_key_is_offered():
    from heli_cli.config.compose import compose_config
    from heli_cli.config.options import group_options

    offered = complete_words([], "")
    assert {f"{g}=" for g in group_options()} <= set(offered)
    for key, value in compose_config('case="1"').items():
        assert (f"{key}." if hasattr(value, "keys") else f"{key}=") in offered


def test_the_line_hydras_help_advertises_prints_helis_script():
    done = heli_main("-sc", "install=bash")
    assert done.returncode == 0
    assert "_HELI_COMPLETE=complete_bash" in done.stdout and "complete " in done.stdout
    assert heli_main("-sc", "uninstall=bash").stdout.strip() == "complete -r heli"
    bad = heli_main("-sc", "install=tcsh")
    assert bad.returncode == 2 and bad.stderr.startswith("heli: error: -sc:") and "bash" in bad.stderr


@pytest.mark.parametrize("overrides", [('case="1"',), ('case="2"', "controller=pd"), ("controller=lqr", "envelope=tube"),
                                       ("rig=quanser",)])
def test_every_key_of_a_composed_config_is_offered(overrides):
    """The schema read as source text (no Hydra) offers what Hydra composes, key for key, at every depth."""
    from omegaconf import OmegaConf

    from heli_cli.config.compose import compose_config

    def walk(node, path):
        offered = set(complete_words([], f"{path}." if path else ""))
        for key, value in node.items():
            full = f"{path}.{key}" if path else key
            if isinstance(value, dict):
                assert f"{full}." in offered, full
                walk(value, full)
            else:
                assert f"{full}=" in offered, full

    walk(OmegaConf.to_container(compose_config(*overrides)), "")


def test_the_installed_bash_function_answers_case_equals(tmp_path):
    import shutil

    if shutil.which("bash") is None:
        pytest.skip("no bash")
    heli = shutil.which("heli") or pytest.skip("no heli script on PATH")
    script = (f'eval "$({heli} -sc install=bash)"; COMP_WORDS=(heli run case =); COMP_CWORD=3; '
              '_heli_completion heli; echo "${COMPREPLY[@]}"')
    done = subprocess.run(["bash", "--norc", "-c", script], capture_output=True, text=True, timeout=60, cwd=tmp_path,
                          env={**os.environ, "PATH": f"{os.path.dirname(heli)}:{os.environ.get('PATH', '')}"})
    assert done.stdout.split() == ["1", "2", "3"], done.stderr
