"""heli's speed, measured side by side in one run: `python benchmarks/run.py [--out benchmarks/RESULTS.md] [--quick]`.

Needs the bench extra (`pip install -e '.[bench]'`: python-control 0.10.2, psutil).
Every timing is the median of several repetitions. Around each repetition the
CPU time of the whole machine is compared with this process's own (and its
children's): when other programs used more than LOAD_LIMIT of the machine, the
repetition is repeated (up to RETRIES times) and, if still loaded, flagged.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import psutil

sys.path.insert(0, str(Path(__file__).resolve().parent))
import baselines  # noqa: E402

LOAD_LIMIT = 0.10  #: share of the machine's CPU used by other processes that flags a measurement
RETRIES = 2
NCPU = psutil.cpu_count() or 1
LINES: list[str] = []


def say(text: str = "") -> None:
    print(text, flush=True)
    LINES.append(text)


def _own_cpu() -> float:
    t = psutil.Process().cpu_times()
    return t.user + t.system + t.children_user + t.children_system


def _busy() -> float:
    t = psutil.cpu_times()
    return sum(t) - t.idle - getattr(t, "iowait", 0.0)


def timed(fn):
    """(result, wall [s], share of the machine used by other processes meanwhile)."""
    b0, o0 = _busy(), _own_cpu()
    t0 = time.perf_counter()
    result = fn()
    wall = time.perf_counter() - t0
    other = max(0.0, (_busy() - b0) - (_own_cpu() - o0)) / (wall * NCPU)
    return result, wall, other


def measure(fn, reps: int):
    """(median wall [s], last result, max other load, number of loaded repetitions)."""
    walls, loads, flagged, result = [], [], 0, None
    for _ in range(reps):
        for attempt in range(RETRIES + 1):
            result, wall, other = timed(fn)
            if other <= LOAD_LIMIT:
                break
        flagged += other > LOAD_LIMIT
        walls.append(wall)
        loads.append(other)
    return float(np.median(walls)), result, max(loads), flagged


def load_note(load: float, flagged: int) -> str:
    return f"other load <= {load:.0%}" + (f", {flagged} loaded rep(s) FLAGGED" if flagged else "")


def machine() -> list[str]:
    import numba
    import numpy
    import scipy

    cpu = platform.processor() or "?"
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    try:
        import control
        ctl = control.__version__
    except ImportError:
        ctl = "not installed"
    return [f"- date: {time.strftime('%Y-%m-%d %H:%M')}", f"- CPU: {cpu}, {NCPU} logical cores "
            f"(affinity {len(os.sched_getaffinity(0))}), RAM {psutil.virtual_memory().total / 2**30:.1f} GiB",
            f"- {platform.platform()}, Python {platform.python_version()}",
            f"- numpy {numpy.__version__}, scipy {scipy.__version__}, numba {numba.__version__}, python-control {ctl}",
            f"- load average at start: {', '.join(f'{x:.2f}' for x in os.getloadavg())}"]


def experiment(*overrides):
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from heli_cli.config.build import build_experiment
    from heli_cli.config.schema import register

    register()
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
        cfg = compose("config", ['case="1"', *overrides])
    GlobalHydra.instance().clear()
    return build_experiment(cfg)


def single_run(quick: bool) -> None:
    from heli_cli.sim.simulate import simulate

    e = experiment()
    grid = e.solver.grid()
    f = baselines.make_rhs(e.loop.controller.network.centres)
    s0 = e.initial_state
    say("## Single 40 s Case 1 run")
    say()
    _, ref_wall, _ = timed(lambda: None)
    ref, ref_wall, _ = timed(lambda: baselines.solve_ivp_run(f, s0, grid, "DOP853", rtol=1e-11, atol=1e-12))
    say(f"Reference: solve_ivp DOP853 rtol 1e-11 atol 1e-12 on the plain closed loop ({ref_wall:.1f} s). "
        "Error = max over the 0.01 s output grid of |z1 - z1_ref| (both axes; x_d is exact, so this is the x1 error).")
    say()
    simulate(e.loop, s0, replace(e.solver, horizon=0.1))  # load the compiled kernel
    reps = 3 if quick else 7
    rows = []
    wall, traj, load, fl = measure(lambda: simulate(e.loop, s0, e.solver), reps)
    rows.append(("heli compiled RK4, dt 1 ms (numba)", wall, np.max(np.abs(traj["x1"] - ref)), load_note(load, fl)))
    short = replace(e.solver, horizon=2.0)
    wall, traj_np, load, fl = measure(lambda: simulate(e.loop, s0, replace(short, backend="numpy")), 1 if quick else 3)
    err = np.max(np.abs(traj_np["x1"] - ref[:traj_np.t.size]))
    rows.append(("heli numpy RK4, dt 1 ms (2 s run x 20)", wall * 20, err, load_note(load, fl) + "; error over 2 s"))
    wall, x1, load, fl = measure(lambda: baselines.solve_ivp_run(f, s0, grid), 1 if quick else 3)
    rows.append(("plain solve_ivp RK45 rtol 1e-6 atol 1e-8", wall, np.max(np.abs(x1 - ref)), load_note(load, fl)))
    base = wall
    wall, x1, load, fl = measure(lambda: baselines.python_control_run(f, s0, grid), 1 if quick else 3)
    rows.append(("python-control input_output_response (RK45, same tol)", wall, np.max(np.abs(x1 - ref)), load_note(load, fl)))
    say("| integrator | wall [s] | speed-up vs solve_ivp | max abs z1 error [rad] | load |")
    say("|---|---:|---:|---:|---|")
    for name, wall, err, note in rows:
        say(f"| {name} | {wall:.3f} | {base / wall:.1f}x | {err:.2e} | {note} |")
    say()
    heli_wall, ctl_wall = rows[0][1], rows[3][1]
    say(f"heli compiled vs python-control: {ctl_wall / heli_wall:.1f}x faster.")
    say()


def batch(quick: bool) -> None:
    from heli_cli.metrics.core import compute_metrics
    from heli_cli.montecarlo.runner import StudySettings, scenarios
    from heli_cli.sim.batch import iter_batch

    e = experiment()
    say("## Batched throughput (40 s Case 1 scenarios, plants within +-20 %, metrics computed per scenario)")
    say()
    say("| B | threads | wall [s] | scenario-seconds / s | load |")
    say("|---:|---:|---:|---:|---|")
    sizes = (1, 64) if quick else (1, 64, 1024)
    for B in sizes:
        members, _ = scenarios(e, StudySettings(n=B, seed=0, plant_spread=0.2))

        def go(threads):
            return sum(1 for _ in iter_batch(members, e.solver, threads, lambda i, tr: compute_metrics(tr)))

        per = {}
        for threads in (1, 2):
            reps = 5 if B == 1 else (1 if B >= 1024 else 3)
            wall, _, load, fl = measure(lambda: go(threads), reps)
            per[threads] = wall
            say(f"| {B} | {threads} | {wall:.3f} | {B * 40 / wall:.0f} | {load_note(load, fl)} |")
        if B > 1:
            say(f"| {B} | 1 -> 2 | | speed-up {per[1] / per[2]:.2f}x | |")
    say()


def profile(quick: bool) -> None:
    """Where a batch member's time goes, and whether two threads run the kernel at once."""
    import threading

    from heli_cli.metrics.core import compute_metrics
    from heli_cli.montecarlo.runner import StudySettings, scenarios
    from heli_cli.sim import compiled
    from heli_cli.sim.batch import _shared_tables
    from heli_cli.sim.step_metrics import reducer_for

    e = experiment()
    members, _ = scenarios(e, StudySettings(n=4, seed=0, plant_spread=0.2))
    st = e.solver
    loop, s0 = members[0]
    shared = _shared_tables(members, st)[0]
    times, index, path, dist = shared
    p, flags, net = compiled.pack_loop(loop, st.divergence_threshold)
    grid = st.grid()
    n_steps = (grid.size - 1) * st.log_every

    def kernel():
        rows = np.empty((grid.size + 1, len(compiled.SIGNAL_COLUMNS)))
        running = reducer_for(loop, st.dt).running()  # the step metrics, reduced in the kernel
        s = compiled.kernel_state(s0, loop.nodes)
        return compiled.rk4_chunk(s, n_steps, st.dt, st.log_every, path, dist, index, p, flags, net, rows, True,
                                  running, 0)

    kernel()
    traj = compiled.simulate_compiled(loop, s0, st, shared=shared, overlap=False)
    reps = 3 if quick else 7
    parts = [
        ("kernel (rk4_chunk, GIL released)", kernel),
        ("simulate_compiled on shared tables (kernel + packing + Trajectory)",
         lambda: compiled.simulate_compiled(loop, s0, st, shared=shared, overlap=False)),
        ("disturbance table of one member (numpy; only when its disturbance is not shared)",
         lambda: compiled.disturbance_table(loop, times)),
        ("compute_metrics (numpy, holds the GIL between calls)", lambda: compute_metrics(traj)),
        ("shared tables of a batch (stage times, path, disturbance; once per batch)",
         lambda: _shared_tables(members, st)),
    ]
    say("## Where a batch member's time goes (one 40 s Case 1 member, dt 1 ms)")
    say()
    say("| part | wall [ms] | load |")
    say("|---|---:|---|")
    walls = {}
    for name, fn in parts:
        wall, _, load, fl = measure(fn, reps)
        walls[name] = wall
        say(f"| {name} | {wall * 1e3:.1f} | {load_note(load, fl)} |")
    say()

    def both(fn):
        ts = [threading.Thread(target=fn) for _ in range(2)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()

    one, _, load1, fl1 = measure(kernel, reps)
    two, _, load2, fl2 = measure(lambda: both(kernel), reps)
    say(f"- the kernel alone on two threads at once: {two * 1e3:.1f} ms for two runs vs {one * 1e3:.1f} ms for one "
        f"(throughput {2 * one / two:.2f}x; {load_note(max(load1, load2), fl1 + fl2)}). Both threads read the same "
        "shared tables; a value near 2 means the GIL is released and nothing else is shared.")
    say()


PHASES = r"""
import time, json, sys
t0 = time.perf_counter()
import heli_cli.cli.app, heli_cli.launch.task, heli_cli.launch.job, heli_cli.sim.compiled, pandas, pyarrow
t1 = time.perf_counter()
from hydra import compose, initialize_config_module
from heli_cli.config.compose import check_overrides
from heli_cli.config.build import build_experiment
check_overrides(['case="1"'])
with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
    cfg = compose("config", ['case="1"'])
e = build_experiment(cfg)
t2 = time.perf_counter()
from heli_cli.sim.simulate import simulate
from heli_cli.metrics.core import compute_metrics
traj = simulate(e.loop, e.initial_state, e.solver)
m = compute_metrics(traj)
t3 = time.perf_counter()
from pathlib import Path
from heli_cli.sinks.files import write_json, write_parquet
write_parquet(Path(sys.argv[1]) / "timeseries.parquet", traj.to_pandas())
write_json(Path(sys.argv[1]) / "metrics.json", {"metrics": m, "provenance": heli_cli.launch.job.provenance(cfg)})
t4 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "config": t2 - t1, "simulate": t3 - t2, "write": t4 - t3}))
"""


def _heli():
    return str(Path(sys.executable).with_name("heli"))


def process(quick: bool) -> None:
    import json

    say("## `heli run case=1` as a whole process")
    say()
    reps = 3 if quick else 5
    with tempfile.TemporaryDirectory() as tmp:
        run = lambda: subprocess.run([_heli(), "run", "case=1"], cwd=tmp, check=True, capture_output=True)  # noqa: E731
        run()
        wall, _, load, fl = measure(run, reps)
        say(f"- cached compiled code: **{wall:.2f} s** wall (median of {reps}; {load_note(load, fl)})")
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "fresh-cache"))
        _, first, other = timed(lambda: subprocess.run([_heli(), "run", "case=1"], cwd=tmp, env=env, check=True,
                                                       capture_output=True))
        say(f"- first run of a fresh install (empty numba cache, compiles the kernel): **{first:.2f} s** "
            f"({load_note(other, int(other > LOAD_LIMIT))})")
        splits = []
        for _ in range(reps):
            out = subprocess.run([sys.executable, "-c", PHASES, tmp], cwd=tmp, check=True, capture_output=True, text=True)
            splits.append(json.loads(out.stdout.strip().splitlines()[-1]))
        med = {k: float(np.median([s[k] for s in splits])) for k in splits[0]}
        say("- split (same steps as `heli run`, in one script; median of "
            f"{reps}): import {med['import']:.2f} s (numpy, pandas, hydra, typer, numba), config (check + compose + "
            f"build) {med['config']:.2f} s, simulate + metrics {med['simulate']:.2f} s (includes loading the cached "
            f"kernel), write {med['write']:.2f} s")
        help_run = lambda: subprocess.run([_heli(), "--help"], check=True, capture_output=True)  # noqa: E731
        wall, _, load, fl = measure(help_run, 7)
        say(f"- `heli --help`: **{wall:.3f} s** (median of 7; {load_note(load, fl)})")
    say()


