"""One run: config -> experiment -> Trajectory -> metrics -> run folder.

``execute`` is pure apart from the files it writes into ``run_dir`` (through
``sinks``); the Hydra entry point and the CLI are thin layers over it.
"""

from __future__ import annotations

import hashlib
import platform
import subprocess
import time
import traceback
from pathlib import Path

from omegaconf import OmegaConf

import heli_cli
from heli_cli.sinks.files import write_json, write_parquet


def config_hash(cfg) -> str:
    """sha256 of the resolved job config (without the ``hydra`` node), first 16 hex digits."""
    text = OmegaConf.to_yaml(cfg, resolve=True, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(heli_cli.__file__).parent,
                             capture_output=True, text=True, timeout=5)
        return out.stdout.strip() or None if out.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def provenance(cfg) -> dict:
    import hydra
    import numpy
    import scipy

    seeds = {"rbf": int(cfg.controller.rbf.seed)}
    if "seed" in cfg.disturbance:
        seeds["disturbance"] = int(cfg.disturbance.seed)
    return {
        "config_hash": config_hash(cfg), "seeds": seeds, "heli_version": heli_cli.__version__,
        "git_commit": _git_commit(), "python": platform.python_version(),
        "numpy": numpy.__version__, "scipy": scipy.__version__, "hydra": hydra.__version__,
    }


def simulate_config(cfg, progress=None):
    """Build and simulate one config; returns (experiment, trajectory, metrics)."""
    from heli_cli.config.build import build_experiment
    from heli_cli.metrics.core import compute_metrics
    from heli_cli.sim.integrate import simulate

    experiment = build_experiment(cfg)
    traj = simulate(experiment.loop, experiment.initial_state, experiment.solver, progress)
    return experiment, traj, compute_metrics(traj, experiment.settle_window, experiment.settle_tol)


def execute(cfg, run_dir: Path, overrides: list[str], progress=None) -> dict:
    """Run one job and write its folder; an exception becomes status ``error``.

    ``metrics.json`` is written last, so its presence marks a finished job.
    """
    started = time.perf_counter()
    payload = {"status": "error", "error": None, "message": "", "overrides": list(overrides), "metrics": {}}
    try:
        payload["provenance"] = provenance(cfg)
        if "mc" in cfg and int(cfg.mc.n) > 0:
            return _execute_study(cfg, run_dir, payload, started)
        _, traj, metrics = simulate_config(cfg, progress)
        status, message = traj.status, traj.message
        frame = traj.to_pandas() if cfg.output.timeseries else None
        del traj  # a long run's signals then exist once while the Parquet file is written
        if frame is not None:
            write_parquet(run_dir / "timeseries.parquet", frame)
        payload.update(status=status, message=message, metrics=metrics)
    except Exception as exc:  # a failing job is a result of the sweep, not its end
        payload["error"] = f"{type(exc).__name__}: {exc}"
        payload["traceback"] = traceback.format_exc()
    payload["wall_time_s"] = time.perf_counter() - started
    write_json(run_dir / "metrics.json", payload)
    return payload


def _execute_study(cfg, run_dir: Path, payload: dict, started: float) -> dict:
    """The Monte Carlo branch of ``execute``: mc_metrics.parquet, mc_summary.json, then metrics.json.

    ``metrics`` of metrics.json holds the summary flattened (``rmse_z1_1_median``,
    ``left_envelope_probability``, ...); ``mc`` holds it nested.
    """
    from heli_cli.config.build import build_experiment
    from heli_cli.montecarlo import runner
    from heli_cli.montecarlo.settings import build_study
    from heli_cli.sinks.mc_report import study_progress, write_study

    try:
        experiment = build_experiment(cfg)
        settings = build_study(cfg.mc, experiment)
        with study_progress(settings.n) as progress:
            result = runner.run(experiment, settings, progress)
        write_study(run_dir, result.rows, result.summary)
        if cfg.output.timeseries:
            write_parquet(run_dir / "mc_worst_timeseries.parquet", result.worst_trajectory.to_pandas())
        flat = {"status": "ok", "t_end": float(experiment.solver.horizon)}
        for key, value in result.summary.items():
            if isinstance(value, dict) and key != "status_counts":
                flat.update({f"{key}_{k}": v for k, v in value.items() if not isinstance(v, (dict, list))})
        payload.update(status="ok", metrics=flat, mc=result.summary)
    except Exception as exc:  # a failing job is a result of the sweep, not its end
        payload["error"] = f"{type(exc).__name__}: {exc}"
        payload["traceback"] = traceback.format_exc()
    payload["wall_time_s"] = time.perf_counter() - started
    write_json(run_dir / "metrics.json", payload)
    return payload
