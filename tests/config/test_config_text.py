"""A job's config texts and plan from one container conversion (``ConfigText``, ``PlainNode``) are those
of the composed ``DictConfig``: the same YAML bytes, the same config hash, the same plan or the same error.

The references are OmegaConf's own: ``OmegaConf.to_yaml`` of the config, the hash as it was computed
before (a masked copy without the labels, resolved and sorted), and plans built by reading the
``DictConfig`` itself.
"""

from __future__ import annotations

import hashlib
import pickle

import pytest
from omegaconf import OmegaConf

from heli_cli.config.compose import compose_config
from heli_cli.config.identity import KEYS as LABEL_KEYS
from heli_cli.config.plan import build_plan, config_hash
from heli_cli.config.yaml_text import ConfigText

CONFIGS = [
    [], ['case="2"'], ['case="3"', "controller=no_blf"], ["controller=pd"], ["controller=lqr", "plant=quanser"],
    ["envelope=tube", "envelope.tau=inf"], ["disturbance=paper_plus_pulse", "sensors=encoder", "controller.sample_time=0.002"], ["mc=robust", "mc.n=4"],
    ["name=base", "tags=[paper,x]", "notes='a: b, c'"], ["reference=multisine", "sim=ivp"], ["controller.c1=[3,4]", "sim.T=2"],
]


def _old_hash(cfg) -> str:
    """``config_hash`` as it was before ``ConfigText``: a masked copy without the labels, ``OmegaConf.to_yaml``
    (and without ``objective``, which came later: the hash of a config that sets none is the one before it)."""
    kept = [k for k in cfg.keys() if k not in (*LABEL_KEYS, "objective")]
    masked = OmegaConf.masked_copy(cfg, kept) if len(kept) != len(cfg) else cfg
    return hashlib.sha256(OmegaConf.to_yaml(masked, resolve=True, sort_keys=True).encode()).hexdigest()[:16]


@pytest.mark.parametrize("overrides", CONFIGS, ids=lambda o: " ".join(o) or "default")
def test_one_conversion_gives_omegaconfs_texts_and_the_old_hash(overrides):
    cfg = compose_config(*overrides)
    text = ConfigText(cfg)
    assert text.plain is not None  # heli's own configs have no interpolation
    assert text.as_written() == OmegaConf.to_yaml(cfg)
    assert text.resolved() == OmegaConf.to_yaml(cfg, resolve=True)
    assert config_hash(cfg, text) == config_hash(cfg) == _old_hash(cfg)


def test_a_config_with_interpolations_is_converted_per_text():
    """``sim.T=${sim.dt}``: as written keeps the interpolation, resolved has the value; the hash is the old one."""
    cfg = compose_config("sim.T=${sim.dt}")
    text = ConfigText(cfg)
    assert text.plain is None
    assert "T: ${sim.dt}" in text.as_written() and text.as_written() == OmegaConf.to_yaml(cfg)
    assert text.resolved() == OmegaConf.to_yaml(cfg, resolve=True) and "${" not in text.resolved()
    assert config_hash(cfg) == _old_hash(cfg) == config_hash(compose_config(f"sim.T={cfg.sim.dt}"))


def _plan_reading_the_dictconfig(cfg):
    """The plan built as before ``PlainNode``: every builder reads the DictConfig (no plain containers)."""

    class NoPlain(ConfigText):
        def __init__(self, cfg):
            super().__init__(cfg)
            self.plain = None

    return build_plan(cfg, text=NoPlain(cfg))


@pytest.mark.parametrize("overrides", CONFIGS, ids=lambda o: " ".join(o) or "default")
def test_a_plan_from_plain_containers_is_the_plan_from_the_dictconfig(overrides):
    cfg = compose_config(*overrides, "rerun.enabled=true")
    plain, slow = build_plan(cfg), _plan_reading_the_dictconfig(cfg)
    assert pickle.dumps(plain) == pickle.dumps(slow)


@pytest.mark.parametrize("bad, key", [(["controller.c1=[3]"], "controller.c1"), (["sim.dt=-1"], "sim.dt"),
                                      (["mc.n=-2"], "mc.n"), (["rerun.max_points=1"], "rerun.max_points"),
                                      (["envelope.lower.kind=banana"], "envelope.lower.kind")])
