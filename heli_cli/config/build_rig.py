"""Build the rig's parts from a config: digital controller, sensors, amplifier slew rate, actuator dynamics.

Kept apart from ``build.py`` (same checks, same ``ConfigError``): the keys are
``controller.sample_time``, ``controller.delay_samples``, ``sensors.*`` and
``actuator.*``. A config without them (a snapshot written before they
existed) builds the continuous loop with ideal sensors.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from heli_cli.config.values import choice as _choice, pair as _pair, positive as _positive
from heli_cli.errors import ConfigError
from heli_cli.control.digital import DigitalSettings
from heli_cli.model.actuator import Actuator
from heli_cli.model.sensors import RATE_DISCRETISATIONS, EncoderSensors, IdealSensors
from heli_cli.sim.closed_loop import ClosedLoop
from heli_cli.sim.solver import SolverSettings

SENSOR_KINDS = ("ideal", "encoder")
#: Parts of the digital controller ``controller.at_sim_step`` may run at every sim.dt step (control/digital.py).
SIM_STEP_PARTS = ("hold", "adaptation")
#: Relative tolerance of "sample_time is a whole multiple of sim.dt".
MULTIPLE_TOLERANCE = 1e-9


def build_sensors(cfg):
    if cfg is None:
        return IdealSensors()
    kind = _choice(cfg.kind, "sensors.kind", SENSOR_KINDS)
    if kind == "ideal":
        return IdealSensors()
    counts = _pair(cfg.counts, "sensors.counts")
    if np.any(counts < 1) or np.any(counts != np.round(counts)):
        raise ConfigError("sensors.counts", f"must be whole numbers >= 1 of counts per revolution (pitch, yaw), got {list(cfg.counts)}")
    noise = _pair(cfg.noise_std, "sensors.noise_std")
    if np.any(noise < 0):
        raise ConfigError("sensors.noise_std", f"must be >= 0 [rad] per axis, got {list(cfg.noise_std)}")
    cutoff = _positive(cfg.rate_cutoff, "sensors.rate_cutoff")
    damping = _positive(cfg.rate_damping, "sensors.rate_damping")
    for key, v in (("sensors.rate_cutoff", cutoff), ("sensors.rate_damping", damping)):
        if not math.isfinite(v):
            raise ConfigError(key, f"must be finite, got {v}")
    discretisation = _choice(cfg.get("rate_discretisation", "exact"), "sensors.rate_discretisation", RATE_DISCRETISATIONS)
    return EncoderSensors(counts.astype(np.int64), noise, int(cfg.seed), cutoff, damping, discretisation)


def build_slew_rate(cfg) -> np.ndarray | None:
    value = None if cfg is None else cfg.get("slew_rate")
    if value is None:
        return None
    rate = _pair(value, "actuator.slew_rate")
    if np.any(rate <= 0):
        raise ConfigError("actuator.slew_rate", f"must be > 0 [V/s] per channel (or null: no limit), got {list(value)}")
    return rate


#: The actuator's dynamics (``actuator.*`` but the slew rate; null = off), each on both channels.
ACTUATOR_KEYS = ("lag", "current_limit", "dead_zone", "reverse_gain")
ACTUATOR_UNITS = {"lag": "s", "current_limit": "A", "dead_zone": "V", "reverse_gain": "-", "resistance": "Ohm"}
#: Keys where 0 means "none on this channel" (no lag, no dead zone); the others must be > 0.
ZERO_ALLOWED = ("lag", "dead_zone")


def _actuator_pair(cfg, name: str) -> np.ndarray | None:
    """``actuator.<name>`` as (pitch, yaw), checked against its range; None when null."""
    value = cfg.get(name)
    if value is None:
        return None
    arr = _pair(value, f"actuator.{name}")
    zero = name in ZERO_ALLOWED
    if np.any(arr < 0) or (not zero and np.any(arr == 0)):
        raise ConfigError(f"actuator.{name}", f"must be {'>= 0' if zero else '> 0'} [{ACTUATOR_UNITS[name]}] per channel "
                          f"(pitch, yaw){' (or null: off)' if name in ACTUATOR_KEYS else ''}, got {list(value)}")
    return arr


def build_actuator(cfg) -> Actuator | None:
    """The rotors' lag, current limit and thrust map (heli_cli/model/actuator.py), or None when all are off."""
    if cfg is None:
        return None
    resistance = _actuator_pair(cfg, "resistance")
    parts = {name: _actuator_pair(cfg, name) for name in ACTUATOR_KEYS}
    if all(part is None for part in parts.values()):
        return None
    if parts["current_limit"] is not None:
        lag = parts["lag"]
        if lag is None or np.any(lag == 0):
            raise ConfigError("actuator.current_limit", "needs actuator.lag > 0 [s] on both channels (the limit bounds the "
                              "current the motor draws while its speed catches up), got actuator.lag="
                              f"{'null' if lag is None else lag.tolist()}")
        if resistance is None:
            raise ConfigError("actuator.resistance", "must be > 0 [Ohm] per channel (pitch, yaw) with actuator.current_limit, got null")
    return Actuator(**parts, resistance=resistance)


