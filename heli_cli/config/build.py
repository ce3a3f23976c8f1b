"""Build domain objects from a composed config, checking every range on the way.

Every failed check raises ``ConfigError`` whose message names the key and what
is allowed; the CLI prints it as one line and exits with code 2.
"""

from __future__ import annotations

import math

import numpy as np

from heli_cli.config.experiment import Experiment
from heli_cli.errors import KeyedError
from heli_cli.control.adaptive import VARIANTS, AdaptiveController, AdaptiveGains
from heli_cli.control.baselines import ComputedTorquePD, ReferenceLQR
from heli_cli.control.rbf import RBFNetwork
from heli_cli.model.plant import PlantParams, input_matrix_determinant_bound
from heli_cli.scenario import disturbance as dist
from heli_cli.scenario.envelope import Bounds, Tube
from heli_cli.scenario.reference import Reference
from heli_cli.scenario.signals import Constant, SmoothRamp, SmoothStep, Sinusoid, SumOfSinusoids, SumShape
from heli_cli.sim.closed_loop import ClosedLoop, Saturation
from heli_cli.sim.solver import SolverSettings

INTEGRATORS = ("rk4", "solve_ivp")
#: Fraction of the envelope width that "strictly inside" keeps from each bound.
INSIDE_TOLERANCE = 1e-9
RK4_BACKENDS = ("numba", "numpy")
IVP_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


class ConfigError(KeyedError):
    """A config value out of its allowed range; ``key`` is its dotted path."""


def _pair(value, key: str, allow_inf: bool = False) -> np.ndarray:
    arr = np.asarray(list(value), dtype=float)
    if arr.shape != (2,):
        raise ConfigError(key, f"needs 2 values (pitch, yaw), got {len(arr)}")
    if np.any(np.isnan(arr)) or (not allow_inf and not np.all(np.isfinite(arr))):
        raise ConfigError(key, f"must be finite, got {list(value)}")
    return arr


def _positive(value, key: str, allow_zero: bool = False, allow_inf: bool = False) -> float:
    v = float(value)
    ok = v >= 0 if allow_zero else v > 0
    if not ok or math.isnan(v):
        raise ConfigError(key, f"must be {'>= 0' if allow_zero else '> 0'}, got {value}")
    if math.isinf(v) and not allow_inf:
        raise ConfigError(key, f"must be finite, got {value}")
    return v


#: Keys (by their last name) where ``inf`` means something: a tube's time constants ``tau``,
#: ``tau_lower``, ``tau_upper`` = inf keep its width; a pulse with ``t_off = inf`` is a step that never ends.
INF_ALLOWED = ("tau", "tau_lower", "tau_upper", "t_off")
#: Keys (by their last name) that seed a random generator: whole numbers in 0..SEED_MAX.
SEED_KEYS = ("seed",)
SEED_MAX = 2**63 - 1


def check_values(node, key: str = "") -> None:
    """Every float of a resolved config is finite (but ``INF_ALLOWED`` keys may be inf) and every seed in 0..2^63-1.

    One walk over the whole config, so a key added to any schema is covered too.
    """
    leaf = key.rsplit(".", 1)[-1].split("[", 1)[0]
    if isinstance(node, dict):
        for k, v in node.items():
            check_values(v, f"{key}.{k}" if key else str(k))
    elif isinstance(node, (list, tuple)):
        for i, v in enumerate(node):
            check_values(v, f"{key}[{i}]")
    elif isinstance(node, bool):
        return
    elif isinstance(node, float) and (math.isnan(node) or (math.isinf(node) and leaf not in INF_ALLOWED)):
        allowed = "finite or inf" if leaf in INF_ALLOWED else "finite"
        raise ConfigError(key, f"must be {allowed}, got {node}")
    elif leaf in SEED_KEYS and isinstance(node, int) and not 0 <= node <= SEED_MAX:
        raise ConfigError(key, f"must be a whole number in 0..2^63-1, got {node}")


