"""`heli run case=1` start-up against the bare import line, whole processes side by side (issue 15, item 5).

    python benchmarks/bench_startup.py [--runs 9] [--before DIR]

B is ``python -c "import numpy, scipy, pandas, numba, hydra, typer, rerun"``. The
commands run in turn (B, off, on, [before off, before on], B, off, ...), each in a
fresh process in a temporary folder, after one warm-up round (which also warms
numba's cache). For every command: the median wall time and CPU time (user + sys
of the finished process, from ``os.wait4``), and the median of the ratios to the B
run of the same round, so that a machine whose speed drifts compares like with
like. The load average is printed before and after: on a shared machine, quote
the ratios, not the seconds.

``--before DIR``: also time the ``heli_cli`` package of another checkout (e.g.
``git archive <commit> | tar -x -C DIR``), run with ``PYTHONPATH=DIR``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

BARE = [sys.executable, "-c", "import numpy, scipy, pandas, numba, hydra, typer, rerun"]
HELI = [sys.executable, "-m", "heli_cli", "run", "case=1", "output.summary=false"]
COMMANDS = {"off": [*HELI, "rerun.enabled=false"], "on": HELI}


def timed(cmd: list[str], cwd: str, env: dict) -> tuple[float, float]:
    """Wall and CPU seconds (user + sys) of one finished process; its output is discarded."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode(errors="replace")
    proc.stderr.close()
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{err}")
    return wall, usage.ru_utime + usage.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=9, help="counted rounds (each runs every command once)")
    parser.add_argument("--before", help="a checkout whose heli_cli is timed as well (PYTHONPATH)")
    args = parser.parse_args()

    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    runs = {"B": (BARE, env), **{name: (cmd, env) for name, cmd in COMMANDS.items()}}
    if args.before:
        before_env = {**env, "PYTHONPATH": os.path.abspath(args.before)}
        runs.update({f"before {name}": (cmd, before_env) for name, cmd in COMMANDS.items()})
    load0 = os.getloadavg()
    figures = {name: [] for name in runs}
    with tempfile.TemporaryDirectory(prefix="heli-startup-") as cwd:
        for round_ in range(args.runs + 1):  # round 0: warm-up
            for name, (cmd, cmd_env) in runs.items():
                wall, cpu = timed(cmd, cwd, cmd_env)
                if round_ > 0:
                    figures[name].append((wall, cpu))
    load1 = os.getloadavg()

    print(f"machine: {os.cpu_count()} cores; load average before {load0[0]:.2f}, after {load1[0]:.2f} "
          f"(1 min); {args.runs} rounds after one warm-up")
    print("B = " + " ".join(BARE[1:2]) + ' "' + BARE[2] + '"')
    print(f"{'command':<11} {'wall [s]':>9} {'cpu [s]':>8} {'wall/B':>7} {'cpu/B':>6}  (medians; ratios per round)")
    bare = figures["B"]
    for name, rows in figures.items():
        wall = statistics.median(w for w, _ in rows)
        cpu = statistics.median(c for _, c in rows)
        ratio_wall = statistics.median(w / b[0] for (w, _), b in zip(rows, bare))
        ratio_cpu = statistics.median(c / b[1] for (_, c), b in zip(rows, bare))
        print(f"{name:<11} {wall:9.3f} {cpu:8.3f} {ratio_wall:7.2f} {ratio_cpu:6.2f}")


if __name__ == "__main__":
    main()
