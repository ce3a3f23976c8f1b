"""Test records: heli's plant in closed loop (PD plus multisines), encoder counts and noise, as a lab records it."""

from __future__ import annotations

from functools import lru_cache

from heli_cli.identify.experiment import closed_loop_records
from heli_cli.identify.record import check_record
from heli_cli.model.plant import PlantParams

#: Short records: 10 s at a 10 ms sample time (1001 samples), the paper's plant (Table 1).
DURATION_S, SAMPLE_TIME_S = 10.0, 0.01


@lru_cache(maxsize=None)
def frames(plant: PlantParams = PlantParams(), seeds=(1, 2), limits_v=(24.0, 24.0)):
    """One DataFrame per seed (simulated together): the identification record, then the validation record."""
    return tuple(closed_loop_records(plant, seeds, duration=DURATION_S, sample_time=SAMPLE_TIME_S, substeps=2,
                                     limits_v=limits_v))


def records(plant: PlantParams = PlantParams(), seeds=(1, 2), limits_v=(24.0, 24.0)):
    return tuple(check_record(f, f"seed{s}.csv") for f, s in zip(frames(plant, seeds, limits_v), seeds))
