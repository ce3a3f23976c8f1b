"""The compiled kernel against main's at 84a77c8, side by side in one run: `python benchmarks/bench_kernel.py`.

Options: `--reps N` (repetitions per kernel and B, default 5), `--sizes 64 256`,
`--threads 2`, `--no-compile` (skip the first-compile timing).

The old kernel is main's ``heli_cli/sim/compiled.py`` and ``batch.py`` at
84a77c8 (``git show``), written once into a package of its own in the temp
folder (its numba cache lives there) with only its self-imports renamed.
Both run the same B 40 s Case 1 scenarios (plants within +-20 %, as
benchmarks/run.py's batch table) through their ``iter_batch`` on the same
threads, metrics computed per scenario; old and new alternate, repetition
by repetition, and the medians are reported. The machine is shared: the
load average is printed before and after every repetition pair.
Accuracy: every recorded signal of a short (2 s) run of every paper case and
of 4 batch members, both kernels against the numpy reference
``integrate.simulate_rk4``.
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

OLD_COMMIT = "84a77c8"
OLD_PACKAGE = f"heli_kernel_{OLD_COMMIT}"
ROOT = Path(__file__).resolve().parent.parent


#: Renames applied to the old files: their own module, and modules that moved since (same contents)
OLD_RENAMES = (("heli_cli.sim.compiled", f"{OLD_PACKAGE}.compiled"),
               ("heli_cli.metrics.steps", "heli_cli.sim.step_metrics"))


def old_package_dir() -> Path:
    """The folder holding the old kernel's package (rewritten only when its text changes: numba caches by mtime)."""
    folder = Path(tempfile.gettempdir()) / f"heli-bench-kernel-{OLD_COMMIT}"
    pkg = folder / OLD_PACKAGE
    pkg.mkdir(parents=True, exist_ok=True)
    files = {"__init__.py": '"""heli\'s kernel at main 84a77c8, for benchmarks/bench_kernel.py."""\n'}
    for name in ("compiled", "batch"):
        src = subprocess.run(["git", "-C", str(ROOT), "show", f"{OLD_COMMIT}:heli_cli/sim/{name}.py"],
                             check=True, capture_output=True, text=True).stdout
        for a, b in OLD_RENAMES:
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


def accuracy(old, new) -> None:
    from heli_cli.montecarlo.runner import StudySettings, scenarios
    from heli_cli.sim.integrate import simulate_rk4

    print("## Accuracy: max abs difference of every recorded signal vs the numpy reference (2 s runs)")
    print()
    print("| run | old kernel | new kernel |")
    print("|---|---:|---:|")
    runs = []
    for case in ("1", "2", "3"):
        e = experiment(f'case="{case}"', "sim.T=2")
        runs.append((f"Case {case}", e.loop, e.initial_state, e.solver))
    e = experiment('case="1"', "sim.T=2")
    members, _ = scenarios(e, StudySettings(n=4, seed=0, plant_spread=0.2))
    runs += [(f"Case 1 batch member {i} (plant +-20 %)", loop, s0, e.solver) for i, (loop, s0) in enumerate(members)]
    worst = 0.0
    for name, loop, s0, solver in runs:
        ref = simulate_rk4(loop, s0, solver)
        d_old = max_differences(old.simulate_compiled(loop, s0, solver), ref)
        d_new = max_differences(new.simulate_compiled(loop, s0, solver), ref)
        worst = max(worst, d_new)
        print(f"| {name} | {d_old:.2e} | {d_new:.2e} |")
    print()
    print(f"new kernel: worst {worst:.2e} ({'within' if worst < 1e-9 else 'NOT within'} 1e-9)")
    print()