def _positive_pair(value, key: str, allow_zero: bool = False, allow_inf: bool = False) -> np.ndarray:
    arr = _pair(value, key, allow_inf)
    for v in arr:
        _positive(v, key, allow_zero, allow_inf)
    return arr


def _choice(value, key: str, allowed) -> str:
    if value not in allowed:
        raise ConfigError(key, f"must be one of {', '.join(allowed)}, got {value!r}")
    return value


def build_plant(cfg, key: str = "plant") -> PlantParams:
    """Table 1 parameters; inertias and mass must be positive, the rest finite."""
    values = {name: float(cfg[name]) for name in PlantParams.names()}
    for name in ("J_opp", "J_oyy", "M_o"):
        _positive(values[name], f"{key}.{name}")
    for name in ("D_opp", "D_oyy", "l_o", "g_o"):
        _positive(values[name], f"{key}.{name}", allow_zero=True)
    for name, v in values.items():
        if not math.isfinite(v):
            raise ConfigError(f"{key}.{name}", f"must be finite, got {v}")
    return PlantParams(**values)


def build_nominal(cfg, plant: PlantParams) -> PlantParams:
    """The controller's model: the plant with the non-null ``controller.nominal`` fields."""
    nominal = plant.with_overrides(**{n: cfg.get(n) for n in PlantParams.names()})
    nominal = build_plant(vars(nominal), key="controller.nominal")
    if input_matrix_determinant_bound(nominal) < 1e-12:
        raise ConfigError("controller.nominal", "input matrix M(x) is singular: K_opp*K_oyy - K_opy*K_oyp must be non-zero")
    return nominal


def _sinusoid(cfg, key: str) -> Sinusoid:
    return Sinusoid(_pair(cfg.offset, f"{key}.offset"), _pair(cfg.amplitude, f"{key}.amplitude"),
                    _pair(cfg.omega, f"{key}.omega"), _pair(cfg.phase, f"{key}.phase"))


def build_reference(cfg) -> Reference:
    """The option's own shape plus its smooth ``steps`` and ``ramps`` (none: the shape itself)."""
    reference = _option_reference(cfg)
    terms = _reference_terms(cfg) if "steps" in cfg else []
    return Reference(SumShape((reference.shape, *terms))) if terms else reference


def _reference_terms(cfg) -> list:
    terms = []
    for i, c in enumerate(cfg.steps):
        key = f"reference.steps[{i}]"
        terms.append(SmoothStep(np.zeros(2), _pair(c.height, f"{key}.height"), _finite(c.start, f"{key}.start"),
                                _positive(c.duration, f"{key}.duration")))
    for i, c in enumerate(cfg.ramps):
        key = f"reference.ramps[{i}]"
        terms.append(SmoothRamp(_pair(c.rate, f"{key}.rate"), _finite(c.start, f"{key}.start"),
                                _positive(c.duration, f"{key}.duration", allow_zero=True), _positive(c.rise, f"{key}.rise")))
    return terms


def _finite(value, key: str) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(key, f"must be finite, got {value}")
    return v


def _option_reference(cfg) -> Reference:
    kind = _choice(cfg.kind, "reference.kind", ("sinusoid", "constant", "smooth_step", "multisine"))
    if kind == "sinusoid":
        return Reference(_sinusoid(cfg, "reference"))
    if kind == "constant":
        return Reference(Constant(_pair(cfg.value, "reference.value")))
    if kind == "smooth_step":
        return Reference(SmoothStep(_pair(cfg.start, "reference.start"), _pair(cfg.end, "reference.end"),
                                    float(cfg.t0), _positive(cfg.duration, "reference.duration")))
    if len(cfg.components) == 0:
        raise ConfigError("reference.components", "needs at least one component")
    parts = [(f"reference.components[{i}]", c) for i, c in enumerate(cfg.components)]
    return Reference(SumOfSinusoids(
        _pair(cfg.offset, "reference.offset"),
        np.array([_pair(c.amplitude, f"{k}.amplitude") for k, c in parts]),
        np.array([_pair(c.omega, f"{k}.omega") for k, c in parts]),
        np.array([_pair(c.phase, f"{k}.phase") for k, c in parts])))


