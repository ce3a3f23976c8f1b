"""The ``disturbance`` group: d(t) on x2' [rad/s^2] of each kind, plus the bias, pulses and noise any kind adds."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from heli_cli.config.kinds import kind, kind_of
from heli_cli.config.shapes import SinusoidConfig, sinusoid, two
from heli_cli.config.values import choice, pair, positive, positive_pair
from heli_cli.errors import ConfigError
from heli_cli.scenario import disturbance as dist
from heli_cli.scenario.signals import Constant


@dataclass
class PulseTermConfig:
    """One gust on x2' [rad/s^2]: ``amplitude`` along ``axis`` (pitch | yaw) or along ``direction``.

    Active from ``start`` for ``duration`` [s]; ``edge: rect`` switches on [start, start + duration),
    ``edge: tanh`` rises and falls with time constant ``eps`` [s]:
    A (tanh((t - start)/eps) - tanh((t - start - duration)/eps)) / 2.
    """

    amplitude: float = 0.0
    start: float = 0.0
    duration: float = 1.0
    axis: Optional[str] = None
    direction: Optional[list[float]] = None
    edge: str = "rect"
    eps: float = 0.01


@dataclass
class NoiseTermConfig:
    """Band-limited noise term: std [rad/s^2] per axis (0 = off), cutoff [rad/s], from ``seed``."""

    std: list[float] = two(0.0, 0.0)
    cutoff: float = 5.0
    components: int = 32
    seed: int = 0


@dataclass
class DisturbanceTerms:
    """Terms every disturbance option adds to its own shape before ``scale``:
    a constant ``bias`` [rad/s^2], a list of ``pulses`` and a ``noise`` term (off while its std is 0)."""

    bias: list[float] = two(0.0, 0.0)
    pulses: list[PulseTermConfig] = field(default_factory=list)
    noise: NoiseTermConfig = field(default_factory=NoiseTermConfig)


@dataclass
class DisturbanceOption(DisturbanceTerms):
    """The type of ``disturbance``: every disturbance kind extends it; ``scale`` multiplies the whole d."""

    scale: float = 1.0


@kind("disturbance", "sinusoid")
@dataclass
class SinusoidDisturbanceConfig(DisturbanceOption, SinusoidConfig):
    """By default the paper's d = [1.5 + 0.3 sin t, 1.8 + 0.9 cos t] [rad/s^2] (Section 4), times scale."""

    offset: list[float] = two(1.5, 1.8)
    amplitude: list[float] = two(0.3, 0.9)
    phase: list[float] = two(0.0, math.pi / 2)

    @staticmethod
    def build(cfg, scale: float):
        return dist.ShapeDisturbance(sinusoid(cfg, "disturbance"), scale)


@kind("disturbance", "none")
@dataclass
class NoDisturbanceConfig(DisturbanceOption):
    kind: str = "none"

    @staticmethod
    def build(cfg, scale: float):
        return dist.ShapeDisturbance(Constant(np.zeros(2)), scale)


def _on_off(cfg) -> tuple[float, float]:
    t_on, t_off = float(cfg.t_on), float(cfg.t_off)
    if not t_off > t_on:
        raise ConfigError("disturbance.t_off", f"must be > disturbance.t_on ({t_on}), got {t_off}")
    return t_on, t_off


@kind("disturbance", "pulse")
@dataclass
class PulseDisturbanceConfig(DisturbanceOption):
    kind: str = "pulse"
    amplitude: list[float] = two(2.0, 2.0)
    t_on: float = 5.0
    t_off: float = 6.0

    @staticmethod
    def build(cfg, scale: float):
        t_on, t_off = _on_off(cfg)
        return dist.Pulse(pair(cfg.amplitude, "disturbance.amplitude"), t_on, t_off, scale)


@kind("disturbance", "noise")
@dataclass
class NoiseDisturbanceConfig(DisturbanceOption, NoiseTermConfig):
    """Band-limited noise alone (the fields of ``NoiseTermConfig``), on by default."""

    kind: str = "noise"
    std: list[float] = two(0.5, 0.5)

    @staticmethod
    def build(cfg, scale: float):
        return _noise(cfg, "disturbance", scale)


