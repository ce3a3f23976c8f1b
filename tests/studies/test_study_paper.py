"""`heli experiment paper`: figures in the layout of Figures 2-4 and claims.md, from a tiny sweep."""

import re

import pytest
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.plots.paper import case_figure
from heli_cli.sim.simulate import simulate
from tests.plots.panels import panel_titles

#: the module's fixtures are made once: all its tests on one xdist worker (pyproject: --dist loadgroup)
pytestmark = pytest.mark.xdist_group(__name__)


@pytest.mark.parametrize("case, rows", [("1", ["tracking", "tracking error", "controller output", "applied input"]),
                                        ("3", ["tracking", "tracking error", "control input"])])
def test_case_figures_have_the_papers_panels(experiment_for, case, rows):
    exp = experiment_for(f'case="{case}"', "sim.T=0.3")
    fig = case_figure(case, simulate(exp.loop, exp.initial_state, exp.solver), ([-24, -24], [24, 24]))
    titles = panel_titles(fig)
    assert len(titles) == 2 * len(rows)
    for r, row in enumerate(rows):  # each panel its own letter: the pitch column first, then yaw
        assert f"({'abcdefgh'[r]}) {row}: pitch" in titles and f"({'abcdefgh'[len(rows) + r]}) {row}: yaw" in titles, titles
    assert not any("controller output" in t for t in titles) or case != "3"
    # every remaining panel sits on its own row of the grid
    assert len({a.get_subplotspec().rowspan.start for a in fig.axes}) == len(rows)


@pytest.fixture(scope="module")
def paper_study(tmp_path_factory):
    import contextlib

    root = tmp_path_factory.mktemp("paper")
    with contextlib.chdir(root):
        result = CliRunner().invoke(app, ["experiment", "paper", "sim.T=0.5", "rerun.enabled=false", "output.summary=false"])
    assert result.exit_code == 0, result.output
    (sweep,) = list((root / "outputs" / "experiments" / "paper").glob("*/*"))
    return sweep / "tables", result.output


def test_paper_study_writes_figures_tables_and_claims(paper_study):
    out, _ = paper_study
    figures = out.parent / "figures"  # figures in figures/, tables in tables/ (issue 16)
    for stem in ("figure2", "figure3", "figure4"):
        assert (figures / f"{stem}.png").stat().st_size > 10_000
        assert (figures / f"{stem}.pdf").read_bytes().startswith(b"%PDF")
    assert not list(out.glob("*.png")) and not list(out.glob("*.pdf"))
    assert (out / "cases.md").is_file() and r"\toprule" in (out / "cases.tex").read_text()
    rows = (out / "cases.md").read_text().splitlines()
    assert sum(re.match(r"^\|\s*[123]\s*\|", line) is not None for line in rows) == 3


def test_claims_md_has_one_line_per_claim_with_a_verdict(paper_study):
    out, _ = paper_study
    text = (out / "claims.md").read_text().replace("\\|", "|")  # the cells read back: Markdown escapes | as \|
    lines = [line for line in text.splitlines() if line.startswith("| ") and "---" not in line][1:]
    assert len(lines) == 7  # the claims of heli_cli.studies.claims.check_claims
    assert all(("**reproduced**" in line) != ("**not reproduced**" in line) for line in lines)
    # Case 3 runs without saturation: its early input is the unsaturated one, far beyond 24 V
    case3 = next(line for line in lines if line.startswith("| Case 3's input"))
    peak = float(re.search(r"max \|u\| in the first 2 s ([0-9.]+) V", case3).group(1))
    assert peak > 24 and "**reproduced**" in case3
    assert "horizons: Case 1 0.5 s (ok)" in text