def build_envelope(cfg, reference: Reference):
    kind = _choice(cfg.kind, "envelope.kind", ("sinusoid", "constant", "tube"))
    if kind == "sinusoid":
        return Bounds(_sinusoid(cfg.lower, "envelope.lower"), _sinusoid(cfg.upper, "envelope.upper"))
    if kind == "constant":
        return Bounds(Constant(_pair(cfg.lower, "envelope.lower")), Constant(_pair(cfg.upper, "envelope.upper")))
    lo = _positive_pair(cfg.lower_width, "envelope.lower_width")
    up = _positive_pair(cfg.upper_width, "envelope.upper_width")
    lo_f = lo if cfg.final_lower_width is None else _positive_pair(cfg.final_lower_width, "envelope.final_lower_width")
    up_f = up if cfg.final_upper_width is None else _positive_pair(cfg.final_upper_width, "envelope.final_upper_width")
    tau = _positive(cfg.tau, "envelope.tau", allow_inf=True)
    tau_lo = np.full(2, tau) if cfg.get("tau_lower") is None else _positive_pair(cfg.tau_lower, "envelope.tau_lower", allow_inf=True)
    tau_up = np.full(2, tau) if cfg.get("tau_upper") is None else _positive_pair(cfg.tau_upper, "envelope.tau_upper", allow_inf=True)
    return Tube(reference, lo, up, lo_f, up_f, tau, tau_lo, tau_up)


AXES = {"pitch": (1.0, 0.0), "yaw": (0.0, 1.0)}


def _pulse_term(cfg, key: str) -> dist.Pulse:
    """One ``disturbance.pulses[i]`` entry: amplitude [rad/s^2] along its axis or direction vector."""
    if (cfg.axis is None) == (cfg.direction is None):
        raise ConfigError(f"{key}.axis", "give exactly one of axis (pitch, yaw) or direction ([pitch, yaw])")
    if cfg.axis is not None:
        direction = np.array(AXES[_choice(cfg.axis, f"{key}.axis", tuple(AXES))])
    else:
        direction = _pair(cfg.direction, f"{key}.direction")
    amplitude = float(cfg.amplitude)
    start = float(cfg.start)
    if not (math.isfinite(amplitude) and math.isfinite(start)):
        raise ConfigError(f"{key}.amplitude", f"amplitude and start must be finite, got {cfg.amplitude}, {cfg.start}")
    duration = _positive(cfg.duration, f"{key}.duration")
    edge = _choice(cfg.edge, f"{key}.edge", dist.EDGES)
    eps = _positive(cfg.eps, f"{key}.eps") if edge == "tanh" else 0.0
    return dist.Pulse(amplitude * direction, start, start + duration, edge=edge, eps=eps)


def _disturbance_terms(cfg) -> list:
    """The terms every disturbance option may add: bias, pulses, noise (none by default)."""
    terms = []
    bias = _pair(cfg.bias, "disturbance.bias")
    if np.any(bias != 0.0):
        terms.append(dist.Bias(bias))
    terms += [_pulse_term(p, f"disturbance.pulses[{i}]") for i, p in enumerate(cfg.pulses)]
    noise = _positive_pair(cfg.noise.std, "disturbance.noise.std", allow_zero=True)
    if np.any(noise > 0):
        terms.append(_noise(cfg.noise, "disturbance.noise", 1.0))
    return terms


def _noise(cfg, key: str, scale: float):
    components = int(cfg.components)
    if components < 1:
        raise ConfigError(f"{key}.components", f"must be >= 1, got {components}")
    return dist.band_limited_noise(_positive_pair(cfg.std, f"{key}.std", allow_zero=True),
                                   _positive(cfg.cutoff, f"{key}.cutoff"), components, int(cfg.seed), scale)


