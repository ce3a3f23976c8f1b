"""Build the rig's parts from a config: digital controller, sensors, amplifier slew rate.

Kept apart from ``build.py`` (same checks, same ``ConfigError``): the keys are
``controller.sample_time``, ``controller.delay_samples``, ``sensors.*`` and
``actuator.slew_rate``. A config without them (a snapshot written before they
existed) builds the continuous loop with ideal sensors, as before.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from heli_cli.config.values import choice as _choice, pair as _pair, positive as _positive
from heli_cli.errors import ConfigError
from heli_cli.control.digital import DigitalSettings
from heli_cli.model.sensors import EncoderSensors, IdealSensors
from heli_cli.sim.closed_loop import ClosedLoop
from heli_cli.sim.solver import SolverSettings

SENSOR_KINDS = ("ideal", "encoder")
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
    return EncoderSensors(counts.astype(np.int64), noise, int(cfg.seed), cutoff, damping)


def build_slew_rate(cfg) -> np.ndarray | None:
    value = None if cfg is None else cfg.get("slew_rate")
    if value is None:
        return None
    rate = _pair(value, "actuator.slew_rate")
    if np.any(rate <= 0):
        raise ConfigError("actuator.slew_rate", f"must be > 0 [V/s] per channel (or null: no limit), got {list(value)}")
    return rate


def build_digital(cfg, solver: SolverSettings) -> DigitalSettings | None:
    """The digital controller's settings, or None for the continuous loop (``sample_time = 0``)."""
    ctrl = cfg.controller
    sample_time = _positive(ctrl.get("sample_time", 0.0), "controller.sample_time", allow_zero=True)
    delay = int(ctrl.get("delay_samples", 0))
    if delay < 0:
        raise ConfigError("controller.delay_samples", f"must be >= 0 samples, got {delay}")
    sensors = build_sensors(cfg.get("sensors"))
    slew = build_slew_rate(cfg.get("actuator"))
    if sample_time == 0.0:
        needs = ("controller.delay_samples", delay != 0), ("sensors", sensors.kind != "ideal"), ("actuator.slew_rate", slew is not None)
        for key, used in needs:
            if used:
                raise ConfigError(key, "needs a digital controller: set controller.sample_time > 0 "
                                  "(sensors are read and commands limited at the sample instants)")
        return None
    if not math.isfinite(sample_time) or sample_time > solver.horizon:
        raise ConfigError("controller.sample_time", f"must be at most sim.T ({solver.horizon} s), got {sample_time}")
    steps = int(round(sample_time / solver.dt))
    if steps < 1 or abs(steps * solver.dt - sample_time) > MULTIPLE_TOLERANCE * sample_time:
        raise ConfigError("controller.sample_time", f"must be a whole multiple of sim.dt ({solver.dt} s), got {sample_time}")
    if solver.method != "rk4":
        raise ConfigError("sim.integrator", f"a digital controller (controller.sample_time > 0) runs on rk4, got {solver.method}")
    if "mc" in cfg and int(cfg.mc.n) > 0:
        raise ConfigError("mc.n", "Monte Carlo studies run the continuous compiled loop: set controller.sample_time=0 or mc.n=0")
    return DigitalSettings(sample_time, steps, delay, slew, sensors)


def with_digital(cfg, loop: ClosedLoop, solver: SolverSettings) -> ClosedLoop:
    """The loop with its digital controller attached (unchanged when continuous)."""
    digital = build_digital(cfg, solver)
    return loop if digital is None else replace(loop, digital=digital)
