"""The pipeline core's wiring: AP/EP detector sets, re-analysis, timings, policy, goals."""

import math

import pytest

from toolkit.config import RunConfig
from toolkit.errors import ConfigError
from toolkit.pipeline.core import Pipeline, PipelineError, grid_resolution_for

from pipeline_fakes import FakeBank, FakeGrounder, FakeLifter, FakeMap, frame


def make(mode):
    bank, m = FakeBank(), FakeMap()
    p = Pipeline(RunConfig(mode=mode, particles=2), (-2.0, -2.0, 10.0, 10.0), grounder=FakeGrounder(), bank=bank,
                 lifter=FakeLifter(), semantic_map=m)
    return p, bank, m


def test_step_before_an_instruction_is_an_error():
    p, _, _ = make("ap")
    with pytest.raises(PipelineError, match="instruct"):
        p.step(frame())


def test_ap_runs_only_the_instruction_detectors_and_ep_runs_all():
    p, bank, m = make("ap")
    r = p.instruct("retrieve the ball inside the box", 0)
    assert r.detectors == ("ball", "box") and r.mapped_classes == {"ball", "box"}
    assert m.detection == [{"ball": 0.7, "box": 0.7}]  # the map is told how reliably they find each class
    assert [str(a) for a in m.annotations] == ["exists(ball)", "inside(ball, box)"]
    res = p.step(frame())
    assert bank.calls[-1] == ("ball", "box")
    assert m.observed[-1] == (("ball", "box"), frozenset({"ball", "box"}))
    assert res.mode == "ap" and res.detectors == ("ball", "box") and len(res.observations) == 2
    for stage in ("predict", "detect", "lift", "map", "hypotheses", "behavior", "policy", "cycle"):
        assert stage in res.timings_s and res.timings_s[stage] >= 0
    assert res.timings_s["cycle"] >= res.timings_s["detect"]
    assert res.worlds == 2 and res.detected_objects == 1

    e, ebank, em = make("ep")
    e.instruct("retrieve the ball inside the box", 0)
    e.step(frame())
    assert ebank.calls[-1] == ebank.names
    assert em.observed[-1][1] == frozenset(ebank.names)


def test_policy_prefers_the_near_hypothesis_and_sets_a_goal_next_to_it():
    p, _, _ = make("ap")
    p.instruct("retrieve the ball inside the box", 0)
    res = p.step(frame())
    b = res.behavior
    # psi(~1.5 m) * 0.4 beats psi(~8 m) * 0.6
    assert b.target == "p0" and b.target_is_predicted and math.isclose(b.probability, 0.4)
    gx, gy, gyaw = b.goal
    assert 0.8 < math.hypot(gx - 2.0, gy - 1.0) < 2.2
    assert abs(math.atan2(1.0 - gy, 2.0 - gx) - gyaw) < 1e-9
    res = p.step(frame(1, x=6.0, y=5.0))  # from near the far one, the far one wins
    assert res.behavior.target == "p1"


def test_second_instruction_reanalyzes_past_frames_with_only_the_new_detectors_in_ap():
    p, bank, m = make("ap")
    p.instruct("retrieve the ball inside the box", 0)
    for i in range(3):
        p.step(frame(i))
    r = p.instruct("retrieve the crackers_box inside the box", 10)
    assert r.reanalyzed_classes == {"crackers_box"}
    assert r.reanalysis_s == 0.25 and p.reanalysis_s == 0.25
    assert m.reanalyzed == [("crackers_box",)] * 3
    assert r.detectors == ("box", "crackers_box")
    # the past frames are re-analysed with the crackers box detector alone, the next ones with both
    assert m.detection[1:] == [{"crackers_box": 0.7}, {"box": 0.7, "crackers_box": 0.7}]

    e, _, em = make("ep")
    e.instruct("retrieve the ball inside the box", 0)
    for i in range(3):
        e.step(frame(i))
    r = e.instruct("retrieve the crackers_box inside the box", 10)
    assert r.reanalysis_s == 0.0 and not em.reanalyzed


def test_first_instruction_does_not_reanalyze_and_grid_resolution_scales():
    p, _, m = make("ap")
    r = p.instruct("retrieve the ball inside the box", 0)
    assert r.reanalysis_s == 0.0 and not m.reanalyzed
    assert grid_resolution_for((0, 0, 8, 8)) == 0.1
    assert 0.1 < grid_resolution_for((0, 0, 40, 40)) <= 0.21


@pytest.mark.parametrize("setting, environment, redraw", [("off", "outdoor", False), ("on", "indoor", True),
                                                         ("auto", "outdoor", True), ("auto", "indoor", False),
                                                         ("auto", None, False)])
def test_the_map_redraws_unexplored_hypotheses_as_the_run_config_says(setting, environment, redraw):
    from toolkit.mapping.semantic_map import SemanticMap

    cfg = RunConfig(particles=2, redraw_unexplored=setting)
    if environment is not None:  # the closed loop resolves "auto" for its world; replay and live do not
        cfg = cfg.for_environment(environment)
    p = Pipeline(cfg, (-2.0, -2.0, 10.0, 10.0), grounder=FakeGrounder(), bank=FakeBank(), lifter=FakeLifter())
    assert isinstance(p.map, SemanticMap) and p.map.config.redraw_unexplored is redraw


def test_the_redraw_setting_is_checked_and_a_file_may_give_it_as_a_switch():
    assert RunConfig.from_dict({"redraw_unexplored": True}).redraw_unexplored == "on"
    assert RunConfig.from_dict({"redraw_unexplored": False}).redraw_unexplored == "off"
    assert RunConfig().for_environment("outdoor").redraw_unexplored == "off"  # the default is off everywhere
    assert RunConfig(redraw_unexplored="auto").for_environment("outdoor").redraw_unexplored == "on"
    with pytest.raises(ConfigError, match="redraw_unexplored must be one of"):
        RunConfig(redraw_unexplored="sometimes")


def test_the_default_lifter_asks_the_banks_depth_check():
    from toolkit.perception.lift import Lifter

    class Checking(FakeBank):
        def checked(self, detections, depth, k, camera):
            return []

    bank = Checking()
    p = Pipeline(RunConfig(mode="ap", particles=2), (-2.0, -2.0, 10.0, 10.0), grounder=FakeGrounder(), bank=bank,
                 semantic_map=FakeMap())
    assert isinstance(p.lifter, Lifter) and p.lifter.verify == bank.checked
