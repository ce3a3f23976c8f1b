"""Check the ``mc`` config node and turn it into ``StudySettings``."""

from __future__ import annotations

import math

from heli_cli.errors import ConfigError
from heli_cli.model.plant import PlantParams
from heli_cli.montecarlo import sampling
from heli_cli.montecarlo.runner import (BAND_POINTS, BAND_SCENARIOS, BAND_SIGNALS, CHUNK_SCENARIOS,
                                        MEMORY_PER_SCENARIO, WORST_METRICS, StudySettings)

#: Largest study accepted in one run (the scenario index and counts stay exact far beyond).
MAX_SCENARIOS = 1_000_000_000
#: Memory a study needs whatever its n [bytes]: interpreter and libraries, one chunk of rows and loops.
BASE_MEMORY = 400 * 2**20
#: Per scenario of a chunk in flight [bytes]: its loop objects, metrics dict and table row.
CHUNK_MEMORY_PER_SCENARIO = 8 * 2**10


def memory_estimate(n: int) -> int:
    """Peak memory of a streamed study of n scenarios [bytes] (see runner.MEMORY_PER_SCENARIO)."""
    bands = min(n, BAND_SCENARIOS) * BAND_POINTS * 2 * len(BAND_SIGNALS) * 4
    return BASE_MEMORY + min(n, CHUNK_SCENARIOS) * CHUNK_MEMORY_PER_SCENARIO + bands + n * MEMORY_PER_SCENARIO


def available_memory() -> int | None:
    """MemAvailable of /proc/meminfo [bytes]; None where that is unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _check_memory(n: int) -> None:
    need, have = memory_estimate(n), available_memory()
    if have is not None and need > have:
        raise ConfigError("mc.n", f"{n} scenarios need about {need / 2**30:.1f} GiB of memory "
                                  f"({MEMORY_PER_SCENARIO} B per scenario plus {BASE_MEMORY // 2**20} MiB), "
                                  f"{have / 2**30:.1f} GiB available: use a smaller mc.n")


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
    _check_memory(n)
    if experiment.solver.method != "rk4":
        raise ConfigError("sim.integrator", f"Monte Carlo (mc.n > 0) runs the compiled RK4: must be rk4, got {experiment.solver.method}")
    can_scale, can_phase = sampling.randomisable(experiment.loop.disturbance)
    if spreads["disturbance_amplitude_spread"] > 0 and not can_scale:
        raise ConfigError("mc.disturbance_amplitude_spread", "needs a disturbance with an amplitude: paper, pulse or noise")
    if cfg.disturbance_phase and not can_phase:
        raise ConfigError("mc.disturbance_phase", "needs a disturbance with a phase: paper or noise")
    settings = StudySettings(n=n, seed=int(cfg.seed), plant_spread=spreads["plant_spread"], parameters=names,
                             disturbance_amplitude_spread=spreads["disturbance_amplitude_spread"],
                             disturbance_phase=bool(cfg.disturbance_phase), threads=threads or None,
                             worst_by=str(cfg.worst_by))
    if not settings.varied():  # n copies of one run: its statistics and interval would describe nothing
        raise ConfigError("mc.n", f"{n} scenarios would all be the same run: nothing varies; set mc.plant_spread "
                                  "(e.g. 0.2), mc.disturbance_amplitude_spread or mc.disturbance_phase=true, or use mc=robust")
    return settings
