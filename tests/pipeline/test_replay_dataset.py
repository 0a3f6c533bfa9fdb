"""Replay of a real recorded and ingested log (simulator -> ROS1 bag -> dataset) through the pipeline,
with both runs written to one .rrd and read back."""

import pytest

from toolkit.config import RunConfig
from toolkit.pipeline.core import Pipeline
from toolkit.replay.open_loop import replay
from toolkit.viz.rerun_log import RerunRecording, rrd_entities

from toolkit.classes import CLASS_NAMES
from toolkit.mapping.oracle import RegisteringDataset, TruthBank

from pipeline_fakes import grounder


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    from toolkit.ingest.core import IngestOptions, ingest
    from toolkit.replay.demo import _dataset_cls
    from toolkit.sim.record import record_run
    from toolkit.sim.world import load_world

    d = tmp_path_factory.mktemp("replay")
    world = load_world("indoor-controlled")
    record_run(world, d / "short.bag", seed=1, max_frames=75, quiet=True)  # 5 s; the first instruction at 2 s
    ingest([d / "short.bag"], d / "ds", IngestOptions(force=True, quiet=True))
    return world, _dataset_cls().open(d / "ds"), d


def test_replay_of_a_recorded_log_in_both_modes_into_one_rrd(dataset):
    from toolkit.perception.lift import Lifter

    world, ds, d = dataset
    rec = RerunRecording(d / "replay.rrd")
    entries = []
    g = grounder()
    for mode in ("ap", "ep"):
        bank = TruthBank.per_class(CLASS_NAMES)

        def factory(cfg, bounds, bank=bank):
            return Pipeline(cfg, bounds, grounder=g, bank=bank, lifter=Lifter(4.5), sensing_range=4.5)

        run = replay(RegisteringDataset(ds, bank), RunConfig(mode=mode, particles=3), pipeline_factory=factory,
                     logger=rec.run(mode), perception_hz=3.0, dataset_path=str(d / "ds"))
        entries.append(run.entry)
    rec.close()
    ap, ep = entries
    assert ap["detectors"] == [["ball", "box"]] and len(ep["detectors"][0]) == 20
    for e in entries:
        c = e["counts"]
        assert 7 <= c["frames_processed"] <= 10  # 3 Hz over the 3 s after the instruction
        assert e["tasks"][0]["text"] == "retrieve the ball inside the box"
        assert e["tasks"][0]["start_s"] == pytest.approx(2.0, abs=0.1)
        assert e["table1"]["perception_loop_period_s"] > 0
    assert ep["table1"]["total_detected_objects"] >= ap["table1"]["total_detected_objects"]
    ents = rrd_entities(d / "replay.rrd")
    for root in ("ap", "ep"):
        for sub in ("camera/image", "camera/detections", "world/robot", "world/objects", "timings/cycle", "log"):
            assert f"/{root}/{sub}" in ents
