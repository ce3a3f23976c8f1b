"""Peak memory of a Monte Carlo study for two sizes side by side: it should not grow with mc.n.

    python benchmarks/mc_memory.py                 # n = 2000 and 20000 at sim.T=1
    python benchmarks/mc_memory.py --n 1000 100000 --T 0.2

Each study runs as `heli run case=1 mc.n=N ...` in its own process (into a
temporary folder); its peak resident memory is that child's ``ru_maxrss``
(``os.wait4``). The scenarios stream in chunks (runner.CHUNK_SCENARIOS), so the
ratio of the two peaks stays near 1 while n grows tenfold; what does grow is
runner.MEMORY_PER_SCENARIO bytes per scenario (summary columns).

    python benchmarks/mc_memory.py --summary 4000000

measures that part alone: the summary (median / p95 / worst of every headline
metric, the worst scenario) of a synthetic mc_metrics.parquet of N rows, as the
peak RSS above the process's resident memory before it, per scenario.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def peak_of_study(n: int, horizon: float, folder: Path) -> tuple[float, float, str]:
    """(wall time [s], peak RSS [MiB], status) of one `heli run` with mc.n=n."""
    args = [sys.executable, "-m", "heli_cli", "run", "case=1", f"sim.T={horizon}", f"mc.n={n}", "mc.plant_spread=0.2",
            "rerun.enabled=false", "output.summary=false", f"hydra.run.dir={folder}"]
    started = time.perf_counter()
    child = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - started
    child.returncode = os.waitstatus_to_exitcode(status)
    if child.returncode != 0:
        raise SystemExit(f"mc.n={n} failed: {child.stderr.read().decode()}")
    import json

    outcome = json.loads((folder / "metrics.json").read_text())["status"]
    return wall, usage.ru_maxrss / 1024, outcome  # ru_maxrss is in KiB on Linux


def _summary_child(n: int, path: str) -> None:
    import numpy as np

    from heli_cli.montecarlo import runner

    def rss() -> int:
        return int(Path("/proc/self/statm").read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE")

    def column(name):
        return runner.parquet_column(path, name)  # as run_to_file reads it

    import scipy.stats  # noqa: F401  (imported by the summary: a fixed cost, not per scenario)

    outcomes = runner._Outcomes(np.zeros(n, np.int8), ["ok"], np.zeros(n, bool))
    before = rss()
    runner._summary(column, n, outcomes)
    runner._worst(column, outcomes, "rmse_z1")
    # VmHWM, not ru_maxrss: the latter keeps the parent's high-water mark across fork and exec
    hwm = next(line for line in Path("/proc/self/status").read_text().splitlines() if line.startswith("VmHWM:"))
    print(int(hwm.split()[1]) * 1024 - before)


def summary_memory(n: int) -> None:
    """Summary memory at n/4 and n rows; the slope between them is the cost per scenario (fixed costs cancel)."""
    from heli_cli.montecarlo import runner

    small, large = _summary_peak(n // 4), _summary_peak(n)
    print(f"summary peak above the resident memory before it: {small / 2**20:.0f} MiB at n = {n // 4}, "
          f"{large / 2**20:.0f} MiB at n = {n}: {(large - small) / (n - n // 4):.0f} B per scenario "
          f"(runner.MEMORY_PER_SCENARIO = {runner.MEMORY_PER_SCENARIO})")


def _summary_peak(n: int) -> int:
    """Write a synthetic table of n rows (headline metrics), then summarise it in a fresh process [bytes]."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    from heli_cli.metrics.labels import HEADLINE

    with tempfile.TemporaryDirectory(prefix="heli-mc-summary-") as tmp:
        path = f"{tmp}/mc_metrics.parquet"
        rng = np.random.default_rng(0)
        table = pa.table({f"{h}_{a}": rng.random(n) for h in HEADLINE for a in (1, 2)})
        with pq.ParquetWriter(path, table.schema) as writer:
            for start in range(0, n, 4096):
                writer.write_table(table.slice(start, 4096))
        del table
        out = subprocess.run([sys.executable, __file__, "--summary-child", str(n), path], check=True,
                             capture_output=True, text=True)
        return int(out.stdout.split()[-1])


def main() -> None:
    if sys.argv[1:2] == ["--summary-child"]:
        _summary_child(int(sys.argv[2]), sys.argv[3])
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs=2, default=(2000, 20000), help="the two study sizes")
    parser.add_argument("--T", type=float, default=1.0, help="horizon of each scenario [s]")
    parser.add_argument("--summary", type=int, metavar="N", help="only measure the summary of N synthetic rows")
    opts = parser.parse_args()
    if opts.summary:
        summary_memory(opts.summary)
        return
    print(f"Monte Carlo peak memory, case=1, sim.T={opts.T}, mc.plant_spread=0.2 ({os.cpu_count()} cores)")
    print("| mc.n | wall [s] | peak RSS [MiB] | status |")
    print("|---:|---:|---:|---|")
    peaks = []
    with tempfile.TemporaryDirectory(prefix="heli-mc-memory-") as tmp:
        for n in opts.n:
            wall, peak, status = peak_of_study(n, opts.T, Path(tmp) / f"n{n}")
            peaks.append(peak)
            print(f"| {n} | {wall:.1f} | {peak:.0f} | {status} |", flush=True)
    print(f"peak ratio (n = {opts.n[1]} / n = {opts.n[0]}): {peaks[1] / peaks[0]:.2f} "
          f"for {opts.n[1] / opts.n[0]:g} times the scenarios")


if __name__ == "__main__":
    main()
