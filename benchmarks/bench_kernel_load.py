"""What the registry-free kernel load (heli_cli/sim/numba_private.py) saves a warm `heli run case=1`.

    python benchmarks/bench_kernel_load.py [--runs 9]

Two commands in turn (with, without, with, ...), each a fresh process in a fresh
temporary folder, after one warm-up round (which also warms numba's cache):
``heli run case=1 rerun.enabled=false output.summary=false`` as it is ("with"),
and the same with numba's own cache load ("without": ``load_cached`` replaced
by one that declines, before the kernel module is imported). Printed:
the median wall and CPU time (user + sys of the finished process, from
``os.wait4``) of each, and the median of the ratios with/without of the same
round, so that a machine whose speed drifts compares like with like. numba_private
is kept only while it saves at least 10 % of the command's wall time.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

RUN = 'sys.argv = ["heli", "run", "case=1", "rerun.enabled=false", "output.summary=false"]'
WITH = ["-c", f"import sys; {RUN}; from heli_cli.cli.app import main; sys.exit(main())"]
WITHOUT = ["-c", "import sys; import heli_cli.sim.numba_private as p; "
           "p.load_cached = lambda dispatcher, args: False; "
           f"{RUN}; from heli_cli.cli.app import main; sys.exit(main())"]
COMMANDS = {"with": WITH, "without": WITHOUT}


def timed(args: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds (user + sys) of one finished process in a fresh folder; its output is discarded."""
    with tempfile.TemporaryDirectory(prefix="heli-kernel-load-") as cwd:
        start = time.perf_counter()
        proc = subprocess.Popen([sys.executable, *args], cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - start
        err = proc.stderr.read().decode(errors="replace")
        proc.stderr.close()
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"heli run failed:\n{err}")
    return wall, usage.ru_utime + usage.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=9, help="counted rounds (each runs both commands once)")
    args = parser.parse_args()
    load0 = os.getloadavg()
    figures = {name: [] for name in COMMANDS}
    for round_ in range(args.runs + 1):  # round 0: warm-up
        for name, cmd in COMMANDS.items():
            figure = timed(cmd)
            if round_ > 0:
                figures[name].append(figure)
    load1 = os.getloadavg()
    print(f"machine: {os.cpu_count()} cores; load average before {load0[0]:.2f}, after {load1[0]:.2f} "
          f"(1 min); {args.runs} rounds after one warm-up")
    print(f"{'command':<8} {'wall [s]':>9} {'cpu [s]':>8}  (medians)")
    for name, rows in figures.items():
        print(f"{name:<8} {statistics.median(w for w, _ in rows):9.3f} {statistics.median(c for _, c in rows):8.3f}")
    pairs = list(zip(figures["with"], figures["without"]))
    wall = statistics.median(a[0] / b[0] for a, b in pairs)
    cpu = statistics.median(a[1] / b[1] for a, b in pairs)
    print(f"with/without: wall {wall:.2f}, cpu {cpu:.2f} (median of the rounds' ratios; below 0.90 keeps it)")


if __name__ == "__main__":
    main()
