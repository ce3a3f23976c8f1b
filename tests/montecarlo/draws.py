"""The reference draw of a Monte Carlo study: all n scenarios' random numbers at once, as numpy draws them.

``sampling.draw_rows`` must give its rows bit for bit (tests/montecarlo/test_mc_streaming.py).
"""

import numpy as np

from heli_cli.montecarlo.sampling import DEFAULT_PARAMETERS, Draws


def draw(n: int, seed: int, parameters=DEFAULT_PARAMETERS, plant_spread: float = 0.0,
         amplitude_spread: float = 0.0, random_phase: bool = False) -> Draws:
    """All random numbers of a study of n scenarios."""
    plant_rng, dist_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    plant = plant_rng.uniform(1.0 - plant_spread, 1.0 + plant_spread, size=(n, len(parameters)))
    amplitude = dist_rng.uniform(1.0 - amplitude_spread, 1.0 + amplitude_spread, size=(n, 2))
    phases = dist_rng.uniform(0.0, 2.0 * np.pi, size=(n, 2)) if random_phase else None
    if plant_spread == 0.0:
        plant = np.ones_like(plant)  # exactly the nominal plant
    if amplitude_spread == 0.0:
        amplitude = np.ones_like(amplitude)
    return Draws(tuple(parameters), plant, amplitude, phases)