def build_disturbance(cfg):
    """scale * (the option's own shape + bias + pulses + noise) [rad/s^2].

    Without extra terms the object is the option's own, so the presets give
    the numbers they gave before terms existed, bit for bit.
    """
    scale = float(cfg.scale)
    if not math.isfinite(scale):
        raise ConfigError("disturbance.scale", f"must be finite, got {cfg.scale}")
    terms = _disturbance_terms(cfg) if "pulses" in cfg else []
    if not terms:
        return _option_disturbance(cfg, scale)
    return dist.Sum((_option_disturbance(cfg, 1.0), *terms), scale)


def _option_disturbance(cfg, scale: float):
    kind = _choice(cfg.kind, "disturbance.kind", ("sinusoid", "none", "pulse", "noise", "sinusoid_plus_pulse"))
    if kind == "sinusoid":
        return dist.ShapeDisturbance(_sinusoid(cfg, "disturbance"), scale)
    if kind == "none":
        return dist.ShapeDisturbance(Constant(np.zeros(2)), scale)
    if kind == "sinusoid_plus_pulse":
        t_on, t_off = float(cfg.t_on), float(cfg.t_off)
        if not t_off > t_on:
            raise ConfigError("disturbance.t_off", f"must be > disturbance.t_on ({t_on}), got {t_off}")
        magnitude = _positive(cfg.pulse_magnitude, "disturbance.pulse_magnitude", allow_zero=True)
        pulse = dist.Pulse(magnitude * _pair(cfg.pulse_direction, "disturbance.pulse_direction"), t_on, t_off)
        return dist.Sum((dist.ShapeDisturbance(_sinusoid(cfg, "disturbance")), pulse), scale)
    if kind == "pulse":
        t_on, t_off = float(cfg.t_on), float(cfg.t_off)
        if not t_off > t_on:
            raise ConfigError("disturbance.t_off", f"must be > disturbance.t_on ({t_on}), got {t_off}")
        return dist.Pulse(_pair(cfg.amplitude, "disturbance.amplitude"), t_on, t_off, scale)
    return _noise(cfg, "disturbance", scale)


BASELINES = ("pd", "lqr")


def build_controller(cfg, plant: PlantParams):
    variant = _choice(cfg.variant, "controller.variant", VARIANTS + BASELINES)
    if variant == "pd":
        return ComputedTorquePD(_positive_pair(cfg.kp, "controller.kp"), _positive_pair(cfg.kd, "controller.kd"),
                                build_nominal(cfg.nominal, plant))
    if variant == "lqr":
        q = np.asarray(list(cfg.q), dtype=float)
        if q.shape != (4,) or np.any(q < 0) or not np.all(np.isfinite(q)):
            raise ConfigError("controller.q", f"needs 4 values >= 0 (z1 pitch, z1 yaw, rate pitch, rate yaw), got {list(cfg.q)}")
        r = _positive_pair(cfg.r, "controller.r")
        nominal = build_nominal(cfg.nominal, plant)
        try:
            return ReferenceLQR.design(nominal, q, r, float(cfg.trim_pitch))
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise ConfigError("controller.q", f"no stabilising LQR solution for these weights ({exc})") from exc
    gains = AdaptiveGains(
        c1=_positive_pair(cfg.c1, "controller.c1"), c2=_positive_pair(cfg.c2, "controller.c2"),
        gamma=_positive_pair(cfg.gamma, "controller.gamma"),
        Gamma1=_positive(cfg.Gamma1, "controller.Gamma1", allow_zero=True),
        eta1=_positive(cfg.eta1, "controller.eta1", allow_zero=True),
        Gamma2=_positive(cfg.Gamma2, "controller.Gamma2", allow_zero=True),
        eta2=_positive(cfg.eta2, "controller.eta2", allow_zero=True),
        d0=_positive(cfg.d0, "controller.d0"), j=_positive(cfg.j, "controller.j", allow_zero=True))
    rbf = cfg.rbf
    nodes = int(rbf.nodes)
    if not 1 <= nodes <= 4096:
        raise ConfigError("controller.rbf.nodes", f"must be in 1..4096, got {nodes}")
    box = {k: _positive(rbf.box[k], f"controller.rbf.box.{k}", allow_zero=True)
           for k in ("x1", "x2", "xd_dot", "xd_ddot", "alpha")}
    network = RBFNetwork.uniform_in_box(nodes, _positive(rbf.width, "controller.rbf.width"), box, int(rbf.seed))
    return AdaptiveController(variant, gains, network, build_nominal(cfg.nominal, plant))


