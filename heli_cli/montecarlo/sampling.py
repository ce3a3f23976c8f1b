"""Draw the scenarios of a Monte Carlo study from a recorded seed.

Each selected Table 1 parameter of the simulated plant is multiplied by a factor
drawn uniformly in ``[1 - spread, 1 + spread]`` (relative spread, signs kept);
optionally each axis' disturbance amplitude likewise, and its phase uniformly
in ``[0, 2 pi)``. The controller is not touched: its nominal model stays the
unperturbed plant, so every sampled plant meets the controller with
``DeltaN != 0``, which is what the study measures.

Plant and disturbance draws come from two independent streams of one
``SeedSequence``: switching the disturbance options on does not change the
plants drawn for a given seed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from heli_cli.model.plant import PlantParams
from heli_cli.scenario.disturbance import Pulse, ShapeDisturbance
from heli_cli.scenario.signals import Sinusoid, SumOfSinusoids

#: Parameters perturbed by default: Table 1 without g_o (gravity is not a plant uncertainty;
#: M_o and l_o already vary the gravity torque M_o g_o l_o).
DEFAULT_PARAMETERS = tuple(n for n in PlantParams.names() if n != "g_o")


@dataclass(frozen=True)
class Draws:
    """Factors of one study: plant (n, len(parameters)), disturbance amplitude (n, 2), phase (n, 2) [rad] or None."""

    parameters: tuple[str, ...]
    plant_factors: np.ndarray
    amplitude_factors: np.ndarray
    phases: np.ndarray | None


def draw_rows(n: int, seed: int, start: int, stop: int, parameters=DEFAULT_PARAMETERS, plant_spread: float = 0.0,
              amplitude_spread: float = 0.0, random_phase: bool = False) -> Draws:
    """Rows ``start:stop`` of a study's n draws, bit for bit the rows of drawing all n at once from the two
    streams (``default_rng`` of each), without drawing the others.

    Every uniform double takes one 64-bit output of PCG64 (numpy's default), so the
    streams are advanced past the rows before ``start``: plant factors are row-major
    (n, len(parameters)); the disturbance stream holds all n amplitude pairs, then
    all n phase pairs.
    """
    plant_seed, dist_seed = np.random.SeedSequence(seed).spawn(2)
    rows, p = stop - start, len(parameters)

    def stream(seed_seq, skip):
        bits = np.random.PCG64(seed_seq)
        bits.advance(skip)
        return np.random.Generator(bits)

    plant = stream(plant_seed, start * p).uniform(1.0 - plant_spread, 1.0 + plant_spread, size=(rows, p))
    amplitude = stream(dist_seed, 2 * start).uniform(1.0 - amplitude_spread, 1.0 + amplitude_spread, size=(rows, 2))
    phases = stream(dist_seed, 2 * n + 2 * start).uniform(0.0, 2.0 * np.pi, size=(rows, 2)) if random_phase else None
    if plant_spread == 0.0:
        plant = np.ones_like(plant)  # exactly the nominal plant
    if amplitude_spread == 0.0:
        amplitude = np.ones_like(amplitude)
    return Draws(tuple(parameters), plant, amplitude, phases)


def perturbed_plant(nominal: PlantParams, parameters, factors: np.ndarray) -> PlantParams:
    """The nominal plant with each named parameter multiplied by its factor."""
    return replace(nominal, **{name: getattr(nominal, name) * float(f) for name, f in zip(parameters, factors)})


def randomisable(disturbance) -> tuple[bool, bool]:
    """(amplitude can be scaled, phase can be drawn) for a disturbance object."""
    if isinstance(disturbance, ShapeDisturbance) and isinstance(disturbance.shape, (Sinusoid, SumOfSinusoids)):
        return True, True
    return isinstance(disturbance, Pulse), False


def perturbed_disturbance(disturbance, amplitude_factor: np.ndarray, phase: np.ndarray | None):
    """The disturbance with its amplitude scaled per axis and, if given, its phase(s) set [rad].

    A sum of sinusoids (``noise``) gets every component's phase shifted by the drawn phase.
    """
    if isinstance(disturbance, Pulse):
        return replace(disturbance, amplitude=disturbance.amplitude * amplitude_factor)
    shape = disturbance.shape
    if not isinstance(shape, (Sinusoid, SumOfSinusoids)):
        return disturbance
    new_phase = shape.phase if phase is None else (phase if isinstance(shape, Sinusoid) else shape.phase + phase)
    return replace(disturbance, shape=replace(shape, amplitude=shape.amplitude * amplitude_factor, phase=new_phase))
