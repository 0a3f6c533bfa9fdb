"""Compute profiles and the closed loop's clock: husky-2019 reproduces the paper's loop periods, a modeled
run repeats exactly (in time too) and its clock adds up, a ledger re-prices to a re-run's times,
bad profiles are refused with a message."""

import math

import pytest

from toolkit.config import RunConfig
from toolkit.errors import ConfigError
from toolkit.pipeline.core import Pipeline
from toolkit.replay.closed_loop import run_closed_loop
from toolkit.replay.compute import MeasuredClock, ModeledClock, load_profile, profile_names
from toolkit.replay.paired import bootstrap_median, pair_summary, reprice
from toolkit.sim.world import parse_world_text

from pipeline_fakes import TINY_WORLD, FakeBank, FakeGrounder, FakeSim, SeeingMap, TruthLifter


def test_husky_2019_gives_the_papers_loop_periods():
    p = load_profile("husky-2019")
    assert "husky-2019" in profile_names()
    paper_ep = ["general"] + [f"tiny{i}" for i in range(15)]  # one YOLOv3 (COCO) + 15 tiny YOLOv3
    assert math.isclose(p.cycle_s(paper_ep), 4.141, abs_tol=0.002)
    assert math.isclose(p.cycle_s(["ball", "box"]), 0.700, abs_tol=0.001)  # AP, "retrieve the ball inside the box"
    assert math.isclose(p.reanalysis_s(10, ["crackers_box"]), 10 * p.detector_s("crackers_box"))
    slow = p.with_detector_latency(0.5)
    assert slow.detector_s("ball") == 0.5 and math.isclose(slow.detector_s("general") / 0.5, 1.6406 / 0.1385, rel_tol=1e-3)


def test_bad_compute_settings_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="husky-2019"):
        RunConfig(compute="husky-2091")
    bad = tmp_path / "p.yaml"
    bad.write_text("format: aptk-compute-profile/1\nper_cycle_s: 0.1\narchitectures: {tiny: -1}\ndefault_architecture: tiny\n")
    with pytest.raises(ConfigError, match="non-negative"):
        load_profile(bad)
    bad.write_text("format: aptk-compute-profile/1\nper_cycle_s: 0.1\narchitectures: {tiny: 0.1}\ndefault_architecture: big\n")
    with pytest.raises(ConfigError, match="big"):
        load_profile(bad)
    good = tmp_path / "fast.yaml"
    good.write_text("format: aptk-compute-profile/1\nname: fast\nper_cycle_s: 0.1\narchitectures: {tiny: 0.01}\n"
                    "default_architecture: tiny\n")
    assert RunConfig(compute=str(good)).compute == str(good)


def run(compute="husky-2019", clock=None):
    world = parse_world_text(TINY_WORLD, "tiny.yaml")
    sim = FakeSim(world, (0.8, 0.8, 0.0))

    def factory(cfg, w, view):
        return Pipeline(cfg, w.bounds, grounder=FakeGrounder(), bank=FakeBank(), lifter=TruthLifter(w),
                        semantic_map=SeeingMap(w, ((3.0, 3.0), (5.5, 3.5))), view=view)

    cfg = RunConfig(mode="ep", particles=1, max_cycles=200, compute=compute)
    return sim, run_closed_loop(world, cfg, pipeline_factory=factory, simulator=sim, clock=clock)


def test_a_modeled_run_repeats_exactly_and_its_clock_adds_up():
    sim, a = run()
    _, b = run()
    measured_here = "behavior_inference_s_per_world"  # this machine's wall time, reported beside the clock
    assert a.trajectory == b.trajectory
    assert {k: v for k, v in a.entry["table1"].items() if k != measured_here} == \
        {k: v for k, v in b.entry["table1"].items() if k != measured_here}
    assert a.entry["clock"]["kind"] == "modeled" and a.entry["clock"]["name"] == "husky-2019"
    p = load_profile("husky-2019")
    per_cycle = p.cycle_s(FakeBank().names)  # EP runs the whole bank every cycle
    assert all(math.isclose(c.compute_s, per_cycle) for c in a.cycles)
    assert math.isclose(a.entry["table1"]["perception_loop_period_s"], per_cycle)
    t1, t2 = a.metrics.tasks
    reanalysis = sum(p.reanalysis_s(f, d) for _, f, d in a.reanalyses)  # none: EP ran everything from the start
    total = sum(c.compute_s for c in a.cycles) + a.metrics.motion_s + t1.arm_s + t2.arm_s + reanalysis
    assert math.isclose(sim.clock_ns / 1e9, total, rel_tol=1e-9)
    assert math.isclose(t1.time_s + t2.time_s, sim.clock_ns / 1e9, rel_tol=1e-6)


def test_the_measured_clock_charges_wall_time():
    _, m = run(compute="measured")
    assert m.entry["clock"]["kind"] == "measured"
    assert all(c.compute_s < 1.0 for c in m.cycles)  # this machine's milliseconds, not the robot's seconds
    assert MeasuredClock().cycle_s(("a",), 0.25) == 0.25


def test_a_ledger_repriced_on_another_profile_matches_the_rerun():
    p = load_profile("husky-2019")
    _, base = run()
    slow = p.with_detector_latency(0.4)
    _, rerun = run(clock=ModeledClock(slow))
    assert rerun.trajectory[-1][:2] == base.trajectory[-1][:2]  # the same behavior, only later
    for task, again in zip(base.ledger()["tasks"], rerun.metrics.tasks):
        assert math.isclose(reprice(task, p, slow), again.time_s, rel_tol=1e-9)


def test_paired_summary_and_bootstrap():
    ci = bootstrap_median([0.5, 0.6, 0.4, 0.55, 0.45])
    assert ci["median"] == 0.5 and ci["lo"] <= 0.5 <= ci["hi"] < 0.61
    assert bootstrap_median([0.5, 0.6, 0.4]) == bootstrap_median([0.5, 0.6, 0.4])  # seeded
    ok = {"first_task_success": True, "second_task_success": True}
    pairs = [{"ap": {**ok, "first_task_time_s": 50.0, "second_task_time_s": 10.0},
              "ep": {**ok, "first_task_time_s": 100.0, "second_task_time_s": 10.0}},
             {"ap": {**ok, "first_task_time_s": 30.0, "second_task_time_s": 10.0},
              "ep": {"first_task_success": False, "second_task_success": True, "first_task_time_s": None,
                     "second_task_time_s": 5.0}}]
    s = pair_summary(pairs)
    assert s["ap_both_tasks"] == 2 and s["ep_both_tasks"] == 1
    assert s["first_task_ap_over_ep"]["n"] == 1 and s["first_task_ap_over_ep"]["median"] == 0.5
    assert s["second_task_ap_over_ep"]["median"] == 1.5  # median of 1.0 and 2.0
