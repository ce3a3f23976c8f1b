"""The compiled kernel against main's earlier kernels, side by side in one run: `python benchmarks/bench_kernel.py`.

Options: `--reps N` (repetitions per kernel and B, default 5), `--sizes 64 256`,
`--threads 2`, `--no-compile` (skip the first-compile timing), `--old COMMIT ...`
(the earlier kernels, default 84a77c8, before issue 15, and 1665e49, issue 15's
kernel with the step metrics reduced in numpy after each chunk).

An old kernel is main's ``heli_cli/sim/compiled.py`` and ``batch.py`` at that
commit (``git show``), written once into a package of its own in the temp
folder (its numba cache lives there) with only its self-imports renamed.
All run the same B 40 s Case 1 scenarios (plants within +-20 %, as
benchmarks/run.py's batch table) through their ``iter_batch`` on the same
threads, ``compute_metrics`` per scenario (so the step metrics, reduced in
the kernel or after it, are in every figure); the kernels alternate,
repetition by repetition, and the medians are reported. The machine is
shared: the load average is printed before and after every repetition round.
Accuracy: every recorded signal of a short (2 s) run of every paper case and
of 4 batch members, every kernel against the numpy reference
``integrate.simulate_rk4``; and the step metrics (sim/step_metrics.py) of those
runs against the reference's.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

OLD_COMMITS = ("84a77c8", "1665e49")
ROOT = Path(__file__).resolve().parent.parent


def old_package(commit: str) -> str:
    return f"heli_kernel_{commit}"


def old_package_dir(commit: str) -> Path:
    """The folder holding an old kernel's package (rewritten only when its text changes: numba caches by mtime)."""
    folder = Path(tempfile.gettempdir()) / f"heli-bench-kernel-{commit}"
    pkg = folder / old_package(commit)
    pkg.mkdir(parents=True, exist_ok=True)
    files = {"__init__.py": f'"""heli\'s kernel at main {commit}, for benchmarks/bench_kernel.py."""\n'}
    # their own module, and a module that moved since (same contents)
    renames = (("heli_cli.sim.compiled", f"{old_package(commit)}.compiled"),
               ("heli_cli.metrics.steps", "heli_cli.sim.step_metrics"))
    for name in ("compiled", "batch"):
        src = subprocess.run(["git", "-C", str(ROOT), "show", f"{commit}:heli_cli/sim/{name}.py"],
                             check=True, capture_output=True, text=True).stdout
        for a, b in renames:
            src = src.replace(a, b)
        files[f"{name}.py"] = src
    for name, text in files.items():
        target = pkg / name
        if not target.exists() or target.read_text() != text:
            tmp = pkg / f".{name}.tmp"
            tmp.write_text(text)
            tmp.rename(target)
    return folder


def experiment(*overrides):
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from heli_cli.config.build import build_experiment
    from heli_cli.config.schema import register

    register()
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
        cfg = compose("config", list(overrides))
    GlobalHydra.instance().clear()
    return build_experiment(cfg)


def load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def max_differences(a, b) -> float:
    """Largest |a - b| over every recorded signal (NaN in both counts as equal); inf if shapes differ."""
    if a.status != b.status or a.t.shape != b.t.shape:
        return float("inf")
    worst = float(np.max(np.abs(a.t - b.t)))
    for name in b.signals:
        x, y = a.signals[name], b.signals[name]
        both_nan = np.isnan(x) & np.isnan(y)
        worst = max(worst, float(np.max(np.where(both_nan, 0.0, np.abs(x - y)))))
    return worst


def step_differences(a, b) -> float:
    """Largest |a - b| over the step metrics of two runs (counts included); inf if the crossing differs."""
    sa, sb = a.info["step_metrics"], b.info["step_metrics"]
    worst = 0.0
    for name in ("time_outside", "violations", "min_margin_lower", "min_margin_upper", "max_abs_xi",
                 "saturated_time", "last_saturated"):
        x, y = np.asarray(getattr(sa, name), float), np.asarray(getattr(sb, name), float)
        worst = max(worst, float(np.max(np.where(np.isnan(x) & np.isnan(y), 0.0, np.abs(x - y)))))
    if (sa.crossing is None) != (sb.crossing is None) or (sa.crossing and sa.crossing[1:] != sb.crossing[1:]):
        return float("inf")
    return max(worst, abs(sa.crossing[0] - sb.crossing[0]) if sa.crossing else 0.0, abs(sa.span - sb.span))


