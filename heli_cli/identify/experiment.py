"""A simulated identification experiment: the plant in closed loop under a PD plus a multisine, measured by encoders.

What a lab does to identify its rig, on heli's plant (1)-(4): a digital
controller at ``sample_time`` holds the helicopter near a multisine reference
with a PD on the nominal model's inverse (``u = M^-1 (kp e - kd y' - N)``, the
rates from a backward difference of the readings), a multisine voltage is added
to excite the plant beyond what the loop lets through, the input is held
between samples and saturated, and the encoders read whole counts plus noise.
The result is a record as ``heli identify`` reads it (``record.COLUMNS``).
"""

from __future__ import annotations

import numpy as np

from heli_cli.identify.fit import rk4_held_step
from heli_cli.model.plant import PlantParams, drift, input_matrix, saturate
from heli_cli.model.sensors import quantise

#: Frequencies of the multisines [Hz]: a decade and a half around the closed loop's bandwidth.
FREQUENCIES_HZ = (0.1, 0.17, 0.29, 0.5, 0.83, 1.4, 2.3, 3.9)


def multisine(t: np.ndarray, amplitude: float, rng: np.random.Generator) -> np.ndarray:
    """Sum of ``FREQUENCIES_HZ`` with random phases, scaled so its peak is ``amplitude`` (at t)."""
    phases = rng.uniform(0, 2 * np.pi, len(FREQUENCIES_HZ))
    signal = np.sin(2 * np.pi * np.outer(t, FREQUENCIES_HZ) + phases).sum(axis=1)
    return amplitude * signal / np.abs(signal).max()


def closed_loop_record(plant: PlantParams = PlantParams(), seed: int = 0, **settings):
    """One record of the experiment (``closed_loop_records`` with one seed)."""
    return closed_loop_records(plant, (seed,), **settings)[0]


def closed_loop_records(plant: PlantParams = PlantParams(), seeds=(0,), duration: float = 20.0,
                        sample_time: float = 0.01, substeps: int = 4, kp: float = 16.0, kd: float = 6.0,
                        reference_rad=(0.3, 0.6), excitation_v=(1.0, 1.0), limits_v=(24.0, 24.0),
                        counts=(4096, 8192), noise_rad=(0.0015, 0.0008)) -> list:
    """One record (DataFrame: t [s], pitch, yaw [rad], u_pitch, u_yaw [V]) of ``duration`` s per seed, simulated
    together.

    ``kp`` [1/s^2], ``kd`` [1/s]: the PD's gains on the angle error per unit of acceleration (both axes);
    ``reference_rad``, ``excitation_v``: peak of each axis's reference multisine and voltage multisine;
    ``counts`` [counts/rev] and ``noise_rad`` (std) the encoders; a seed sets its record's phases and noise.
    """
    import pandas as pd

    rngs = [np.random.default_rng(seed) for seed in seeds]
    r = len(rngs)
    n = int(round(duration / sample_time)) + 1
    t = np.arange(n) * sample_time
    reference = np.stack([np.column_stack([multisine(t, a, rng) for a in reference_rad]) for rng in rngs], axis=1)
    excitation = np.stack([np.column_stack([multisine(t, a, rng) for a in excitation_v]) for rng in rngs], axis=1)
    resolution = 2 * np.pi / np.asarray(counts, dtype=float)
    low, high = -np.asarray(limits_v, float), np.asarray(limits_v, float)
    x1, x2 = np.zeros((r, 2)), np.zeros((r, 2))
    h = sample_time / substeps
    measured, applied = np.empty((n, r, 2)), np.empty((n, r, 2))
    previous = None
    for k in range(n):
        noise = np.stack([rng.normal(0.0, noise_rad) for rng in rngs])
        y = quantise(x1 + noise, resolution)
        rate = np.zeros((r, 2)) if previous is None else (y - previous) / sample_time
        previous = y
        v = kp * (reference[k] - y) - kd * rate
        u0 = np.linalg.solve(input_matrix(plant, y), (v - drift(plant, y, rate))[..., None])[..., 0] + excitation[k]
        u = saturate(u0, low, high)
        measured[k], applied[k] = y, u
        for _ in range(substeps):  # RK4 with the input held
            x1, x2 = rk4_held_step(plant, x1, x2, u, h)
    return [pd.DataFrame({"t": t, "pitch": measured[:, i, 0], "yaw": measured[:, i, 1],
                          "u_pitch": applied[:, i, 0], "u_yaw": applied[:, i, 1]}) for i in range(r)]
