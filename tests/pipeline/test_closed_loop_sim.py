"""Closed loop on the real simulator, semantic map and lifter (detections from the renderer's truth and
keyword grounding stand in for the trained models): the paper's protocol on the indoor world."""

import pytest

from toolkit.config import RunConfig
from toolkit.pipeline.core import Pipeline
from toolkit.replay.closed_loop import run_closed_loop
from toolkit.sim.world import load_world

from toolkit.classes import CLASS_NAMES
from toolkit.mapping.oracle import RegisteringSim, TruthBank

from pipeline_fakes import grounder


G = grounder()


def run(mode, logger=None):
    from toolkit.perception.lift import Lifter
    from toolkit.sim.simulator import Simulator

    world = load_world("indoor-controlled")
    bank = TruthBank.per_class(CLASS_NAMES)
    sim = RegisteringSim(Simulator(world, seed=0), bank)

    def factory(cfg, w, view):
        return Pipeline(cfg, w.bounds, grounder=G, bank=bank, lifter=Lifter(w.sensing_range), view=view, warm_up=False,
                        sensing_range=w.sensing_range)

    cfg = RunConfig(mode=mode, particles=10, max_cycles=250, seed=0)
    return bank, run_closed_loop(world, cfg, pipeline_factory=factory, simulator=sim, logger=logger)


@pytest.fixture(scope="module")
def ap_run():
    return run("ap")


def test_ap_completes_both_tasks_and_reanalyzes_for_the_second(ap_run):
    bank, out = ap_run
    t1, t2 = out.metrics.tasks
    assert t1.success, t1
    assert t2.success, t2
    assert out.entry["detectors"][0] == ["ball", "box"]
    assert out.entry["detectors"][1] == ["box", "crackers_box"]
    # the crackers box detector never ran before the second command: AP looked for it in past keyframes
    assert out.metrics.reanalysis_s > 0
    assert set(c for call in bank.calls for c in call) == {"ball", "box", "crackers_box"}
    table = out.entry["table1"]
    assert table["total_detected_objects"] < 12  # compact map: only the classes AP looked for
    assert table["behavior_inference_s_per_world"] > 0 and table["perception_loop_period_s"] > 0


def test_the_robot_ends_beside_the_true_targets(ap_run):
    _, out = ap_run
    for t in out.metrics.tasks:
        assert t.error_m is not None and t.error_m < 0.5
    # the ball's box is behind the cabinet: the robot had to go past it (x > 5 m) to find it
    assert max(x for x, y, _ in out.trajectory) > 5.0


def test_ep_maps_everything_and_never_reanalyzes():
    bank, out = run("ep")
    assert out.metrics.reanalysis_s == 0.0
    assert all(call == bank.names for call in bank.calls)
    assert out.entry["table1"]["total_detected_objects"] > 12
