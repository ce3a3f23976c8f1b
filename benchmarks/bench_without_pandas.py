"""A recorded ``heli run`` with and without the pandas import blocker (``heli_cli/sinks/no_pandas.py``), side by side.

    python benchmarks/bench_without_pandas.py [--runs 7] [ARGS ...]   # ARGS: heli run's (default: case=1)

Each run is a fresh process in a fresh empty folder: ``heli run ARGS`` as shipped
(the blocker on), then the same with ``no_pandas.without_pandas`` replaced by a
context that blocks nothing (pyarrow then imports pandas as it encodes the
recording), in turn, so that the machine's drift cuts into both alike. Printed:
the median CPU seconds (user + system) and wall seconds of each, and their
ratios (off / on). The load average is printed before and after: the machine may
be shared, and the CPU ratio is the steadier figure then.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

#: ``heli run`` with the blocker off: the same entry point, ``without_pandas`` a context that does nothing.
BLOCKER_OFF = ("import contextlib, sys\n"
               "from heli_cli.sinks import no_pandas\n"
               "no_pandas.without_pandas = contextlib.nullcontext\n"
               "from heli_cli.cli.app import main\n"
               "sys.argv = ['heli', *sys.argv[1:]]\n"
               "main()\n")


def load() -> str:
    return "/".join(f"{v:.1f}" for v in os.getloadavg())


def one_run(command: list[str]) -> tuple[float, float]:
    """(CPU seconds, wall seconds) of ``command`` in a fresh empty folder."""
    with tempfile.TemporaryDirectory(prefix="heli-bench-pandas-") as folder:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        started = time.perf_counter()
        subprocess.run(command, cwd=folder, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        wall = time.perf_counter() - started
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime, wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7, help="counted runs of each, after one warm-up each")
    parser.add_argument("args", nargs="*", default=["case=1"], help="heli run's arguments")
    a = parser.parse_args()
    commands = {"blocker on": [sys.executable, "-m", "heli_cli", "run", *a.args],
                "blocker off": [sys.executable, "-c", BLOCKER_OFF, "run", *a.args]}
    print(f"machine: {os.cpu_count()} cores, load {load()} (1/5/15 min); heli run {' '.join(a.args)}", flush=True)
    for command in commands.values():  # warm-up: the kernel's cache, the file cache
        one_run(command)
    figures = {name: [] for name in commands}
    for _ in range(a.runs):
        for name, command in commands.items():
            figures[name].append(one_run(command))
    medians = {name: (statistics.median(c for c, _ in runs), statistics.median(w for _, w in runs))
               for name, runs in figures.items()}
    for name, (cpu, wall) in medians.items():
        print(f"{name:<12} cpu {cpu:6.3f} s   wall {wall:6.3f} s   (medians of {a.runs})")
    (cpu_on, wall_on), (cpu_off, wall_off) = medians["blocker on"], medians["blocker off"]
    print(f"off / on: cpu {cpu_off / cpu_on:.3f}x, wall {wall_off / wall_on:.3f}x; load {load()}")


if __name__ == "__main__":
    main()
