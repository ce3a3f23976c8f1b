"""Every config option composes and builds; bad input is refused naming its key."""

import pytest

from heli_cli.config.build import ConfigError, build_experiment
from heli_cli.config.compose import check_overrides
from heli_cli.overrides import quote_case, split_args

from paths import ROOT

CONF = ROOT / "conf"
GROUPS = ["plant", "controller", "controller/nominal", "reference", "envelope", "disturbance", "sim", "case"]


def options(group):
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


@pytest.mark.parametrize("group,option", [(g, o) for g in GROUPS for o in options(g)])
def test_every_option_composes_and_builds(compose_cfg, group, option):
    value = f'"{option}"' if option.isdigit() else option
    extra = ["reference=constant", "reference.value=[0.2,0.2]"] if group == "envelope" and option == "constant" else []
    cfg = compose_cfg(f"{group}={value}", *extra)
    exp = build_experiment(cfg)
    assert exp.solver.horizon == cfg.sim.T
    if group == "case":
        assert exp.loop.controller.variant == {"1": "full", "2": "no_blf", "3": "no_sat_comp"}[option]
    if group == "controller":
        assert exp.loop.controller.variant == option


def test_every_group_has_options():
    for group in GROUPS:
        assert options(group), group


def test_case_files_set_the_paper_parameters(compose_cfg):
    c3 = build_experiment(compose_cfg('case="3"'))
    assert c3.loop.saturation is None
    assert list(c3.loop.controller.gains.c1) == [10, 18] and list(c3.loop.controller.gains.c2) == [20, 20]
    c1 = build_experiment(compose_cfg('case="1"'))
    assert list(c1.loop.saturation.high) == [24, 24] and list(c1.loop.controller.gains.c1) == [10, 15]


def test_command_line_beats_case_defaults(compose_cfg):
    exp = build_experiment(compose_cfg('case="3"', "controller.c2=[5,5]", "controller=full"))
    assert exp.loop.controller.variant == "full" and list(exp.loop.controller.gains.c2) == [5, 5]


BAD = [
    (["case=4"], "case=4: unknown option; allowed: 1, 2, 3"),
    (["controller=pid"], "controller=pid: unknown option (did you mean pd?); allowed: full, lqr, no_blf, no_sat_comp, pd"),
    (["controller.gains=1"], "controller.gains"),
    (["foo=1"], "foo"),
    (["+foo=1"], "foo: unknown key"),
    (["+controller.rbf.widht=2"], "controller.rbf.widht: unknown key; allowed keys: nodes, width, seed, box"),
    (["+reference.amplitud=[1,1]"], "reference.amplitud: unknown key"),
    (["reference=multisine", "+reference.components.0.freq=1"], "reference.components[0].freq: unknown key"),
    (["sim.dt=abc"], "sim.dt"),
    (["sim.dt=0"], "sim.dt: must be > 0"),
    (["sim.dt=-0.001"], "sim.dt: must be > 0"),
    (["sim.T=0"], "sim.T: must be > 0"),
    (["sim.T=-5"], "sim.T: must be > 0"),
    (["sim.log_every=0"], "sim.log_every: must be >= 1"),
    (["sim.integrator=euler"], "sim.integrator: must be one of rk4, solve_ivp"),
    (["envelope.lower.offset=[2.5,2.5]"], "envelope: lower must be < upper"),
    (["envelope.lower.offset=[1.4,-1.1]"], "envelope: lower must be < upper on the whole horizon; fails first at t = 3.93"),
    (["initial.x1=[2.7,0.8]"], "initial.x1: must be strictly inside the envelope"),
    (["saturation.low=[24,-24]"], "saturation.low: must be < saturation.high"),
    (["plant.K_opp=0.0", "plant.K_opy=0.0"], "controller.nominal: input matrix M(x) is singular"),
    (["controller.nominal.K_oyy=0", "controller.nominal.K_oyp=0"], "controller.nominal: input matrix M(x) is singular"),
    (["controller.rbf.nodes=0"], "controller.rbf.nodes: must be in 1..4096"),
    (["controller.c1=[1]"], "controller.c1: needs 2 values"),
    (["controller.c1=[-1,2]"], "controller.c1: must be > 0"),
    (["plant.M_o=-1"], "plant.M_o: must be > 0"),
    (["disturbance=pulse", "disturbance.t_off=1", "disturbance.t_on=2"], "disturbance.t_off: must be > disturbance.t_on"),
    (["-m", "case=1,2,5"], "case=5: unknown option"),
]


@pytest.mark.parametrize("args,message", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_names_the_key(args, message):
    with pytest.raises(ConfigError) as info:
        check_overrides(quote_case(args))
    text = str(info.value).removeprefix("override: ")
    assert message in text and "\n" not in text


def test_a_no_blf_controller_may_start_outside_the_envelope():
    check_overrides(quote_case(["case=2", "initial.x1=[2.7,0.8]", "sim.T=1"]))


def test_an_initial_output_on_a_bound_up_to_rounding_is_refused():
    # tube lower width 0.6 at t = 0: lower_2 = 1.4 - 0.6 = 0.7999999999999998, x1_2(0) = 0.8
    with pytest.raises(ConfigError, match="initial.x1: must be strictly inside"):
        check_overrides(["envelope=tube", "envelope.lower_width=[0.6,0.6]", "sim.T=1"])


def test_reference_must_stay_inside_for_barrier_controllers():
    with pytest.raises(ConfigError, match="reference: must stay strictly inside"):
        check_overrides(["reference=constant", "reference.value=[2.5,0]"])


def test_case_quoting_and_flag_splitting():
    assert quote_case(["case=1", "-m", "case=1,2,3", "sim.T=1"]) == ['case="1"', "-m", 'case="1","2","3"', "sim.T=1"]
    overrides, flags, info = split_args(["-m", "--config-dir", "x", "a=1", "--cfg", "job"])
    assert overrides == ["a=1"] and flags == {"--config-dir": "x", "--cfg": "job"} and info
