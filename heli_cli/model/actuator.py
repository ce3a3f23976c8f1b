"""The rotors between the amplifier and the thrust: motor/propeller lag, amplifier current limit, thrust map.

Per rotor (pitch, yaw), a DC motor driven by a voltage amplifier, with the
winding inductance neglected: the current is ``i = (u_a - K_e w) / R`` and
the rotor speeds up as ``J_r w' = K_t i`` (propeller drag lumped into the
thrust gains). In volts, with the rotor's back-EMF ``v = K_e w`` (the voltage
that, held, gives the rotor speed it has now):

    tau v' = u_a - v,        tau = J_r R / (K_t K_e)                  (lag)

so a held command u reaches v as ``v(t) = u + (v_0 - u) exp(-t / tau)``.

The amplifier delivers at most ``I_max``: ``|u_a - v| <= R I_max =: c``, so
``u_a = v + clip(u - v, -c, c)``. While the limit holds, v moves at the constant
rate ``c / tau`` (constant current, constant torque); once ``|u - v| <= c``,
the lag above takes over.

The plant's inputs (1)-(2) are the thrust-producing voltages after a static
thrust map of v (a Wiener model: lag, then map): the dead zone d (Coulomb
friction of motor and propeller: no thrust while ``|v| <= d``, and thrust from
zero beyond), and a reverse gain g_r < 1 (a propeller pushes less when it turns
backwards):

    f(v) = v - d          for v > d
    f(v) = 0              for |v| <= d
    f(v) = g_r (v + d)    for v < -d

The same f scales the reaction torques (K_py, K_yp), which a real rotor makes
from its current rather than its thrust: a simplification. Everything here is
off by default (``Actuator()``: no lag, no limit, f(v) = v), and the digital loop
then takes the plant input as the held command (heli_cli/sim/digital.py).

Pure functions on plain floats: the digital loop calls them a few times per step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Actuator:
    """Per channel (pitch, yaw); None = that part is off on both channels."""

    lag: np.ndarray | None = None  #: tau [s]; 0 on a channel: no lag there (v = u_a)
    current_limit: np.ndarray | None = None  #: I_max [A] of the amplifier (needs a lag on that channel)
    resistance: np.ndarray | None = None  #: R [Ohm] of the motor's armature (with ``current_limit``)
    dead_zone: np.ndarray | None = None  #: d [V]
    reverse_gain: np.ndarray | None = None  #: g_r [-]: thrust per volt backwards relative to forwards

    @property
    def active(self) -> bool:
        """Whether the plant input differs from the held command in any way."""
        return any(p is not None for p in (self.lag, self.current_limit, self.dead_zone, self.reverse_gain))

    def describe(self) -> dict:
        """The parts that are on, with their units in the names (for a run's metrics.json)."""
        parts = {"lag_s": self.lag, "current_limit_A": self.current_limit,
                 "resistance_ohm": None if self.current_limit is None else self.resistance,
                 "dead_zone_V": self.dead_zone, "reverse_gain": self.reverse_gain}
        return {name: [float(v) for v in value] for name, value in parts.items() if value is not None}

    def channel(self, i: int) -> "RotorChannel":
        """Channel i (0 pitch, 1 yaw) as plain floats."""
        tau = 0.0 if self.lag is None else float(self.lag[i])
        swing = math.inf if self.current_limit is None else float(self.resistance[i] * self.current_limit[i])
        d = 0.0 if self.dead_zone is None else float(self.dead_zone[i])
        g = 1.0 if self.reverse_gain is None else float(self.reverse_gain[i])
        return RotorChannel(tau, swing, d, g)


@dataclass(frozen=True)
class RotorChannel:
    """One rotor: lag tau [s] (0: none), voltage swing c = R I_max [V] (inf: no limit), dead zone d [V], reverse gain."""

    tau: float
    swing: float
    dead_zone: float
    reverse_gain: float


def rotor_voltage(v: float, u: float, h: float, tau: float, swing: float = math.inf) -> float:
    """v after h [s] of the held command u [V], exact: the lag with the amplifier's current limit.

    ``tau = 0``: no lag, v = u. Otherwise, with e = u - v: while |e| > swing, v moves
    towards u at swing / tau [V/s]; then ``v = u - e exp(-t / tau)``.
    """
    if tau == 0.0:
        return u
    e = u - v
    if abs(e) > swing:
        ramp = tau * (abs(e) - swing) / swing  # [s] until the current leaves its limit
        if h <= ramp:
            return v + math.copysign(swing * h / tau, e)
        e, h = math.copysign(swing, e), h - ramp
    return u - e * math.exp(-h / tau)


def thrust_voltage(v: float, dead_zone: float = 0.0, reverse_gain: float = 1.0) -> float:
    """f(v) [V] of the thrust map: the dead zone, then the reverse gain on negative v."""
    if v > dead_zone:
        return v - dead_zone
    if v < -dead_zone:
        return reverse_gain * (v + dead_zone)
    return 0.0