def accuracy(kernels: dict) -> None:
    from heli_cli.montecarlo.runner import StudySettings, scenarios
    from heli_cli.sim.integrate import simulate_rk4

    names = list(kernels)
    print("## Accuracy: max abs difference vs the numpy reference (2 s runs): every recorded signal; step metrics")
    print()
    print("| run | " + " | ".join(f"{n}: signals | {n}: step metrics" for n in names) + " |")
    print("|---|" + "---:|---:|" * len(names))
    runs = []
    for case in ("1", "2", "3"):
        e = experiment(f'case="{case}"', "sim.T=2")
        runs.append((f"Case {case}", e.loop, e.initial_state, e.solver))
    e = experiment('case="1"', "sim.T=2")
    members, _ = scenarios(e, StudySettings(n=4, seed=0, plant_spread=0.2))
    runs += [(f"Case 1 batch member {i} (plant +-20 %)", loop, s0, e.solver) for i, (loop, s0) in enumerate(members)]
    worst, worst_steps = 0.0, 0.0
    for name, loop, s0, solver in runs:
        ref = simulate_rk4(loop, s0, solver)
        cells = []
        for label, (compiled, _) in kernels.items():
            traj = compiled.simulate_compiled(loop, s0, solver)
            d, d_steps = max_differences(traj, ref), step_differences(traj, ref)
            cells.append(f"{d:.2e} | {d_steps:.2e}")
            if label == "new":
                worst, worst_steps = max(worst, d), max(worst_steps, d_steps)
        print(f"| {name} | " + " | ".join(cells) + " |")
    print()
    print(f"new kernel: signals worst {worst:.2e} ({'within' if worst < 1e-9 else 'NOT within'} 1e-9), "
          f"step metrics worst {worst_steps:.2e} ({'within' if worst_steps < 1e-12 else 'NOT within'} 1e-12)")
    print()


def throughput(kernels: dict, sizes, threads: int, reps: int) -> None:
    from heli_cli.metrics.core import compute_metrics
    from heli_cli.montecarlo.runner import StudySettings, scenarios

    e = experiment('case="1"')
    horizon = float(e.solver.grid()[-1])
    names = list(kernels)
    print(f"## Batch throughput: {horizon:g} s Case 1 scenarios (plants within +-20 %), {threads} threads, "
          f"compute_metrics per scenario; median of {reps}, kernels alternating")
    print()
    print("| B | kernel | [scenario-s/s] | new / this (wall) | per round | CPU [ms/scenario] | this / new (CPU) |")
    print("|---:|---|---:|---:|---:|---:|---:|")
    loads_of = {}
    for B in sizes:
        members, _ = scenarios(e, StudySettings(n=B, seed=0, plant_spread=0.2))

        def go(batch):
            t0, c0 = time.perf_counter(), time.process_time()
            n = sum(1 for _ in batch.iter_batch(members, e.solver, threads, lambda i, tr: compute_metrics(tr)))
            assert n == B
            return time.perf_counter() - t0, time.process_time() - c0

        for _, batch in kernels.values():
            go(batch)  # warm: kernels loaded, tables and allocators primed
        walls, cpus = {n: [] for n in names}, {n: [] for n in names}
        loads = [load()]
        for _ in range(reps):
            for name, (_, batch) in kernels.items():
                wall, cpu = go(batch)
                walls[name].append(wall)
                cpus[name].append(cpu)
            loads.append(load())
        loads_of[B] = loads
        w_new, c_new = float(np.median(walls["new"])), float(np.median(cpus["new"]))
        for name in names:
            w, c = float(np.median(walls[name])), float(np.median(cpus[name]))
            ratios = sorted(x / y for x, y in zip(walls[name], walls["new"]))
            print(f"| {B} | {name} | {B * horizon / w:.0f} | {w / w_new:.2f}x | {ratios[0]:.2f}-{ratios[-1]:.2f}x | "
                  f"{c / B * 1e3:.1f} | {c / c_new:.2f}x |")
    print()
    for B, loads in loads_of.items():
        print(f"- B = {B}: load average before and after each round: {'; '.join(loads)}")
    print()
    print("CPU = this process's CPU time (all threads) per scenario: on a machine that other programs load, "
          "the wall figures depend on their share of the cores, the CPU figures much less.")
    print()


