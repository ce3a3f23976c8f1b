"""Cost of checking every job of a sweep before it starts, against one Hydra composition per job.

    python benchmarks/bench_sweep_check.py [--jobs 1000]

Side by side in one process: (a) ``heli_cli.config.compose.check_overrides`` on a
sweep of ``--jobs`` combinations (gains x RBF seeds x disturbance scale, one set
of config-group choices), i.e. what ``heli run -m`` does before the first job
starts, and (b) ``hydra.compose`` + ``build_experiment`` per job, for a sample of
the same jobs (what the check cost before: Hydra composes the whole defaults list
every time). Prints milliseconds per job for each and their ratio.
"""

from __future__ import annotations

import argparse
import platform
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=1000)
    parser.add_argument("--sample", type=int, default=30, help="jobs composed the slow way")
    args = parser.parse_args()

    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from heli_cli.config.build import build_experiment
    from heli_cli.config.compose import check_overrides
    from heli_cli.overrides import split_jobs
    from heli_cli.config.schema import register

    seeds = max(args.jobs // 20, 1)
    overrides = ["controller.c1=[5,15],[10,15],[20,15],[10,7.5]", f"controller.rbf.seed=range(0,{seeds})",
                 "disturbance.scale=0.5,1,1.5,2,2.5"]
    combos = split_jobs(overrides)
    check_overrides(["-m", 'case="1"'])  # imports and the first composition, outside the timing

    start = time.perf_counter()
    check_overrides(["-m", *overrides])
    fast = (time.perf_counter() - start) / len(combos)

    register()
    GlobalHydra.instance().clear()
    sample = combos[:: max(len(combos) // args.sample, 1)][: args.sample]
    with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
        start = time.perf_counter()
        for combo in sample:
            build_experiment(compose(config_name="config", overrides=combo))
        slow = (time.perf_counter() - start) / len(sample)
    GlobalHydra.instance().clear()

    print(f"machine: {platform.node()} ({platform.machine()}, Python {platform.python_version()})")
    print(f"{len(combos)} jobs checked by heli run -m: {fast * 1e3:.2f} ms per job ({fast * len(combos):.2f} s in all)")
    print(f"hydra.compose + build per job ({len(sample)} sampled): {slow * 1e3:.2f} ms per job")
    print(f"ratio (Hydra per job / heli's check): {slow / fast:.1f}x")


if __name__ == "__main__":
    main()
