"""heli from Python (issue 28): dir() lists the lazy names; tags come back as lists."""

from __future__ import annotations

import json
import subprocess
import sys

import heli_cli
from tests.tables.test_diff_and_columns import make_job


def test_dir_lists_the_lazy_names_before_their_first_use():
    code = "import heli_cli, sys; print(sorted(set(heli_cli.LAZY) - set(dir(heli_cli)))); print('heli_cli.api' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60).stdout.split()
    assert out == ["[]", "False"]  # every name listed, none imported for it
    assert {"compose_config", "simulate", "load_run", "runs", "Run"} <= set(dir(heli_cli))


def test_tags_are_lists(tmp_path):
    for name, tags in (("a", ["paper", "fig2"]), ("b", [])):
        make_job(tmp_path / name, [], 0.1)
        payload = json.loads((tmp_path / name / "metrics.json").read_text())
        payload["tags"] = tags
        (tmp_path / name / "metrics.json").write_text(json.dumps(payload))
    table = heli_cli.runs(tmp_path / "a", tmp_path / "b")
    assert table["tags"].tolist() == [["paper", "fig2"], []]
    assert heli_cli.load_run(tmp_path / "a").tags == ["paper", "fig2"]
    assert heli_cli.load_run(tmp_path / "b").tags == []
