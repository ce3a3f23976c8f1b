"""Build domain objects from a composed config, checking every range on the way.

Every failed check raises ``ConfigError`` whose message names the key and what
is allowed; the CLI prints it as one line and exits with code 2.
"""

from __future__ import annotations

import math

import numpy as np

from heli_cli.config.build_rig import with_digital
from heli_cli.config.controller import build_controller
from heli_cli.config.disturbance import build_disturbance
from heli_cli.config.envelope import build_envelope
from heli_cli.config.experiment import Experiment
from heli_cli.config.identity import KEYS as LABEL_KEYS, labels_of
from heli_cli.config.plant import build_plant
from heli_cli.config.reference import build_reference
from heli_cli.config.values import choice, pair, positive, whole_recorded_steps
from heli_cli.config.plain import PlainNode
from heli_cli.errors import ConfigError
from heli_cli.sim.closed_loop import ClosedLoop, Saturation
from heli_cli.sim.solver import SolverSettings

INTEGRATORS = ("rk4", "solve_ivp")
#: Fraction of the envelope width that "strictly inside" keeps from each bound.
INSIDE_TOLERANCE = 1e-9
RK4_BACKENDS = ("numba", "numpy")
IVP_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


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


def build_saturation(cfg) -> Saturation | None:
    if not cfg.enabled:
        return None
    low, high = pair(cfg.low, "saturation.low"), pair(cfg.high, "saturation.high")
    if np.any(low >= high):
        raise ConfigError("saturation.low", f"must be < saturation.high per channel, got low={low.tolist()} high={high.tolist()}")
    return Saturation(low, high)


def build_solver(cfg) -> SolverSettings:
    integrator = choice(cfg.integrator, "sim.integrator", INTEGRATORS)
    settings = SolverSettings(
        horizon=positive(cfg.T, "sim.T"), dt=positive(cfg.dt, "sim.dt"), log_every=int(cfg.log_every),
        method=integrator, backend=choice(cfg.backend, "sim.backend", RK4_BACKENDS), ivp_method=choice(cfg.ivp_method, "sim.ivp_method", IVP_METHODS),
        rtol=positive(cfg.rtol, "sim.rtol"), atol=positive(cfg.atol, "sim.atol"),
        divergence_threshold=positive(cfg.divergence_threshold, "sim.divergence_threshold"))
    if settings.log_every < 1:
        raise ConfigError("sim.log_every", f"must be >= 1, got {settings.log_every}")
    if settings.output_dt > settings.horizon:
        raise ConfigError("sim.dt", f"dt * log_every ({settings.output_dt}) must not exceed sim.T ({settings.horizon})")
    if not math.isfinite(settings.horizon) or settings.horizon / settings.dt > 1e9:
        raise ConfigError("sim.T", f"T/dt must be at most 1e9 steps, got {settings.horizon / settings.dt:.3g}")
    whole_recorded_steps(settings.horizon, settings.dt, settings.log_every)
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
    for key, child in cfg.items_ex(resolve=False):  # a container node as it is, interpolations unresolved
        if key == "hydra" or not isinstance(child, (DictConfig, ListConfig)) or OmegaConf.is_missing(cfg, key) \
                or cfg[key] is None:
            continue
        if isinstance(child, DictConfig):
            check_schema_keys(child, f"{prefix}{key}.")
        else:
            for i, item in enumerate(child):
                if isinstance(item, DictConfig):
                    check_schema_keys(item, f"{prefix}{key}[{i}].")


#: Scenarios (reference, envelope, horizon, x1(0), barrier or not) whose ``check_envelope`` passed.
_ENVELOPES_CHECKED: set[str] = set()


def build_experiment(cfg, check_keys: bool = True, plain: dict | None = None) -> Experiment:
    """Check every range and build the closed loop of one run.

    ``check_keys=False`` skips ``check_schema_keys`` (for a caller that knows no key was added);
    ``plain``: the config as plain containers when it has no interpolation (``ConfigText.plain``),
    so that it is not converted again.
    """
    from dataclasses import fields

    from heli_cli.config.schema import HeliConfig

    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    allowed = [f.name for f in fields(HeliConfig)]
    given = list(cfg.keys() if plain is None else plain)
    unknown = [k for k in given if k not in allowed and k != "hydra"]
    if unknown:
        raise ConfigError(str(unknown[0]), f"unknown key; allowed keys: {', '.join(allowed)}")
    missing = [k for k in allowed if k not in given and k not in (*LABEL_KEYS, "objective")]  # a snapshot from before them
    if missing:
        raise ConfigError(missing[0], "missing: every node of heli's config is required")
    if check_keys:
        check_schema_keys(cfg)
    try:  # interpolations: ${oc.env:...}, ${sim.T} loops, values of the wrong type
        values = ({k: v for k, v in plain.items() if k != "hydra"} if plain is not None else
                  {k: OmegaConf.to_container(cfg[k], resolve=True) if OmegaConf.is_config(cfg[k]) else cfg[k]
                   for k in cfg.keys() if k != "hydra"})
    except OmegaConfBaseException as exc:
        key = getattr(exc, "full_key", None) or "config"
        raise ConfigError(key, str(exc).splitlines()[0]) from exc
    check_values(values)
    labels_of(values)
    if plain is not None:  # the same values, read without OmegaConf's per-read validation
        cfg = PlainNode(plain)
    plant = build_plant(cfg.plant)
    reference = build_reference(cfg.reference)
    envelope = build_envelope(cfg.envelope, reference)
    controller = build_controller(cfg.controller, plant)
    loop = ClosedLoop(plant, controller, reference, envelope, build_disturbance(cfg.disturbance), build_saturation(cfg.saturation))
    solver = build_solver(cfg.sim)
    loop = with_digital(cfg, loop, solver)
    x1_0 = pair(cfg.initial.x1, "initial.x1")
    scenario = repr((values["reference"], values["envelope"], values["sim"]["T"], values["sim"]["dt"],
                     values["initial"]["x1"], controller.uses_barrier))
    if scenario not in _ENVELOPES_CHECKED:  # a sweep over gains or seeds checks its envelope once
        check_envelope(loop, solver, x1_0)
        if len(_ENVELOPES_CHECKED) > 1024:
            _ENVELOPES_CHECKED.clear()
        _ENVELOPES_CHECKED.add(scenario)
    m = controller.nodes
    s0 = loop.pack(x1_0, pair(cfg.initial.x2, "initial.x2"), np.full((m, 2), float(cfg.initial.W)), float(cfg.initial.Dhat))
    return Experiment(loop, s0, solver, positive(cfg.metrics.settle_window, "metrics.settle_window", allow_zero=True),
                      positive(cfg.metrics.settle_tol, "metrics.settle_tol"))