@kind("disturbance", "sinusoid_plus_pulse")
@dataclass
class SinusoidPlusPulseDisturbanceConfig(SinusoidDisturbanceConfig):
    """The sinusoid plus ``pulse_magnitude`` * ``pulse_direction`` [rad/s^2] on [t_on, t_off) [s]."""

    kind: str = "sinusoid_plus_pulse"
    pulse_direction: list[float] = two(-1.0, 0.0)
    pulse_magnitude: float = 0.0
    t_on: float = 9.0
    t_off: float = 10.0

    @staticmethod
    def build(cfg, scale: float):
        t_on, t_off = _on_off(cfg)
        magnitude = positive(cfg.pulse_magnitude, "disturbance.pulse_magnitude", allow_zero=True)
        pulse = dist.Pulse(magnitude * pair(cfg.pulse_direction, "disturbance.pulse_direction"), t_on, t_off)
        return dist.Sum((dist.ShapeDisturbance(sinusoid(cfg, "disturbance")), pulse), scale)


AXES = {"pitch": (1.0, 0.0), "yaw": (0.0, 1.0)}


def _pulse_term(cfg, key: str) -> dist.Pulse:
    """One ``disturbance.pulses[i]`` entry: amplitude [rad/s^2] along its axis or direction vector."""
    if (cfg.axis is None) == (cfg.direction is None):
        raise ConfigError(f"{key}.axis", "give exactly one of axis (pitch, yaw) or direction ([pitch, yaw])")
    if cfg.axis is not None:
        direction = np.array(AXES[choice(cfg.axis, f"{key}.axis", tuple(AXES))])
    else:
        direction = pair(cfg.direction, f"{key}.direction")
    amplitude = float(cfg.amplitude)
    start = float(cfg.start)
    if not (math.isfinite(amplitude) and math.isfinite(start)):
        raise ConfigError(f"{key}.amplitude", f"amplitude and start must be finite, got {cfg.amplitude}, {cfg.start}")
    duration = positive(cfg.duration, f"{key}.duration")
    edge = choice(cfg.edge, f"{key}.edge", dist.EDGES)
    eps = positive(cfg.eps, f"{key}.eps") if edge == "tanh" else 0.0
    return dist.Pulse(amplitude * direction, start, start + duration, edge=edge, eps=eps)


def _disturbance_terms(cfg) -> list:
    """The terms every disturbance option may add: bias, pulses, noise (none by default)."""
    terms = []
    bias = pair(cfg.bias, "disturbance.bias")
    if np.any(bias != 0.0):
        terms.append(dist.Bias(bias))
    terms += [_pulse_term(p, f"disturbance.pulses[{i}]") for i, p in enumerate(cfg.pulses)]
    noise = positive_pair(cfg.noise.std, "disturbance.noise.std", allow_zero=True)
    if np.any(noise > 0):
        terms.append(_noise(cfg.noise, "disturbance.noise", 1.0))
    return terms


def _noise(cfg, key: str, scale: float):
    components = int(cfg.components)
    if components < 1:
        raise ConfigError(f"{key}.components", f"must be >= 1, got {components}")
    return dist.band_limited_noise(positive_pair(cfg.std, f"{key}.std", allow_zero=True),
                                   positive(cfg.cutoff, f"{key}.cutoff"), components, int(cfg.seed), scale)


def build_disturbance(cfg):
    """scale * (the option's own shape + bias + pulses + noise) [rad/s^2].

    Without extra terms the object is the option's own, so the presets give
    the numbers they gave before terms existed, bit for bit.
    """
    scale = float(cfg.scale)
    if not math.isfinite(scale):
        raise ConfigError("disturbance.scale", f"must be finite, got {cfg.scale}")
    terms = _disturbance_terms(cfg) if "pulses" in cfg else []
    option = kind_of("disturbance", cfg)
    if not terms:
        return option.build(cfg, scale)
    return dist.Sum((option.build(cfg, 1.0), *terms), scale)