def build_digital(cfg, solver: SolverSettings) -> DigitalSettings | None:
    """The digital controller's settings, or None for the continuous loop (``sample_time = 0``)."""
    ctrl = cfg.controller
    sample_time = _positive(ctrl.get("sample_time", 0.0), "controller.sample_time", allow_zero=True)
    delay = int(ctrl.get("delay_samples", 0))
    if delay < 0:
        raise ConfigError("controller.delay_samples", f"must be >= 0 samples, got {delay}")
    sensors = build_sensors(cfg.get("sensors"))
    slew = build_slew_rate(cfg.get("actuator"))
    actuator = build_actuator(cfg.get("actuator"))
    if sample_time == 0.0:
        needs = ("controller.delay_samples", delay != 0), ("sensors", sensors.kind != "ideal"), ("actuator.slew_rate", slew is not None)
        for key, used in needs:
            if used:
                raise ConfigError(key, "needs a digital controller: set controller.sample_time > 0 "
                                  "(sensors are read and commands limited at the sample instants)")
        if actuator is not None:
            key = next(f"actuator.{name}" for name in ACTUATOR_KEYS if cfg.actuator.get(name) is not None)
            raise ConfigError(key, "needs a digital controller: set controller.sample_time > 0 "
                              "(the rotors' dynamics are simulated in the rig's digital loop only), or null")
        return None
    if not math.isfinite(sample_time) or sample_time > solver.horizon:
        raise ConfigError("controller.sample_time", f"must be at most sim.T ({solver.horizon} s), got {sample_time}")
    steps = int(round(sample_time / solver.dt))
    if steps < 1 or abs(steps * solver.dt - sample_time) > MULTIPLE_TOLERANCE * sample_time:
        raise ConfigError("controller.sample_time", f"must be a whole multiple of sim.dt ({solver.dt} s), got {sample_time}")
    if solver.method != "rk4":
        raise ConfigError("sim.integrator", f"a digital controller (controller.sample_time > 0) runs on rk4, got {solver.method}")
    return DigitalSettings(sample_time, steps, delay, slew, sensors, actuator,
                           at_sim_step=build_at_sim_step(ctrl, delay, slew))


def build_at_sim_step(ctrl, delay: int, slew) -> tuple:
    """``controller.at_sim_step`` checked: a subset of SIM_STEP_PARTS, without delay or slew limit."""
    parts = tuple(dict.fromkeys(str(p) for p in (ctrl.get("at_sim_step") or ())))
    for part in parts:
        _choice(part, "controller.at_sim_step", SIM_STEP_PARTS)
    if parts and (delay or slew is not None):
        raise ConfigError("controller.at_sim_step", "takes the sample time's effects apart on the undelayed loop: "
                          f"needs controller.delay_samples=0 and actuator.slew_rate=null, got {list(parts)}")
    return parts


def with_digital(cfg, loop: ClosedLoop, solver: SolverSettings) -> ClosedLoop:
    """The loop with its digital controller attached (unchanged when continuous)."""
    digital = build_digital(cfg, solver)
    return loop if digital is None else replace(loop, digital=digital)
