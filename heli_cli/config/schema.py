"""Typed config schemas (dataclasses) stored in Hydra's ConfigStore.

Each YAML option in ``conf/<group>/`` extends one ``base_*`` schema through its
defaults list, so a misspelled key or a wrong type is refused when the config is
composed. Range checks that a type cannot express live in ``build.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING


def _pair(a: float, b: float):
    return field(default_factory=lambda: [a, b])


@dataclass
class PlantConfig:
    """Table 1 parameters (see ``heli_cli.model.plant.PlantParams`` for units)."""

    J_opp: float = 0.0215
    J_oyy: float = 0.0237
    M_o: float = 1.0750
    D_opp: float = 0.0071
    D_oyy: float = 0.0220
    l_o: float = 0.002
    K_opp: float = 0.022
    K_opy: float = 0.0221
    K_oyp: float = -0.0227
    K_oyy: float = 0.0022
    g_o: float = 9.8


@dataclass
class NominalConfig:
    """The controller's own copy of the plant parameters; ``null`` = same as the plant."""

    J_opp: Optional[float] = None
    J_oyy: Optional[float] = None
    M_o: Optional[float] = None
    D_opp: Optional[float] = None
    D_oyy: Optional[float] = None
    l_o: Optional[float] = None
    K_opp: Optional[float] = None
    K_opy: Optional[float] = None
    K_oyp: Optional[float] = None
    K_oyy: Optional[float] = None
    g_o: Optional[float] = None


@dataclass
class CentreBoxConfig:
    """Half-widths of the box the RBF centres are drawn from."""

    x1: float = 1.5
    x2: float = 1.0
    xd_dot: float = 0.7
    xd_ddot: float = 0.35
    alpha: float = 1.0


@dataclass
class RBFConfig:
    nodes: int = 64
    width: float = 1.5
    seed: int = 0
    box: CentreBoxConfig = field(default_factory=CentreBoxConfig)


@dataclass
class ControllerConfig:
    """Section 4 design parameters; ``variant`` in full | no_blf | no_sat_comp."""

    variant: str = "full"
    c1: list[float] = _pair(10.0, 15.0)
    c2: list[float] = _pair(15.0, 15.0)
    gamma: list[float] = _pair(0.1, 0.1)
    Gamma1: float = 64.0
    eta1: float = 0.1
    Gamma2: float = 1.0
    eta2: float = 0.05
    d0: float = 0.5
    j: float = 0.5
    rbf: RBFConfig = field(default_factory=RBFConfig)
    nominal: NominalConfig = field(default_factory=NominalConfig)
    sample_time: float = 0.0  #: [s]; 0 = continuous; > 0: a digital controller (heli_cli/control/digital.py)
    delay_samples: int = 0  #: computation delay [samples] of the digital controller


@dataclass
class PDConfig:
    """Computed-torque PD baseline: kp [1/s^2], kd [1/s] per axis."""

    variant: str = "pd"
    kp: list[float] = _pair(25.0, 25.0)
    kd: list[float] = _pair(10.0, 10.0)
    nominal: NominalConfig = field(default_factory=NominalConfig)
    sample_time: float = 0.0  #: [s]; 0 = continuous; > 0: a digital controller (heli_cli/control/digital.py)
    delay_samples: int = 0  #: computation delay [samples] of the digital controller


@dataclass
class LQRConfig:
    """LQR baseline: diagonal weights q on [z1, x2 - x_d'] and r on u; trim pitch [rad]."""

    variant: str = "lqr"
    q: list[float] = field(default_factory=lambda: [400.0, 400.0, 10.0, 10.0])
    r: list[float] = _pair(1.0, 1.0)
    trim_pitch: float = 0.0
    nominal: NominalConfig = field(default_factory=NominalConfig)
    sample_time: float = 0.0  #: [s]; 0 = continuous; > 0: a digital controller (heli_cli/control/digital.py)
    delay_samples: int = 0  #: computation delay [samples] of the digital controller