def test_a_bad_value_is_the_same_error_either_way(bad, key):
    from heli_cli.errors import ConfigError

    cfg = compose_config(*bad)
    with pytest.raises(ConfigError) as fast:
        build_plan(cfg)
    with pytest.raises(ConfigError) as slow:
        _plan_reading_the_dictconfig(cfg)
    assert str(fast.value) == str(slow.value) and fast.value.key == key


def test_an_added_key_is_still_refused_by_the_schema_walk():
    from heli_cli.errors import ConfigError

    cfg = compose_config("+controller.typo=1.0")

    with pytest.raises(ConfigError, match="controller.typo"):
        build_plan(cfg)


def test_fragments_give_the_text_of_the_whole_mapping():
    """Mappings sharing values with a base (the same objects, at any depth) and differing in others, nested under
    a key or not, sorted or not, without some keys: the text is ``yaml.dump`` of the whole, byte for byte
    (strings that need quoting, lines long enough to wrap, unicode, special floats, empty containers)."""
    import hypothesis.strategies as st
    import yaml
    from hypothesis import given, settings

    from heli_cli.config.yaml_text import Fragments, _dumper

    def dump(container, sort_keys):
        return yaml.dump(container, default_flow_style=False, allow_unicode=True, sort_keys=sort_keys, Dumper=_dumper())

    scalars = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.sampled_from(
        ["true", "1", "1.5e3", "null", "~", "", "a: b", "# c", "x=" + "ab," * 40, "τ ∞", "[1,2]", "-", "yes"]), st.text(max_size=12))
    keys = st.text(min_size=1, max_size=6)
    values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                          st.dictionaries(keys, inner, max_size=3)), max_leaves=8)
    mappings = st.dictionaries(keys, values, max_size=5)

    def paths(node, above=()):
        """Every path to a value inside nested dicts."""
        for key, value in node.items():
            yield above + (key,)
            if isinstance(value, dict):
                yield from paths(value, above + (key,))

    def replaced(node, path, value):
        """``node`` with the value at ``path`` replaced: new dicts along the path, every other value shared
        (as ``config.plain.PlainJobs`` makes a job from its base)."""
        if len(path) == 1:
            return {**node, path[0]: value}
        return {**node, path[0]: replaced(node[path[0]], path[1:], value)}

    @settings(max_examples=120, deadline=None)
    @given(mappings, mappings, st.booleans(), st.sampled_from([None, "hydra"]), st.data())
    def same(base, changed, sort_keys, nest, data):
        job = dict(base)
        for key in changed:  # some of the base's values replaced by others (new objects), some keys added
            if data.draw(st.booleans()):
                job[key] = changed[key]
        for path in data.draw(st.lists(st.sampled_from(list(paths(base)) or [("x",)]), max_size=3)):
            try:  # a value deep inside a shared mapping replaced, its siblings still the base's objects
                job = replaced(job, path, data.draw(values))
            except (KeyError, TypeError):  # the path is gone: a value above it was replaced already
                pass
        without = set(data.draw(st.lists(st.sampled_from(sorted(job) or ["x"]), max_size=2)))
        fragments = Fragments(base, nest=nest)
        for _ in range(2):  # the second time from the kept texts
            kept = {k: v for k, v in job.items() if k not in without}
            want = dump({nest: kept} if nest else kept, sort_keys)
            assert fragments.dump(job, sort_keys=sort_keys, without=without) == want

    same()


@pytest.mark.parametrize("key", ["\r", "k" * 130], ids=["not printable", "longer than 128"])
@pytest.mark.parametrize("nest", [None, "hydra"])
def test_fragments_write_a_changed_mapping_under_an_explicit_key_as_yaml_does(key, nest):
    """A key PyYAML writes as an explicit one (``? key`` then ``: value``) holding a changed mapping: its text is the
    dump of the whole, not a ``key:`` line with the entries below it."""
    import yaml

    from heli_cli.config.yaml_text import Fragments, _dumper

    job = {key: {"0": None, "1": None}, "b": 1}
    fragments = Fragments({"b": 1}, nest=nest)
    for sort_keys in (False, True):
        want = yaml.dump({nest: job} if nest else job, default_flow_style=False, allow_unicode=True,
                         sort_keys=sort_keys, Dumper=_dumper())
        assert fragments.dump(job, sort_keys=sort_keys) == want
