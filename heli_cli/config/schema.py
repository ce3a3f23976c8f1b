"""Typed config schemas (dataclasses) stored in Hydra's ConfigStore.

Each YAML option in ``conf/<group>/`` extends one ``base_*`` schema through its
defaults list, so a misspelled key or a wrong type is refused when the config is
composed. Range checks that a type cannot express live in ``build.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, make_dataclass
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from heli_cli.control.rbf import PAPER_BOX
from heli_cli.model.plant import PlantParams
from heli_cli.metrics.core import SETTLE_TOL, SETTLE_WINDOW
from heli_cli.model.quanser import ENCODER_COUNTS, RATE_FILTER
from heli_cli.montecarlo.runner import StudySettings
from heli_cli.sim.solver import SolverSettings


def _pair(a: float, b: float):
    return field(default_factory=lambda: [a, b])


#: Table 1 parameters; the values (and units) are ``heli_cli.model.plant.PlantParams``'s defaults.
PlantConfig = make_dataclass("PlantConfig", [(f.name, float, f.default) for f in fields(PlantParams)])

#: The controller's own copy of the plant parameters; ``null`` = same as the plant (``nominal: same``).
NominalConfig = make_dataclass("NominalConfig", [(f.name, Optional[float], None) for f in fields(PlantParams)])

#: ``nominal: paper``: Table 1 whatever the simulated plant is (a model mismatch when the plant differs).
PaperNominalConfig = make_dataclass("PaperNominalConfig", [(f.name, Optional[float], f.default) for f in fields(PlantParams)],
                                    bases=(NominalConfig,))


@dataclass
class CentreBoxConfig:
    """Half-widths of the box the RBF centres are drawn from (``heli_cli.control.rbf.PAPER_BOX``)."""

    x1: float = PAPER_BOX["x1"]
    x2: float = PAPER_BOX["x2"]
    xd_dot: float = PAPER_BOX["xd_dot"]
    xd_ddot: float = PAPER_BOX["xd_ddot"]
    alpha: float = PAPER_BOX["alpha"]


@dataclass
class RBFConfig:
    """The RBF network of eq. (31): ``nodes`` Gaussian nodes of width b [-], centres from ``seed``."""

    nodes: int = 64
    width: float = 1.5
    seed: int = 0
    box: CentreBoxConfig = field(default_factory=CentreBoxConfig)


@dataclass
class ControllerConfig:
    """Section 4 design parameters (Case 1); ``variant`` in full | no_blf | no_sat_comp."""

    variant: str = "full"
    c1: list[float] = _pair(10.0, 15.0)  #: c_11, c_12 [1/s]
    c2: list[float] = _pair(15.0, 15.0)  #: diag(c_2) [1/s]
    gamma: list[float] = _pair(0.1, 0.1)  #: gamma_i of (27)
    Gamma1: float = 64.0  #: Gamma_1 = 64 I
    eta1: float = 0.1  #: printed sigma_1
    Gamma2: float = 1.0
    eta2: float = 0.05  #: printed sigma_2
    d0: float = 0.5
    j: float = 0.5  #: robust gain of (52), no_sat_comp only
    rbf: RBFConfig = field(default_factory=RBFConfig)
    nominal: NominalConfig = field(default_factory=NominalConfig)
    sample_time: float = 0.0  #: [s]; 0 = continuous; > 0: a digital controller (heli_cli/control/digital.py)
    delay_samples: int = 0  #: computation delay [samples] of the digital controller


@dataclass
class PDConfig:
    """Computed-torque PD baseline: kp [1/s^2], kd [1/s] per axis."""

    variant: str = "pd"
    kp: list[float] = _pair(25.0, 25.0)  #: natural frequency 5 rad/s
    kd: list[float] = _pair(10.0, 10.0)  #: damping ratio 1
    nominal: NominalConfig = field(default_factory=NominalConfig)
    sample_time: float = 0.0  #: [s]; 0 = continuous; > 0: a digital controller (heli_cli/control/digital.py)
    delay_samples: int = 0  #: computation delay [samples] of the digital controller


@dataclass
class LQRConfig:
    """LQR baseline: diagonal weights q on [z1, x2 - x_d'] and r on u; trim pitch [rad]."""

    variant: str = "lqr"
    q: list[float] = field(default_factory=lambda: [400.0, 400.0, 10.0, 10.0])  #: z1 (pitch, yaw) [1/rad^2], rate errors [s^2/rad^2]
    r: list[float] = _pair(1.0, 1.0)  #: [1/V^2]
    trim_pitch: float = 0.0  #: [rad]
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
    counts: list[int] = field(default_factory=lambda: list(ENCODER_COUNTS))  #: the rig's encoders (model/quanser.py)
    noise_std: list[float] = _pair(0.0, 0.0)
    seed: int = 0  #: of the noise
    rate_cutoff: float = RATE_FILTER[0]  #: the lab script's rate filter (model/quanser.py) [Hz]
    rate_damping: float = RATE_FILTER[1]  #: [-]


@dataclass
class InitialConfig:
    """Initial state: x1 [rad], x2 [rad/s], every What entry, Dhat."""

    x1: list[float] = _pair(0.5, 0.8)
    x2: list[float] = _pair(0.0, 0.0)
    W: float = 0.0
    Dhat: float = 0.0


@dataclass
class SimConfig:
    """Solver: horizon T and step dt [s], output every ``log_every`` steps.

    The defaults are ``heli_cli.sim.solver.SolverSettings``'s (``T`` is its horizon, ``integrator`` its method).
    """

    integrator: str = SolverSettings.method
    backend: str = SolverSettings.backend  #: rk4 only: numba (compiled) | numpy (reference)
    T: float = SolverSettings.horizon
    dt: float = SolverSettings.dt
    log_every: int = SolverSettings.log_every
    ivp_method: str = SolverSettings.ivp_method
    rtol: float = SolverSettings.rtol
    atol: float = SolverSettings.atol
    divergence_threshold: float = SolverSettings.divergence_threshold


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
    value: list[float] = _pair(0.3, 0.5)


@dataclass
class SmoothStepConfig:
    kind: str = "smooth_step"
    start: list[float] = _pair(0.0, 0.0)
    end: list[float] = _pair(0.5, 0.8)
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
    lower: list[float] = _pair(-1.6, -1.6)
    upper: list[float] = _pair(1.6, 1.6)


@dataclass
class TubeConfig:
    """x_d - width_lower(t) < x1 < x_d + width_upper(t), widths from initial to final."""

    kind: str = "tube"
    lower_width: list[float] = _pair(1.0, 1.0)
    upper_width: list[float] = _pair(1.0, 1.0)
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
    """By default the paper's d = [1.5 + 0.3 sin t, 1.8 + 0.9 cos t] [rad/s^2] (Section 4), times scale."""

    offset: list[float] = _pair(1.5, 1.8)
    amplitude: list[float] = _pair(0.3, 0.9)
    phase: list[float] = _pair(0.0, math.pi / 2)
    scale: float = 1.0


@dataclass
class NoDisturbanceConfig(DisturbanceTerms):
    kind: str = "none"
    scale: float = 1.0


@dataclass
class PulseDisturbanceConfig(DisturbanceTerms):
    kind: str = "pulse"
    scale: float = 1.0
    amplitude: list[float] = _pair(2.0, 2.0)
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

    settle_window: float = SETTLE_WINDOW
    settle_tol: float = SETTLE_TOL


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
    seed: int = StudySettings.seed
    plant_spread: float = StudySettings.plant_spread
    parameters: list[str] = field(default_factory=lambda: list(StudySettings.parameters))  #: Table 1 but g_o
    disturbance_amplitude_spread: float = StudySettings.disturbance_amplitude_spread
    disturbance_phase: bool = StudySettings.disturbance_phase
    threads: int = 0  #: 0 = every core (StudySettings.threads = None)
    worst_by: str = StudySettings.worst_by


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
    "controller/nominal": {"base_nominal": NominalConfig, "base_nominal_paper": PaperNominalConfig},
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
