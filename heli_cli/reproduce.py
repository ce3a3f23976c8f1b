"""Rerun a recorded run from its ``.hydra/config.yaml`` snapshot and compare it bit for bit."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class Comparison:
    """Outcome of ``verify_run``: ``differences`` is empty when everything matched exactly."""

    run_dir: Path
    config_hash_matches: bool
    differences: list[str]

    @property
    def matches(self) -> bool:
        return self.config_hash_matches and not self.differences


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def verify_run(run_dir: Path) -> Comparison:
    """Simulate the snapshot again; compare metrics and every time-series column exactly."""
    import pandas as pd
    from omegaconf import OmegaConf

    from heli_cli.job import config_hash, simulate_config
    from heli_cli.sinks.files import read_json

    cfg = OmegaConf.load(run_dir / ".hydra" / "config.yaml")
    recorded = read_json(run_dir / "metrics.json")
    hash_ok = recorded.get("provenance", {}).get("config_hash") == config_hash(cfg)
    _, traj, metrics = simulate_config(cfg)
    differences = [f"metric {k}: recorded {recorded['metrics'].get(k)!r}, now {v!r}"
                   for k, v in metrics.items() if not _same(recorded["metrics"].get(k), v)]
    series = run_dir / "timeseries.parquet"
    if series.exists():
        old, new = pd.read_parquet(series), traj.to_pandas()
        if list(old.columns) != list(new.columns) or len(old) != len(new):
            differences.append(f"timeseries shape: recorded {old.shape}, now {new.shape}")
        else:
            for col in new.columns:
                a, b = old[col].to_numpy(), new[col].to_numpy()
                if not np.array_equal(a, b, equal_nan=True):
                    differences.append(f"timeseries {col}: max |difference| {np.nanmax(np.abs(a - b)):.3g}")
    return Comparison(run_dir, hash_ok, differences)