def build_saturation(cfg) -> Saturation | None:
    if not cfg.enabled:
        return None
    low, high = _pair(cfg.low, "saturation.low"), _pair(cfg.high, "saturation.high")
    if np.any(low >= high):
        raise ConfigError("saturation.low", f"must be < saturation.high per channel, got low={low.tolist()} high={high.tolist()}")
    return Saturation(low, high)


def build_solver(cfg) -> SolverSettings:
    integrator = _choice(cfg.integrator, "sim.integrator", INTEGRATORS)
    settings = SolverSettings(
        horizon=_positive(cfg.T, "sim.T"), dt=_positive(cfg.dt, "sim.dt"), log_every=int(cfg.log_every),
        method=integrator, backend=_choice(cfg.backend, "sim.backend", RK4_BACKENDS), ivp_method=_choice(cfg.ivp_method, "sim.ivp_method", IVP_METHODS),
        rtol=_positive(cfg.rtol, "sim.rtol"), atol=_positive(cfg.atol, "sim.atol"),
        divergence_threshold=_positive(cfg.divergence_threshold, "sim.divergence_threshold"))
    if settings.log_every < 1:
        raise ConfigError("sim.log_every", f"must be >= 1, got {settings.log_every}")
    if settings.output_dt > settings.horizon:
        raise ConfigError("sim.dt", f"dt * log_every ({settings.output_dt}) must not exceed sim.T ({settings.horizon})")
    if not math.isfinite(settings.horizon) or settings.horizon / settings.dt > 1e9:
        raise ConfigError("sim.T", f"T/dt must be at most 1e9 steps, got {settings.horizon / settings.dt:.3g}")
    return settings


def check_envelope(loop: ClosedLoop, settings: SolverSettings, x1_0: np.ndarray) -> None:
    """lower < upper on the whole horizon; for barrier controllers also lower < x_d < upper
    and the initial output strictly inside (the barrier is undefined elsewhere)."""
    n = min(int(settings.horizon / settings.dt), 200_000)
    t = np.linspace(0.0, settings.horizon, n + 1)
    lower, upper, _, _ = loop.envelope.evaluate(t)
    bad = np.nonzero(np.any(lower >= upper, axis=-1))[0]
    if bad.size:
        raise ConfigError("envelope", f"lower must be < upper on the whole horizon; fails first at t = {t[bad[0]]:.4g} s")
    if not loop.controller.uses_barrier:
        return
    xd, _, _ = loop.reference.evaluate(t)
    # "strictly" with a relative margin: a point on a bound up to rounding (e.g. 1.4 - 0.6 vs 0.8)
    # would pass an exact test and make phi = 1/(ka^2 - z1^2) blow up
    tol = INSIDE_TOLERANCE * (upper - lower)
    bad = np.nonzero(np.any((xd <= lower + tol) | (xd >= upper - tol), axis=-1))[0]
    if bad.size:
        raise ConfigError("reference", f"must stay strictly inside the envelope for a barrier controller; leaves it at t = {t[bad[0]]:.4g} s")
    if np.any(x1_0 <= lower[0] + tol[0]) or np.any(x1_0 >= upper[0] - tol[0]):
        raise ConfigError("initial.x1", f"must be strictly inside the envelope for a barrier controller: "
                          f"lower(0)={lower[0].round(4).tolist()} < x1(0)={x1_0.tolist()} < upper(0)={upper[0].round(4).tolist()}")


