"""Cost of the Rerun recording of a 40 s run (Case 1), at log_every=10 and log_every=1.

    python benchmarks/bench_rerun_recording.py [T]

Prints the simulation's wall time, then the recording's: the first write in a
process (includes rerun's lazy imports) and the median of later writes, in ms,
with the file size. ``import rerun`` itself is timed in a fresh interpreter.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def compose(*overrides):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from heli_cli.launch import task as hydra_app  # noqa: F401
    from heli_cli.config.schema import register

    register()
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
        return hydra_compose(config_name="config", overrides=list(overrides))


def main(T: float = 40.0) -> None:
    from heli_cli.launch.job import simulate_config
    from heli_cli.sinks.files import write_parquet

    out = subprocess.run([sys.executable, "-c", "import time; t=time.perf_counter(); import rerun, rerun.blueprint; "
                          "print((time.perf_counter()-t)*1e3)"], capture_output=True, text=True)
    print(f"import rerun (fresh interpreter): {float(out.stdout.strip()):.0f} ms")
    for log_every in (10, 1):
        overrides = ['case="1"', f"sim.T={T}", f"sim.log_every={log_every}"]
        cfg = compose(*overrides)
        started = time.perf_counter()
        _, traj, metrics = simulate_config(cfg)
        sim_s = time.perf_counter() - started
        with tempfile.TemporaryDirectory() as tmp:
            started = time.perf_counter()
            write_parquet(Path(tmp) / "timeseries.parquet", traj.to_pandas())
            parquet_ms = (time.perf_counter() - started) * 1e3
            from heli_cli.sinks.rerun_sink import write_run_recording

            costs = []
            for k in range(6):
                run_dir = Path(tmp) / str(k)
                started = time.perf_counter()
                path = write_run_recording(cfg, run_dir, traj, overrides, metrics)
                costs.append((time.perf_counter() - started) * 1e3)
            size = path.stat().st_size / 1e6
        later = statistics.median(costs[1:])
        print(f"log_every={log_every}: {traj.t.size} samples; simulation {sim_s:.2f} s; parquet {parquet_ms:.0f} ms; "
              f"recording first {costs[0]:.0f} ms, then median {later:.0f} ms ({size:.1f} MB); "
              f"recording/simulation {later / (sim_s * 1e3):.1%} (first {costs[0] / (sim_s * 1e3):.1%})")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 40.0)
