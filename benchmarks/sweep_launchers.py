"""Wall time of a 12-job sweep per launcher, and each launcher's overhead per job.

    python benchmarks/sweep_launchers.py --T 2 --launchers basic,local_parallel,submitit_local

Runs ``heli run -m controller.rbf.seed=0,...,11 sim.T=T`` as a subprocess in a
temporary folder for each launcher and reads the jobs' own ``wall_time_s``
(simulation + metrics + writing, measured inside ``heli_cli.launch.job.execute``) from
the sweep table. Overhead per job = (sweep wall time x cores used - jobs x
t_job) / jobs, with t_job the mean job time under the basic launcher (one job at
a time, so not inflated by jobs competing for cores): process start, imports,
pre-validation, Hydra composing each job's config, worker start-up, the table.
On a machine shared with other work the wall times move with its load; the CPU
seconds of all processes (heli, its workers; at a short T nearly all of it is
overhead) do not.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

WORKERS = {"basic": 1}


def bench(launcher: str, T: float, jobs: int, n_jobs: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="heli-bench-") as tmp:
        seeds = ",".join(str(i) for i in range(jobs))
        args = ["heli", "run", "-m", f"controller.rbf.seed={seeds}", f"sim.T={T}", "output.summary=false",
                f"hydra/launcher={launcher}", "hydra.sweep.dir=sw"]
        workers = 1
        if launcher in ("joblib", "local_parallel"):
            args.append(f"hydra.launcher.n_jobs={n_jobs}")
            workers = n_jobs
        if launcher == "submitit_local":
            workers = jobs  # submitit's local executor starts every job at once
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        started = time.perf_counter()
        proc = subprocess.run(args, cwd=tmp, capture_output=True, text=True)
        wall = time.perf_counter() - started
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        if proc.returncode != 0:
            raise SystemExit(f"{launcher}: exit {proc.returncode}\n{proc.stderr}")
        table = pd.read_parquet(Path(tmp) / "sw" / "metrics.parquet")
    busy = float(table["wall_time_s"].sum())
    slots = min(workers, os.cpu_count() or 1)
    return {"launcher": launcher, "T [s]": T, "jobs": len(table), "workers": workers, "sweep wall [s]": wall,
            "sum job [s]": busy, "mean job [s]": busy / len(table), "slots": slots,
            "CPU, all processes [s]": cpu, "CPU/job [s]": cpu / len(table)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--T", type=float, default=2.0, help="simulated horizon per job [s]")
    parser.add_argument("--jobs", type=int, default=12)
    parser.add_argument("--n-jobs", type=int, default=os.cpu_count() or 1, help="joblib workers")
    parser.add_argument("--launchers", default="basic,local_parallel")
    opts = parser.parse_args()
    rows = [bench(name, opts.T, opts.jobs, opts.n_jobs) for name in opts.launchers.split(",")]
    reference = next((r["mean job [s]"] for r in rows if r["launcher"] == "basic"), None)
    for r in rows:
        t_job = reference if reference is not None else r["mean job [s]"]
        r["overhead/job [s]"] = (r["sweep wall [s]"] * r.pop("slots") - r["jobs"] * t_job) / r["jobs"]
    print(pd.DataFrame(rows).to_markdown(index=False, floatfmt=".2f"))


if __name__ == "__main__":
    sys.exit(main())