def check_schema_keys(cfg, prefix: str = "") -> None:
    """Refuse keys a node's schema does not have.

    Hydra's ``+key=value`` appends even to a structured node, so a typo written
    with ``+`` (or a ``_target_``) would otherwise pass composition silently.
    """
    from dataclasses import fields, is_dataclass

    from omegaconf import DictConfig, ListConfig, OmegaConf

    schema = OmegaConf.get_type(cfg)
    if is_dataclass(schema):
        allowed = [f.name for f in fields(schema)]
        extra = [k for k in cfg.keys() if k not in allowed]
        if extra:
            raise ConfigError(f"{prefix}{extra[0]}", f"unknown key; allowed keys: {', '.join(allowed)}")
    for key in cfg.keys():
        if key == "hydra":
            continue
        child = cfg._get_node(key)
        if isinstance(child, DictConfig) and not child._is_none():
            check_schema_keys(child, f"{prefix}{key}.")
        elif isinstance(child, ListConfig) and not child._is_none():
            for i, item in enumerate(child):
                if isinstance(item, DictConfig):
                    check_schema_keys(item, f"{prefix}{key}[{i}].")


#: Scenarios (reference, envelope, horizon, x1(0), barrier or not) whose ``check_envelope`` passed.
_ENVELOPES_CHECKED: set[str] = set()


def build_experiment(cfg, check_keys: bool = True) -> Experiment:
    """Check every range and build the closed loop of one run.

    ``check_keys=False`` skips ``check_schema_keys`` (for a caller that knows no key was added).
    """
    from dataclasses import fields

    from heli_cli.config.schema import HeliConfig

    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    allowed = [f.name for f in fields(HeliConfig)]
    unknown = [k for k in cfg.keys() if k not in allowed and k != "hydra"]
    if unknown:
        raise ConfigError(str(unknown[0]), f"unknown key; allowed keys: {', '.join(allowed)}")
    missing = [k for k in allowed if k not in cfg]
    if missing:
        raise ConfigError(missing[0], "missing: every node of heli's config is required")
    if check_keys:
        check_schema_keys(cfg)
    try:  # interpolations: ${oc.env:...}, ${sim.T} loops, values of the wrong type
        values = {k: OmegaConf.to_container(cfg[k], resolve=True) if OmegaConf.is_config(cfg[k]) else cfg[k]
                  for k in cfg.keys() if k != "hydra"}
    except OmegaConfBaseException as exc:
        key = getattr(exc, "full_key", None) or "config"
        raise ConfigError(key, str(exc).splitlines()[0]) from exc
    check_values(values)
    plant = build_plant(cfg.plant)
    reference = build_reference(cfg.reference)
    envelope = build_envelope(cfg.envelope, reference)
    controller = build_controller(cfg.controller, plant)
    loop = ClosedLoop(plant, controller, reference, envelope, build_disturbance(cfg.disturbance), build_saturation(cfg.saturation))
    solver = build_solver(cfg.sim)
    from heli_cli.config.build_rig import with_digital  # the rig's keys (controller.sample_time, sensors, actuator)

    loop = with_digital(cfg, loop, solver)
    x1_0 = _pair(cfg.initial.x1, "initial.x1")
    scenario = repr((values["reference"], values["envelope"], values["sim"]["T"], values["sim"]["dt"],
                     values["initial"]["x1"], controller.uses_barrier))
    if scenario not in _ENVELOPES_CHECKED:  # a sweep over gains or seeds checks its envelope once
        check_envelope(loop, solver, x1_0)
        if len(_ENVELOPES_CHECKED) > 1024:
            _ENVELOPES_CHECKED.clear()
        _ENVELOPES_CHECKED.add(scenario)
    m = controller.nodes
    s0 = loop.pack(x1_0, _pair(cfg.initial.x2, "initial.x2"), np.full((m, 2), float(cfg.initial.W)), float(cfg.initial.Dhat))
    return Experiment(loop, s0, solver, _positive(cfg.metrics.settle_window, "metrics.settle_window", allow_zero=True),
                      _positive(cfg.metrics.settle_tol, "metrics.settle_tol"))
