"""Check the ``mc`` config node and turn it into ``StudySettings``."""

from __future__ import annotations

import math

from heli_cli.config.build import ConfigError
from heli_cli.model.plant import PlantParams
from heli_cli.montecarlo import sampling
from heli_cli.montecarlo.runner import WORST_METRICS, StudySettings

#: Largest study accepted in one run.
MAX_SCENARIOS = 10_000_000


def build_study(cfg, experiment) -> StudySettings | None:
    """None when ``mc.n == 0`` (a single run); raise ConfigError naming the key on a bad value."""
    n = int(cfg.n)
    if not 0 <= n <= MAX_SCENARIOS:
        raise ConfigError("mc.n", f"must be in 0..{MAX_SCENARIOS} (0 = no Monte Carlo), got {n}")
    spreads = {}
    for key in ("plant_spread", "disturbance_amplitude_spread"):
        v = float(cfg[key])
        if not (0.0 <= v < 1.0) or math.isnan(v):
            raise ConfigError(f"mc.{key}", f"must be in [0, 1) (relative, 0.2 = +-20 %), got {cfg[key]}")
        spreads[key] = v
    names = tuple(str(p) for p in cfg.parameters)
    for name in names:
        if name not in PlantParams.names():
            raise ConfigError("mc.parameters", f"must be names of plant parameters ({', '.join(PlantParams.names())}), got {name!r}")
    if cfg.worst_by not in WORST_METRICS:
        raise ConfigError("mc.worst_by", f"must be one of {', '.join(WORST_METRICS)}, got {cfg.worst_by!r}")
    threads = int(cfg.threads)
    if threads < 0:
        raise ConfigError("mc.threads", f"must be >= 0 (0 = every core), got {threads}")
    if n == 0:
        return None
    if experiment.solver.method != "rk4":
        raise ConfigError("sim.integrator", f"Monte Carlo (mc.n > 0) runs the compiled RK4: must be rk4, got {experiment.solver.method}")
    can_scale, can_phase = sampling.randomisable(experiment.loop.disturbance)
    if spreads["disturbance_amplitude_spread"] > 0 and not can_scale:
        raise ConfigError("mc.disturbance_amplitude_spread", "needs a disturbance with an amplitude: paper, pulse or noise")
    if cfg.disturbance_phase and not can_phase:
        raise ConfigError("mc.disturbance_phase", "needs a disturbance with a phase: paper or noise")
    return StudySettings(n=n, seed=int(cfg.seed), plant_spread=spreads["plant_spread"], parameters=names,
                         disturbance_amplitude_spread=spreads["disturbance_amplitude_spread"],
                         disturbance_phase=bool(cfg.disturbance_phase), threads=threads or None,
                         worst_by=str(cfg.worst_by))
