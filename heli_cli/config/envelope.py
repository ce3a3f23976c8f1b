"""The ``envelope`` group: the output constraint lower(t) < x1 < upper(t) [rad] of each kind."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from heli_cli.config.kinds import kind, kind_of
from heli_cli.config.shapes import SinusoidConfig, sinusoid, two
from heli_cli.config.values import choice, pair, positive, positive_pair
from heli_cli.scenario.envelope import Bounds, Tube
from heli_cli.scenario.reference import Reference
from heli_cli.scenario.signals import Constant


@dataclass
class EnvelopeOption:
    """The type of ``envelope``: every envelope kind extends it."""


@kind("envelope", "sinusoid")
@dataclass
class SinusoidBoundsConfig(EnvelopeOption):
    kind: str = "sinusoid"
    lower: SinusoidConfig = field(default_factory=SinusoidConfig)
    upper: SinusoidConfig = field(default_factory=SinusoidConfig)

    @staticmethod
    def build(cfg, reference: Reference):
        for side in ("lower", "upper"):  # the bounds' own kind: written in every snapshot, so checked, not ignored
            choice(cfg[side].get("kind", "sinusoid"), f"envelope.{side}.kind", ("sinusoid",))
        return Bounds(sinusoid(cfg.lower, "envelope.lower"), sinusoid(cfg.upper, "envelope.upper"))


@kind("envelope", "constant")
@dataclass
class ConstantBoundsConfig(EnvelopeOption):
    kind: str = "constant"
    lower: list[float] = two(-1.6, -1.6)
    upper: list[float] = two(1.6, 1.6)

    @staticmethod
    def build(cfg, reference: Reference):
        return Bounds(Constant(pair(cfg.lower, "envelope.lower")), Constant(pair(cfg.upper, "envelope.upper")))


@kind("envelope", "tube")
@dataclass
class TubeConfig(EnvelopeOption):
    """x_d - width_lower(t) < x1 < x_d + width_upper(t), widths from initial to final."""

    kind: str = "tube"
    lower_width: list[float] = two(1.0, 1.0)
    upper_width: list[float] = two(1.0, 1.0)
    final_lower_width: Optional[list[float]] = None
    final_upper_width: Optional[list[float]] = None
    tau: float = math.inf
    tau_lower: Optional[list[float]] = None  #: per axis [s], finite (a constant width: final = initial); null = tau
    tau_upper: Optional[list[float]] = None  #: per axis [s], finite; null = tau

    @staticmethod
    def build(cfg, reference: Reference):
        lo = positive_pair(cfg.lower_width, "envelope.lower_width")
        up = positive_pair(cfg.upper_width, "envelope.upper_width")
        lo_f = lo if cfg.final_lower_width is None else positive_pair(cfg.final_lower_width, "envelope.final_lower_width")
        up_f = up if cfg.final_upper_width is None else positive_pair(cfg.final_upper_width, "envelope.final_upper_width")
        tau = positive(cfg.tau, "envelope.tau", allow_inf=True)
        tau_lo = np.full(2, tau) if cfg.get("tau_lower") is None else positive_pair(cfg.tau_lower, "envelope.tau_lower", allow_inf=True)
        tau_up = np.full(2, tau) if cfg.get("tau_upper") is None else positive_pair(cfg.tau_upper, "envelope.tau_upper", allow_inf=True)
        return Tube(reference, lo, up, lo_f, up_f, tau, tau_lo, tau_up)


def build_envelope(cfg, reference: Reference):
    return kind_of("envelope", cfg).build(cfg, reference)