@dataclass
class SaturationConfig:
    """Input limits of eq. (9) [V]; ``enabled: false`` applies u = u0."""

    enabled: bool = True
    low: list[float] = _pair(-24.0, -24.0)
    high: list[float] = _pair(24.0, 24.0)


@dataclass
class ActuatorConfig:
    """Amplifier slew-rate limit [V/s] per channel (pitch, yaw); ``null`` = none. Digital controller only."""

    slew_rate: Optional[list[float]] = None


@dataclass
class SensorsConfig:
    """What the controller measures (heli_cli/model/sensors.py); ``kind`` ideal | encoder.

    encoder: angles quantised to ``counts`` per revolution after additive Gaussian noise
    ``noise_std`` [rad] (from ``seed``), rates by a second-order filtered derivative with cut-off
    ``rate_cutoff`` [Hz] and damping ``rate_damping`` [-].
    """

    kind: str = "ideal"
    counts: list[int] = field(default_factory=lambda: [4096, 8192])
    noise_std: list[float] = _pair(0.0, 0.0)
    seed: int = 0
    rate_cutoff: float = 20.0
    rate_damping: float = 0.85


@dataclass
class InitialConfig:
    """Initial state: x1 [rad], x2 [rad/s], every What entry, Dhat."""

    x1: list[float] = _pair(0.5, 0.8)
    x2: list[float] = _pair(0.0, 0.0)
    W: float = 0.0
    Dhat: float = 0.0


@dataclass
class SimConfig:
    """Solver: horizon T and step dt [s], output every ``log_every`` steps."""

    integrator: str = "rk4"
    backend: str = "numba"  #: rk4 only: numba (compiled) | numpy (reference)
    T: float = 40.0
    dt: float = 1e-3
    log_every: int = 10
    ivp_method: str = "RK45"
    rtol: float = 1e-6
    atol: float = 1e-8
    divergence_threshold: float = 1e6


@dataclass
class StepTermConfig:
    """A C^2 (quintic) step of ``height`` [rad, per axis] over [start, start + duration] [s]."""

    height: list[float] = _pair(0.0, 0.0)
    start: float = 0.0
    duration: float = 1.0


@dataclass
class RampTermConfig:
    """A C^2 ramp: rate [rad/s, per axis] held from ``start`` for ``duration`` [s], reached and left
    smoothly over ``rise`` [s] each; the reference moves by rate * duration in all."""

    rate: list[float] = _pair(0.0, 0.0)
    start: float = 0.0
    duration: float = 1.0
    rise: float = 0.5


@dataclass
class ReferenceTerms:
    """Terms every reference option adds to its own shape: smooth ``steps`` and ``ramps``."""

    steps: list[StepTermConfig] = field(default_factory=list)
    ramps: list[RampTermConfig] = field(default_factory=list)


@dataclass
class SinusoidConfig:
    """offset + amplitude sin(omega t + phase) per axis."""

    kind: str = "sinusoid"
    offset: list[float] = _pair(0.0, 0.0)
    amplitude: list[float] = _pair(0.0, 0.0)
    omega: list[float] = _pair(1.0, 1.0)
    phase: list[float] = _pair(0.0, 0.0)


@dataclass
class ConstantConfig:
    kind: str = "constant"
    value: list[float] = _pair(0.0, 0.0)


@dataclass
class SmoothStepConfig:
    kind: str = "smooth_step"
    start: list[float] = _pair(0.0, 0.0)
    end: list[float] = _pair(0.5, 0.5)
    t0: float = 1.0
    duration: float = 2.0


@dataclass
class SineComponentConfig:
    amplitude: list[float] = _pair(0.0, 0.0)
    omega: list[float] = _pair(1.0, 1.0)
    phase: list[float] = _pair(0.0, 0.0)