def kernel_alone(kernels: dict, reps: int) -> None:
    """One 40 s Case 1 member, rk4_chunk alone on one thread (shared tables made once).

    The new kernel reduces the step metrics itself; the old ones write step rows that numpy reduces afterwards
    (not timed here: see the batch table, which includes them).
    """
    from heli_cli.montecarlo.runner import StudySettings, scenarios
    from heli_cli.sim.batch import _shared_tables
    from heli_cli.sim.step_metrics import reducer_for

    e = experiment('case="1"')
    st = e.solver
    members, _ = scenarios(e, StudySettings(n=2, seed=0, plant_spread=0.2))
    loop, s0 = members[0]
    _, index, path, dist = _shared_tables(members, st)[0]
    grid = st.grid()
    n_steps = (grid.size - 1) * st.log_every

    def make(module):
        p, flags, net = module.pack_loop(loop, st.divergence_threshold)
        sig = np.empty((grid.size + 1, len(module.SIGNAL_COLUMNS)))
        if hasattr(module, "reduce_sample"):
            def last():
                return reducer_for(loop, st.dt).running(), 0
        else:
            steps = np.empty((n_steps, 8))

            def last():
                return (steps,)

        def run():
            s = module.kernel_state(s0, loop.nodes)
            tail = last()
            t0 = time.perf_counter()
            module.rk4_chunk(s, n_steps, st.dt, st.log_every, path, dist, index, p, flags, net, sig, True, *tail)
            return time.perf_counter() - t0

        return run

    runs = {name: make(compiled) for name, (compiled, _) in kernels.items()}
    walls = {name: [] for name in runs}
    before = load()
    for _ in range(3 * reps):
        for name, run in runs.items():
            walls[name].append(run())
    print(f"## Kernel alone: rk4_chunk on one 40 s Case 1 member, one thread ({3 * reps} runs each, alternating)")
    print()
    print("| kernel | min [ms] | median [ms] | per RK4 stage, min [ns] |")
    print("|---|---:|---:|---:|")
    for name, w in walls.items():
        print(f"| {name} | {min(w) * 1e3:.1f} | {np.median(w) * 1e3:.1f} | {min(w) / (4 * n_steps) * 1e9:.0f} |")
    print()
    print(f"load average {before} -> {load()}")
    print()


COMPILE_SNIPPET = """
import sys, time
sys.path.insert(0, {folder!r})
t0 = time.perf_counter()
import {module} as m
sys.path.insert(0, {bench!r})
from bench_kernel import experiment
e = experiment('case="1"', 'sim.T=0.05')
t1 = time.perf_counter()
m.simulate_compiled(e.loop, e.initial_state, e.solver)
print(time.perf_counter() - t1)
"""


def compile_times(folders: dict) -> None:
    print("## First compile (empty NUMBA_CACHE_DIR, one 0.05 s run, in a fresh process)")
    print()
    for label, (folder, module) in folders.items():
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            code = COMPILE_SNIPPET.format(folder=str(folder), module=module, bench=str(Path(__file__).parent))
            out = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True)
            print(f"- {label} kernel: {float(out.stdout.split()[-1]):.2f} s (load average {load()})")
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=5)
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 256])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--old", nargs="*", default=list(OLD_COMMITS))
    parser.add_argument("--no-compile", action="store_true")
    args = parser.parse_args()
    import importlib

    import numba

    kernels, folders = {}, {}
    for commit in args.old:
        folder = old_package_dir(commit)
        sys.path.insert(0, str(folder))
        kernels[commit] = (importlib.import_module(f"{old_package(commit)}.compiled"),
                           importlib.import_module(f"{old_package(commit)}.batch"))
        folders[commit] = (folder, f"{old_package(commit)}.compiled")
    from heli_cli.sim import batch as new_batch
    from heli_cli.sim import compiled as new

    kernels["new"] = (new, new_batch)
    folders["new"] = (ROOT, "heli_cli.sim.compiled")
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    print(f"# Kernel benchmark: {', '.join(args.old)} (old) vs {head.stdout.strip() or 'this tree'} (new)")
    print()
    print(f"- date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} logical cores; Python {platform.python_version()}, numpy {np.__version__}, "
          f"numba {numba.__version__}")
    print(f"- load average at start: {load()}")
    print()
    accuracy(kernels)
    kernel_alone(kernels, args.reps)
    throughput(kernels, args.sizes, args.threads, args.reps)
    if not args.no_compile:
        compile_times(folders)
    print(f"- load average at end: {load()}")


if __name__ == "__main__":
    main()