def one_hour() -> None:
    say("## One simulated hour at dt = 1 ms (`heli run case=1 sim.T=3600`, log_every 10: 360 001 rows)")
    say()
    with tempfile.TemporaryDirectory() as tmp:
        def go():
            proc = psutil.Popen([_heli(), "run", "case=1", "sim.T=3600"], cwd=tmp,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            peak = 0
            while proc.poll() is None:
                try:
                    peak = max(peak, proc.memory_info().rss)
                except psutil.NoSuchProcess:
                    break
                time.sleep(0.02)
            if proc.returncode != 0:
                raise RuntimeError("one-hour run failed")
            return peak
        peak, wall, other = timed(go)
    say(f"- peak resident memory of the whole process: **{peak / 2**20:.0f} MB** (sampled every 20 ms); "
        f"wall {wall:.1f} s including writing a 360 001-row timeseries.parquet ({load_note(other, int(other > LOAD_LIMIT))})")
    say()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="also write the report (Markdown) to this file")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions and no B = 1024")
    parser.add_argument("--only", nargs="*", default=["single", "profile", "batch", "process", "hour"])
    args = parser.parse_args()
    say("# heli benchmarks")
    say()
    say("Command: `python benchmarks/run.py" + (" --quick" if args.quick else "") + "`")
    say()
    for line in machine():
        say(line)
    say()
    if "single" in args.only:
        single_run(args.quick)
    if "profile" in args.only:
        profile(args.quick)
    if "batch" in args.only:
        batch(args.quick)
    if "process" in args.only:
        process(args.quick)
    if "hour" in args.only:
        one_hour()
    say(f"- load average at end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.out:
        args.out.write_text("\n".join(LINES) + "\n")


if __name__ == "__main__":
    main()