@dataclass
class MultisineConfig:
    kind: str = "multisine"
    offset: list[float] = _pair(0.0, 0.0)
    components: list[SineComponentConfig] = field(default_factory=list)


@dataclass
class SinusoidReferenceConfig(ReferenceTerms, SinusoidConfig):
    pass


@dataclass
class ConstantReferenceConfig(ReferenceTerms, ConstantConfig):
    pass


@dataclass
class SmoothStepReferenceConfig(ReferenceTerms, SmoothStepConfig):
    pass


@dataclass
class MultisineReferenceConfig(ReferenceTerms, MultisineConfig):
    pass


@dataclass
class SinusoidBoundsConfig:
    kind: str = "sinusoid"
    lower: SinusoidConfig = field(default_factory=SinusoidConfig)
    upper: SinusoidConfig = field(default_factory=SinusoidConfig)


@dataclass
class ConstantBoundsConfig:
    kind: str = "constant"
    lower: list[float] = _pair(-1.0, -1.0)
    upper: list[float] = _pair(1.0, 1.0)


@dataclass
class TubeConfig:
    """x_d - width_lower(t) < x1 < x_d + width_upper(t), widths from initial to final."""

    kind: str = "tube"
    lower_width: list[float] = _pair(0.5, 0.5)
    upper_width: list[float] = _pair(0.5, 0.5)
    final_lower_width: Optional[list[float]] = None
    final_upper_width: Optional[list[float]] = None
    tau: float = math.inf
    tau_lower: Optional[list[float]] = None  #: per axis [s], finite (a constant width: final = initial); null = tau
    tau_upper: Optional[list[float]] = None  #: per axis [s], finite; null = tau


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

    std: list[float] = _pair(0.0, 0.0)
    cutoff: float = 5.0
    components: int = 32
    seed: int = 0


@dataclass
class DisturbanceTerms:
    """Terms every disturbance option adds to its own shape before ``scale``:
    a constant ``bias`` [rad/s^2], a list of ``pulses`` and a ``noise`` term (off while its std is 0)."""

    bias: list[float] = _pair(0.0, 0.0)
    pulses: list[PulseTermConfig] = field(default_factory=list)
    noise: NoiseTermConfig = field(default_factory=NoiseTermConfig)


@dataclass
class SinusoidDisturbanceConfig(DisturbanceTerms, SinusoidConfig):
    scale: float = 1.0


@dataclass
class NoDisturbanceConfig(DisturbanceTerms):
    kind: str = "none"
    scale: float = 1.0


@dataclass
class PulseDisturbanceConfig(DisturbanceTerms):
    kind: str = "pulse"
    scale: float = 1.0
    amplitude: list[float] = _pair(1.0, 1.0)
    t_on: float = 5.0
    t_off: float = 6.0


@dataclass
class SinusoidPlusPulseDisturbanceConfig(SinusoidDisturbanceConfig):
    """The sinusoid plus ``pulse_magnitude`` * ``pulse_direction`` [rad/s^2] on [t_on, t_off) [s]."""

    kind: str = "sinusoid_plus_pulse"
    pulse_direction: list[float] = _pair(-1.0, 0.0)
    pulse_magnitude: float = 0.0
    t_on: float = 9.0
    t_off: float = 10.0


@dataclass
class NoiseDisturbanceConfig(DisturbanceTerms):
    kind: str = "noise"
    scale: float = 1.0
    std: list[float] = _pair(0.5, 0.5)
    cutoff: float = 5.0
    components: int = 32
    seed: int = 0


@dataclass
class MetricsConfig:
    """Settling window [s] and tolerance on |z1| [rad] for the settling metrics."""

    settle_window: float = 10.0
    settle_tol: float = 0.05


@dataclass
class OutputConfig:
    """What a run writes besides metrics.json."""

    timeseries: bool = True
    summary: bool = True


