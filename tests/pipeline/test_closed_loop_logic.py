"""The closed-loop protocol on stand-in stages: tasks end at seen targets, the clock counts cycle and
motion time, success is judged against the world's truth."""

import math

from toolkit.config import RunConfig
from toolkit.pipeline.core import Pipeline
from toolkit.replay.closed_loop import ARM_S, protocol, run_closed_loop
from toolkit.sim.world import parse_world_text

from pipeline_fakes import TINY_WORLD, FakeBank, FakeGrounder, FakeSim, SeeingMap, TruthLifter


def run(mode="ap", guesses=((3.0, 3.0), (5.5, 3.5)), max_cycles=200):
    world = parse_world_text(TINY_WORLD, "tiny.yaml")
    sim = FakeSim(world, (0.8, 0.8, 0.0))
    maps = []

    def factory(cfg, w, view):
        m = SeeingMap(w, guesses)
        maps.append(m)
        return Pipeline(cfg, w.bounds, grounder=FakeGrounder(), bank=FakeBank(), lifter=TruthLifter(w), semantic_map=m, view=view)

    cfg = RunConfig(mode=mode, particles=1, max_cycles=max_cycles)
    out = run_closed_loop(world, cfg, pipeline_factory=factory, simulator=sim)
    return world, sim, maps[0] if maps else None, out


def test_protocol_puts_the_ball_command_first():
    world = parse_world_text(TINY_WORLD, "tiny.yaml")
    assert [t.text for t in protocol(world)] == ["retrieve the ball inside the box", "retrieve the crackers_box inside the box"]


def test_both_tasks_end_at_their_true_targets_and_the_clock_adds_up():
    world, sim, m, out = run()
    t1, t2 = out.metrics.tasks
    assert t1.success and t2.success, (t1, t2)
    assert t1.error_m < 0.05 and t2.error_m < 0.05
    assert t1.chosen_target == "obj_ball_1" and t2.chosen_target == "obj_crackers_1"
    assert sim.taken == ["ball_1", "crackers_1"]  # each grasp took its object out of the world
    assert [c for _, c in m.taken] == ["ball", "crackers_box"]  # ... and out of the map, at its mapped place
    ball = next(o for o in world.objects if o.id == "ball_1")
    assert math.dist(m.taken[0][0], ball.position[:2]) < 0.05
    assert ARM_S["retrieve"] <= t1.arm_s < ARM_S["retrieve"] + 5.0
    # The robot looks at (3, 3), finds nothing, heads for (5.5, 3.5), sees the ball and goes to it.
    end = out.trajectory[-1]
    assert math.hypot(end[0] - 2.0, end[1] - 4.5) < 2.0  # last task: beside the crackers' box
    # Task times are simulated time: motion, cycle wall time and the arm action, all from the sim clock.
    total = sim.clock_ns / 1e9
    assert math.isclose(t1.time_s + t2.time_s, total, rel_tol=1e-6)
    assert out.metrics.motion_s > 0 and t1.time_s + t2.time_s > out.metrics.motion_s  # motion, plus cycles and arm
    # 0.3 m per cycle at most: the distance covered is bounded by cycles * 0.3
    assert out.metrics.distance_m <= 0.3 * out.metrics.frames + 1e-6
    table = out.entry["table1"]
    assert table["first_task_success"] and table["second_task_success"]
    assert table["first_task_time_s"] == t1.time_s
    assert out.entry["config"]["mode"] == "ap" and out.entry["source"]["world"] == "tiny"


def test_a_task_that_is_never_reached_fails_after_max_cycles():
    # The hypothesis sits at the wall and the ball is never in range of the path there: the robot looks
    # at the hypothesis forever (the stand-in map never refutes it).
    world, sim, _, out = run(guesses=((0.5, 5.5),), max_cycles=40)
    t1 = out.metrics.tasks[0]
    assert t1.success is False and t1.time_s is None and t1.cycles == 40