def throughput(old_batch, new_batch, sizes, threads: int, reps: int) -> None:
    from heli_cli.metrics.core import compute_metrics
    from heli_cli.montecarlo.runner import StudySettings, scenarios

    e = experiment('case="1"')
    horizon = float(e.solver.grid()[-1])
    print(f"## Batch throughput: {horizon:g} s Case 1 scenarios (plants within +-20 %), {threads} threads, "
          f"metrics per scenario; median of {reps}, old and new alternating")
    print()
    rows = []
    for B in sizes:
        members, _ = scenarios(e, StudySettings(n=B, seed=0, plant_spread=0.2))

        def go(module):
            t0, c0 = time.perf_counter(), time.process_time()
            n = sum(1 for _ in module.iter_batch(members, e.solver, threads, lambda i, tr: compute_metrics(tr)))
            assert n == B
            return time.perf_counter() - t0, time.process_time() - c0

        go(old_batch), go(new_batch)  # warm: kernels loaded, tables and allocators primed
        walls, cpus = {"old": [], "new": []}, {"old": [], "new": []}
        loads = [load()]
        for _ in range(reps):
            for name, module in (("old", old_batch), ("new", new_batch)):
                wall, cpu = go(module)
                walls[name].append(wall)
                cpus[name].append(cpu)
            loads.append(load())
        w_old, w_new = float(np.median(walls["old"])), float(np.median(walls["new"]))
        c_old, c_new = float(np.median(cpus["old"])), float(np.median(cpus["new"]))
        rows.append(f"| {B} | {B * horizon / w_old:.0f} | {B * horizon / w_new:.0f} | {w_old / w_new:.2f}x | "
                    f"{c_old / B * 1e3:.1f} | {c_new / B * 1e3:.1f} | {c_old / c_new:.2f}x | {'; '.join(loads)} |")
        ratios = sorted(o / n for o, n in zip(walls["old"], walls["new"]))
        rows.append(f"|  | walls {', '.join(f'{w:.2f}' for w in walls['old'])} s | walls "
                    f"{', '.join(f'{w:.2f}' for w in walls['new'])} s | per pair {ratios[0]:.2f}-{ratios[-1]:.2f}x "
                    "| | | | |")
    print("| B | old [scenario-s/s] | new [scenario-s/s] | new / old (wall) | old CPU [ms/scenario] | "
          "new CPU [ms/scenario] | old / new (CPU) | load average before and after each pair |")
    print("|---:|---:|---:|---:|---:|---:|---:|---|")
    print("\n".join(rows))
    print()
    print("CPU = this process's CPU time (all threads) per scenario: on a machine that other programs load, "
          "the wall figures depend on their share of the cores, the CPU figures much less.")
    print()


def kernel_alone(old, new, reps: int) -> None:
    """One 40 s Case 1 member, rk4_chunk alone on one thread (shared tables made once)."""
    from heli_cli.montecarlo.runner import StudySettings, scenarios
    from heli_cli.sim.batch import _shared_tables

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
        steps = np.empty((n_steps, 8))

        def run():
            s = module.kernel_state(s0, loop.nodes)
            t0 = time.perf_counter()
            module.rk4_chunk(s, n_steps, st.dt, st.log_every, path, dist, index, p, flags, net, sig, True, steps)
            return time.perf_counter() - t0

        return run

    runs = {"old": make(old), "new": make(new)}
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
    print(f"old / new: {min(walls['old']) / min(walls['new']):.2f}x (min), "
          f"{np.median(walls['old']) / np.median(walls['new']):.2f}x (median); load average {before} -> {load()}")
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


def compile_times(folder: Path) -> None:
    print("## First compile (empty NUMBA_CACHE_DIR, one 0.05 s run, in a fresh process)")
    print()
    for label, module in (("old", f"{OLD_PACKAGE}.compiled"), ("new", "heli_cli.sim.compiled")):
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
    parser.add_argument("--no-compile", action="store_true")
    args = parser.parse_args()
    import importlib

    import numba

    folder = old_package_dir()
    sys.path.insert(0, str(folder))
    old = importlib.import_module(f"{OLD_PACKAGE}.compiled")
    old_batch = importlib.import_module(f"{OLD_PACKAGE}.batch")
    from heli_cli.sim import batch as new_batch
    from heli_cli.sim import compiled as new

    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    print(f"# Kernel benchmark: {OLD_COMMIT} (old) vs {head.stdout.strip() or 'this tree'} (new)")
    print()
    print(f"- date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} logical cores; Python {platform.python_version()}, numpy {np.__version__}, "
          f"numba {numba.__version__}")
    print(f"- load average at start: {load()}")
    print()
    accuracy(old, new)
    kernel_alone(old, new, args.reps)
    throughput(old_batch, new_batch, args.sizes, args.threads, args.reps)
    if not args.no_compile:
        compile_times(folder)
    print(f"- load average at end: {load()}")


if __name__ == "__main__":
    main()