@dataclass
class RerunConfig:
    """The run's Rerun recording (``recording.rrd`` in the run folder)."""

    enabled: bool = True
    max_points: int = 20_000  #: samples per series; longer runs are decimated in the recording (the Parquet keeps every one)


@dataclass
class MCConfig:
    """Monte Carlo study (``heli_cli.montecarlo``); ``n = 0`` is a single run.

    Each name in ``parameters`` is drawn uniformly within +-``plant_spread``
    (relative); the controller's nominal model stays unperturbed.
    """

    n: int = 0
    seed: int = 0
    plant_spread: float = 0.0
    parameters: list[str] = field(default_factory=lambda: ["J_opp", "J_oyy", "M_o", "D_opp", "D_oyy", "l_o",
                                                           "K_opp", "K_opy", "K_oyp", "K_oyy"])
    disturbance_amplitude_spread: float = 0.0
    disturbance_phase: bool = False
    threads: int = 0
    worst_by: str = "rmse_z1"


@dataclass
class HeliConfig:
    plant: PlantConfig = MISSING
    controller: Any = MISSING
    reference: Any = MISSING
    envelope: Any = MISSING
    disturbance: Any = MISSING
    sim: SimConfig = MISSING
    saturation: SaturationConfig = field(default_factory=SaturationConfig)
    initial: InitialConfig = field(default_factory=InitialConfig)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    rerun: RerunConfig = field(default_factory=RerunConfig)
    mc: MCConfig = field(default_factory=MCConfig)
    sensors: SensorsConfig = field(default_factory=SensorsConfig)
    actuator: ActuatorConfig = field(default_factory=ActuatorConfig)


_GROUP_SCHEMAS = {
    "plant": {"base_plant": PlantConfig},
    "controller": {"base_controller": ControllerConfig, "base_pd": PDConfig, "base_lqr": LQRConfig},
    "controller/nominal": {"base_nominal": NominalConfig},
    "sim": {"base_sim": SimConfig},
    "mc": {"base_mc": MCConfig},
    "sensors": {"base_sensors": SensorsConfig},
    "reference": {"base_sinusoid": SinusoidReferenceConfig, "base_constant": ConstantReferenceConfig,
                  "base_smooth_step": SmoothStepReferenceConfig, "base_multisine": MultisineReferenceConfig},
    "envelope": {"base_sinusoid": SinusoidBoundsConfig, "base_constant": ConstantBoundsConfig, "base_tube": TubeConfig},
    "disturbance": {"base_sinusoid": SinusoidDisturbanceConfig, "base_none": NoDisturbanceConfig,
                    "base_pulse": PulseDisturbanceConfig, "base_noise": NoiseDisturbanceConfig,
                    "base_sinusoid_plus_pulse": SinusoidPlusPulseDisturbanceConfig},
}


def register() -> None:
    """Store every schema in Hydra's ConfigStore (idempotent)."""
    cs = ConfigStore.instance()
    cs.store(name="base_config", node=HeliConfig)
    for group, schemas in _GROUP_SCHEMAS.items():
        for name, node in schemas.items():
            cs.store(group=group, name=name, node=node)
    register_launcher()


def register_launcher() -> None:
    """Make heli's plugins known to Hydra: ``hydra/launcher=batched``, ``hydra/sweeper=heli`` and their classes (idempotent).

    Hydra finds plugins by walking the ``hydra_plugins`` namespace package, which
    misses a package installed in editable mode (``pip install -e .`` maps it
    through an import hook); registering it here works for every kind of install.
    """
    from hydra.core.plugins import Plugins

    # scan first: the scan re-executes modules already imported (basic_sweeper among them), and
    # HeliSweeper must subclass the BasicSweeper that remains
    plugins = Plugins.instance()
    from hydra_plugins.heli_plugins.batched_launcher import BatchedLauncher  # also stores the configs
    from hydra_plugins.heli_plugins.sweeper import HeliSweeper

    plugins.register(BatchedLauncher)
    plugins.register(HeliSweeper)
