"""Open-loop replay: instructions at their stamps, the perception rate, realtime pacing and drops."""

import time

import pytest

from toolkit.config import RunConfig
from toolkit.errors import ConfigError
from toolkit.pipeline.core import Pipeline
from toolkit.replay.open_loop import parse_instruction, replay
from toolkit.sim.world import parse_world_text

from pipeline_fakes import TINY_WORLD, FakeBank, FakeDataset, FakeGrounder, FakeLifter, FakeMap


def factory(slow_s=0.0):
    def make(cfg, bounds):
        bank = FakeBank()
        if slow_s:
            det = bank.detect

            def slow(rgb, names):
                time.sleep(slow_s)
                return det(rgb, names)

            bank.detect = slow
        return Pipeline(cfg, bounds, grounder=FakeGrounder(), bank=bank, lifter=FakeLifter(), semantic_map=FakeMap())
    return make


def world():
    return parse_world_text(TINY_WORLD, "tiny.yaml")


def test_parse_instruction():
    assert parse_instruction("t=2.5:retrieve the ball") == (2.5, "retrieve the ball")
    with pytest.raises(ConfigError, match="t=SECONDS:TEXT"):
        parse_instruction("retrieve the ball")


def test_frames_before_the_first_instruction_are_skipped_and_the_rate_subsamples():
    ds = FakeDataset(world(), n=60, hz=15.0)  # 4 s of log, instruction at 1 s
    run = replay(ds, RunConfig(mode="ap", particles=1), pipeline_factory=factory(), perception_hz=3.0)
    c = run.entry["counts"]
    # frames from t = 1.0 s to 3.93 s, one every 1/3 s of log time
    assert 9 <= c["frames_processed"] <= 10
    assert ds.decoded == c["frames_processed"]  # frames not taken are never decoded
    assert run.metrics.tasks[0].text == "retrieve the ball inside the box" and run.metrics.tasks[0].start_s == pytest.approx(1.0)
    assert run.entry["table1"]["first_task_time_s"] is None  # no task times in open loop
    assert run.entry["source"]["kind"] == "replay" and c["dropped_frames"] == 0
    every = replay(FakeDataset(world(), n=60), RunConfig(particles=1), pipeline_factory=factory(), perception_hz=0)
    assert every.entry["counts"]["frames_processed"] == 45


def test_instruction_override_uses_seconds_from_the_first_frame():
    ds = FakeDataset(world(), n=30, instructions=())
    run = replay(ds, RunConfig(particles=1), pipeline_factory=factory(), perception_hz=0,
                 instructions=[(1.5, "retrieve the mug inside the box")])
    assert run.entry["detectors"] == [["box", "mug"]]  # bank order
    assert run.entry["counts"]["frames_processed"] == 7  # frames 23..29: t >= 1.5 s (frame 22 is at 1.467 s)
    with pytest.raises(ConfigError, match="no instructions"):
        replay(FakeDataset(world(), n=5, instructions=()), RunConfig(particles=1), pipeline_factory=factory())


def test_realtime_drops_frames_the_pipeline_cannot_keep_up_with():
    ds = FakeDataset(world(), n=45, hz=15.0, instructions=((0, "retrieve the ball inside the box"),))
    t0 = time.perf_counter()
    run = replay(ds, RunConfig(particles=1), pipeline_factory=factory(slow_s=0.2), perception_hz=0, realtime=True)
    wall = time.perf_counter() - t0
    c = run.entry["counts"]
    assert c["dropped_frames"] > 20 and c["frames_processed"] + c["dropped_frames"] == 45
    assert wall >= 2.5  # paced by the stamps: about 3 s of log
