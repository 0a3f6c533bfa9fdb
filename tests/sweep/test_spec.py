"""Sweep specs: the grid, the keys, and errors that name the field and the line."""

from __future__ import annotations

import pytest

from toolkit.config import RunConfig
from toolkit.sim.world import BUNDLED_DIR
from toolkit.sweep import keys
from toolkit.sweep.spec import SpecError, bundled_specs, load_spec, parse_spec_text

GOOD = """\
format: aptk-sweep/1
name: t
closed_loop:
  worlds: [indoor-controlled, outdoor-exploratory]
  families: {indoor: 0-2}
modes: [ap, ep]
seeds: [0, 1]
config: {max_cycles: 5}
vary:
  particles: [5, 10]
"""


def spec(text: str, tmp_path=None):
    return parse_spec_text(text, "s.yaml", base=tmp_path)


def test_grid_is_sources_seeds_vary_modes():
    s = spec(GOOD)
    assert len(s.episodes) == (2 + 3) * 2 * 2 * 2
    assert len({e.key for e in s.episodes}) == len(s.episodes)
    e = s.episodes[0]
    assert (e.source, e.family, e.mode, e.seed, e.varied) == ("indoor-controlled", "bundled", "ap", 0, {"particles": 5})
    assert e.config == {"max_cycles": 5, "particles": 5, "mode": "ap", "seed": 0}
    assert e.world_text and "indoor-controlled" in e.world_text
    gen = [x for x in s.episodes if x.family == "indoor"]
    assert {x.world_seed for x in gen} == {0, 1, 2} and all(x.world_text is None for x in gen)


def test_keys_are_stable_and_change_with_what_changes_the_result(tmp_path, monkeypatch):
    a = {e.label: e.key for e in spec(GOOD).episodes}
    assert a == {e.label: e.key for e in spec(GOOD).episodes}
    b = {e.label: e.key for e in spec(GOOD.replace("max_cycles: 5", "max_cycles: 6")).episodes}
    assert not set(a.values()) & set(b.values())
    # a world file: its content is the key, not its name
    w = tmp_path / "w.yaml"
    text = (BUNDLED_DIR / "indoor-controlled.yaml").read_text()
    w.write_text(text)
    one = spec("closed_loop: {worlds: [w.yaml]}\nmodes: [ap]\n", tmp_path).episodes[0]
    bundled = spec("closed_loop: {worlds: [indoor-controlled]}\nmodes: [ap]\n").episodes[0]
    assert one.key == bundled.key and one.family == "file"
    w.write_text(text.replace("x: 6.6, y: 6.9", "x: 6.5, y: 6.9"))
    assert spec("closed_loop: {worlds: [w.yaml]}\nmodes: [ap]\n", tmp_path).episodes[0].key != bundled.key
    # other models, other keys
    monkeypatch.setattr(keys, "models_version", lambda: "0" * 16)
    assert spec("closed_loop: {worlds: [indoor-controlled]}\nmodes: [ap]\n").episodes[0].key != bundled.key


def test_key_covers_the_runconfig_defaults():
    """A new RunConfig field or default (e.g. a compute profile) changes every key."""
    base = keys.episode_key("closed_loop", "c", {"mode": "ap"}, {}, "m")
    assert base == keys.episode_key("closed_loop", "c", {"mode": "ap"}, {}, "m")
    assert base != keys.episode_key("closed_loop", "c", {"mode": "ap", "particles": 10}, {}, "m")
    assert "max_cycles" in RunConfig().to_dict()


@pytest.mark.parametrize(
    "text,line,words",
    [
        ("closed_loop: {worlds: [indoor-controlled]}\nmodez: [ap]\n", 2, ["modez", "did you mean 'modes'"]),
        (
            "closed_loop: {worlds: [indoor-controlled]}\nvary:\n  particels: [5, 10]\n",
            3,
            ["vary.particels", "did you mean 'particles'"],
        ),
        (
            "closed_loop: {worlds: [indoor-controlled]}\nconfig:\n  max_cycles: many\n",
            3,
            ["config.max_cycles", "'many'"],
        ),
        (
            "closed_loop: {worlds: [indoor-controlled]}\nvary:\n  particles:\n    - 10\n    - 0\n",
            5,
            ["vary.particles[1]", "particles must be in"],
        ),
        ("closed_loop: {worlds: [indoor-controlled]}\nmodes: [ap, xp]\n", 2, ["modes[1]", "unknown mode 'xp'"]),
        ("closed_loop:\n  families:\n    indor: 0-3\n", 3, ["closed_loop.families.indor", "did you mean 'indoor'"]),
        (
            "closed_loop:\n  worlds: [indoor-controlled]\n  familes: {indoor: 1}\n",
            3,
            ["closed_loop.familes", "did you mean 'families'"],
        ),
        ("closed_loop: {worlds: [no-such-world]}\n", 1, ["closed_loop.worlds[0]", "no world 'no-such-world'"]),
        ("closed_loop: {worlds: [indoor-controlled]}\nseeds: 5-2\n", 2, ["seeds", "ends before it starts"]),
        ("closed_loop: {worlds: [indoor-controlled]}\nconfig: {seed: 3}\n", 2, ["config.seed", "seeds:"]),
        ("closed_loop: {worlds: [indoor-controlled]\nmodes: [ap]\n", 2, ["not valid YAML"]),
        (
            "closed_loop: {worlds: [indoor-controlled]}\nconfig: {compute: husky-2091}\n",
            2,
            ["config.compute", "husky-2091"],
        ),
    ],
)
def test_spec_errors_name_field_and_line(text, line, words):
    with pytest.raises(SpecError) as ei:
        spec(text)
    msg = str(ei.value)
    assert msg.startswith(f"s.yaml:{line}"), msg
    for w in words:
        assert w in msg, msg


def test_a_spec_without_episodes_is_refused():
    with pytest.raises(SpecError, match="names no episodes"):
        spec("modes: [ap]\n")


def test_bundled_specs_load():
    names = bundled_specs()
    assert {"table1", "generated", "smoke"} <= set(names)
    t1 = load_spec("table1")
    assert len(t1.episodes) == 2 * 2 * 10
    assert {e.mode for e in t1.episodes} == {"ap", "ep"}


def test_new_generator_families_are_picked_up():
    from toolkit.sim.generate import TEMPLATES

    fam = "\n".join(f"    {t}: 0" for t in TEMPLATES)
    s = spec(f"closed_loop:\n  families:\n{fam}\nmodes: [ap]\n")
    assert sorted(e.family for e in s.episodes) == sorted(TEMPLATES)
