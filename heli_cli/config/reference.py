"""The ``reference`` group: x_d(t) [rad] of each kind, plus the smooth steps and ramps any kind adds."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from heli_cli.config.kinds import kind, kind_of
from heli_cli.config.shapes import SinusoidConfig, sinusoid, two
from heli_cli.config.values import finite, pair, positive
from heli_cli.errors import ConfigError
from heli_cli.scenario.reference import Reference
from heli_cli.scenario.signals import Constant, SmoothRamp, SmoothStep, SumOfSinusoids, SumShape


@dataclass
class StepTermConfig:
    """A C^2 (quintic) step of ``height`` [rad, per axis] over [start, start + duration] [s]."""

    height: list[float] = two(0.0, 0.0)
    start: float = 0.0
    duration: float = 1.0


@dataclass
class RampTermConfig:
    """A C^2 ramp: rate [rad/s, per axis] held from ``start`` for ``duration`` [s], reached and left
    smoothly over ``rise`` [s] each; the reference moves by rate * duration in all."""

    rate: list[float] = two(0.0, 0.0)
    start: float = 0.0
    duration: float = 1.0
    rise: float = 0.5


@dataclass
class ReferenceTerms:
    """Terms every reference option adds to its own shape: smooth ``steps`` and ``ramps``."""

    steps: list[StepTermConfig] = field(default_factory=list)
    ramps: list[RampTermConfig] = field(default_factory=list)


@dataclass
class ReferenceOption(ReferenceTerms):
    """The type of ``reference``: every reference kind extends it."""


@dataclass
class ConstantConfig:
    kind: str = "constant"
    value: list[float] = two(0.3, 0.5)


@dataclass
class SmoothStepConfig:
    kind: str = "smooth_step"
    start: list[float] = two(0.0, 0.0)
    end: list[float] = two(0.5, 0.8)
    t0: float = 1.0
    duration: float = 2.0


@dataclass
class SineComponentConfig:
    amplitude: list[float] = two(0.0, 0.0)
    omega: list[float] = two(1.0, 1.0)
    phase: list[float] = two(0.0, 0.0)


@dataclass
class MultisineConfig:
    kind: str = "multisine"
    offset: list[float] = two(0.0, 0.0)
    components: list[SineComponentConfig] = field(default_factory=list)


@kind("reference", "sinusoid")
@dataclass
class SinusoidReferenceConfig(ReferenceOption, SinusoidConfig):
    @staticmethod
    def build(cfg):
        return sinusoid(cfg, "reference")


@kind("reference", "constant")
@dataclass
class ConstantReferenceConfig(ReferenceOption, ConstantConfig):
    @staticmethod
    def build(cfg):
        return Constant(pair(cfg.value, "reference.value"))


@kind("reference", "smooth_step")
@dataclass
class SmoothStepReferenceConfig(ReferenceOption, SmoothStepConfig):
    @staticmethod
    def build(cfg):
        return SmoothStep(pair(cfg.start, "reference.start"), pair(cfg.end, "reference.end"),
                          float(cfg.t0), positive(cfg.duration, "reference.duration"))


@kind("reference", "multisine")
@dataclass
class MultisineReferenceConfig(ReferenceOption, MultisineConfig):
    @staticmethod
    def build(cfg):
        if len(cfg.components) == 0:
            raise ConfigError("reference.components", "needs at least one component")
        parts = [(f"reference.components[{i}]", c) for i, c in enumerate(cfg.components)]
        return SumOfSinusoids(
            pair(cfg.offset, "reference.offset"),
            np.array([pair(c.amplitude, f"{k}.amplitude") for k, c in parts]),
            np.array([pair(c.omega, f"{k}.omega") for k, c in parts]),
            np.array([pair(c.phase, f"{k}.phase") for k, c in parts]))


def build_reference(cfg) -> Reference:
    """The option's own shape plus its smooth ``steps`` and ``ramps`` (none: the shape itself)."""
    shape = kind_of("reference", cfg).build(cfg)
    terms = _reference_terms(cfg) if "steps" in cfg else []
    return Reference(SumShape((shape, *terms))) if terms else Reference(shape)


def _reference_terms(cfg) -> list:
    terms = []
    for i, c in enumerate(cfg.steps):
        key = f"reference.steps[{i}]"
        terms.append(SmoothStep(np.zeros(2), pair(c.height, f"{key}.height"), finite(c.start, f"{key}.start"),
                                positive(c.duration, f"{key}.duration")))
    for i, c in enumerate(cfg.ramps):
        key = f"reference.ramps[{i}]"
        terms.append(SmoothRamp(pair(c.rate, f"{key}.rate"), finite(c.start, f"{key}.start"),
                                positive(c.duration, f"{key}.duration", allow_zero=True), positive(c.rise, f"{key}.rise")))
    return terms
