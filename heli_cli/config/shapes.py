"""The sinusoid every group uses: references, envelope bounds, the paper's disturbance."""

from __future__ import annotations

from dataclasses import dataclass, field

from heli_cli.config.values import pair
from heli_cli.scenario.signals import Sinusoid


def two(a: float, b: float):
    """A per-axis (pitch, yaw) default."""
    return field(default_factory=lambda: [a, b])


@dataclass
class SinusoidConfig:
    """offset + amplitude sin(omega t + phase) per axis."""

    kind: str = "sinusoid"
    offset: list[float] = two(0.0, 0.0)
    amplitude: list[float] = two(0.0, 0.0)
    omega: list[float] = two(1.0, 1.0)
    phase: list[float] = two(0.0, 0.0)


def sinusoid(cfg, key: str) -> Sinusoid:
    """The checked sinusoid at ``key``."""
    return Sinusoid(pair(cfg.offset, f"{key}.offset"), pair(cfg.amplitude, f"{key}.amplitude"),
                    pair(cfg.omega, f"{key}.omega"), pair(cfg.phase, f"{key}.phase"))
