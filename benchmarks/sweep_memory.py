"""Peak memory of one sweep process against the sweep's length (issue 11, defect 15).

    python benchmarks/sweep_memory.py [--short 60] [--long 260] [--T 5] [--launcher basic] [--no-recordings]
                                      [OVERRIDE ...]

Runs ``heli run -m 'controller.rbf.seed=range(0,N)' sim.T=T`` (recordings on,
the default) in a temporary folder for a short and a long N, one subprocess
each, and prints the peak resident set size of each (``ru_maxrss`` of that
child, from ``os.wait4``) side by side with their ratio. A sweep whose memory
is flat in its length has a ratio near 1; before the fix every job kept its
Rerun streams (~3 MB) alive until the process ended.

``--check-jobs N`` measures instead, in this process, the heap that ``heli run -m``'s
check of an N-job seed sweep keeps for the batched launcher (the experiments it built:
``launch.checked_sweep.CheckedPlan``, at most ``KEPT_PLANS``), by tracemalloc: the
heap while the check's ``CheckedSweep`` holds them, less the heap once it dropped them;
``--kept K`` sets the bound (``--kept N``: every job's).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def peak_rss_mb(jobs: int, T: float, launcher: str, extra: tuple[str, ...] = ()) -> tuple[float, float]:
    """(peak RSS [MB], wall time [s]) of one ``heli run -m`` over ``jobs`` seeds (``extra``: more overrides)."""
    heli = str(Path(sys.executable).with_name("heli"))
    args = [heli, "run", "-m", f"controller.rbf.seed=range(0,{jobs})", f"sim.T={T}", "output.summary=false",
            f"hydra/launcher={launcher}", "hydra.sweep.dir=sweep", *extra]
    with tempfile.TemporaryDirectory(prefix="heli-bench-memory-") as tmp:
        started = time.perf_counter()
        proc = subprocess.Popen(args, cwd=tmp, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - started
        if proc.returncode != 0:
            raise SystemExit(f"{jobs} jobs: exit {proc.returncode}\n{proc.stderr.read().decode()[-2000:]}")
        proc.stderr.close()
    return usage.ru_maxrss / 1024, wall  # Linux: ru_maxrss is in KiB


def kept_by_check(jobs: int, kept: int | None) -> tuple[float, int]:
    """(heap [MB] that the check of ``controller.rbf.seed=range(0,jobs)`` keeps for the launcher, plans kept)."""
    import tracemalloc

    from heli_cli.config.compose import check_overrides
    from heli_cli.launch.checked_sweep import CheckedSweep

    checked = CheckedSweep(None, kept=kept)
    tracemalloc.start()
    check_overrides(["-m", f"controller.rbf.seed=range(0,{jobs})", "rerun.enabled=false"], on_job=checked.checked,
                    max_jobs=jobs)
    holding = tracemalloc.get_traced_memory()[0]
    plans = len(checked.plans)
    checked.close()
    dropped = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    return (holding - dropped) / 2**20, plans


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--short", type=int, default=60, help="jobs in the short sweep")
    parser.add_argument("--long", type=int, default=260, help="jobs in the long sweep")
    parser.add_argument("--T", type=float, default=5.0, help="simulated horizon of each job [s]")
    parser.add_argument("--launcher", default="basic", help="hydra/launcher (basic: every job in the heli process)")
    parser.add_argument("--no-recordings", action="store_true", help="rerun.enabled=false")
    parser.add_argument("overrides", nargs="*", help="more overrides for both sweeps (e.g. hydra.launcher.window=32)")
    parser.add_argument("--check-jobs", type=int, default=None, help="measure the check's kept plans of N jobs instead")
    parser.add_argument("--kept", type=int, default=None, help="with --check-jobs: plans kept at most (KEPT_PLANS)")
    a = parser.parse_args()
    if a.check_jobs is not None:
        mb, plans = kept_by_check(a.check_jobs, a.kept)
        print(f"check of {a.check_jobs} jobs keeps {plans} plans: {mb:.1f} MB ({mb * 2**20 / max(plans, 1) / 1e3:.1f} kB each)")
        return
    extra = (*a.overrides, *(["rerun.enabled=false"] if a.no_recordings else []))
    rows = [(n, *peak_rss_mb(n, a.T, a.launcher, extra)) for n in (a.short, a.long)]
    print(f"{'jobs':>6} {'peak RSS [MB]':>14} {'wall [s]':>9}")
    for n, rss, wall in rows:
        print(f"{n:>6} {rss:>14.0f} {wall:>9.1f}")
    print(f"ratio long/short peak RSS: {rows[1][1] / rows[0][1]:.2f} (jobs ratio {a.long / a.short:.2f}, "
          f"sim.T={a.T:g}, launcher={a.launcher}, recordings {'off' if a.no_recordings else 'on'}"
          + (f", {' '.join(a.overrides)}" if a.overrides else "") + ")")


if __name__ == "__main__":
    main()
