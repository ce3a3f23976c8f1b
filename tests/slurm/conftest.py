"""Print why the Slurm tests were skipped, also without `pytest -rs`."""


def pytest_terminal_summary(terminalreporter):
    for report in terminalreporter.stats.get("skipped", []):
        longrepr = getattr(report, "longrepr", None)
        if (
            isinstance(longrepr, tuple)
            and len(longrepr) == 3
            and "no reachable Slurm cluster" in str(longrepr[2])
        ):
            terminalreporter.write_line(f"tests/slurm skipped: {longrepr[2]}", yellow=True)
            return
