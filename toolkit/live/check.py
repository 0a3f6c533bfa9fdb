"""``aptk live check RUN.mcap``: step a live recording again, offline, and compare.

The recording is ingested (``aptk ingest``, into a temporary dataset unless a dataset folder is given),
then a fresh ``Pipeline`` built as the live run built it (the run's config, bounds and sensing range
come from its first ``/aptk/status``) steps on exactly the frames the live run stepped on (the
``frame_stamp_ns`` of each status), with the instructions where the run applied them, and the same
task logic (``node.decide``). Compared, step by step: the detections (class, score, box) and the
behavior (type, target, goal); at the end the top world's objects against the run's last
``/aptk/semantic_map``. ``aptk replay`` of the same dataset runs too, at its own perception rate (so
on other frames).
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import AptkError
from ..sim.messages_ros import STRING
from .codec import Codec
from .topics import MARKER_ARRAY, TOPIC_MAP, TOPIC_STATUS


class CheckError(AptkError):
    """The recording is not a live run's (no status with the run's configuration)."""


@dataclass
class CheckReport:
    steps: int
    detections_same: int
    behaviors_same: int
    map_objects: int
    map_same: bool
    dataset_frames: int
    differences: list[str] = field(default_factory=list)

    @property
    def identical(self) -> bool:
        return self.steps > 0 and self.detections_same == self.steps and self.behaviors_same == self.steps and self.map_same


def read_run(path: Path) -> tuple[dict, list[dict], list]:
    """(run info, the status of each step in order, the last map's (class, x, y, z) per object)."""
    from mcap.reader import make_reader

    codec = Codec()
    info: dict | None = None
    steps: list[dict] = []
    last_map: list = []
    with path.open("rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(topics=[TOPIC_STATUS, TOPIC_MAP]):
            if channel.topic == TOPIC_STATUS:
                d = json.loads(codec.decode(message.data, STRING).data)
                if "run" in d and info is None:
                    info = d["run"]
                elif d.get("frame_stamp_ns") is not None and (not steps or d["frame_stamp_ns"] != steps[-1]["frame_stamp_ns"]):
                    steps.append(d)
            else:
                m = codec.decode(message.data, MARKER_ARRAY)
                last_map = sorted((mk.text.split(" ")[0], round(mk.pose.position.x, 3), round(mk.pose.position.y, 3))
                                  for mk in m.markers if mk.ns == "labels")
    if info is None:
        raise CheckError(f"{path}: no /aptk/status with the run's configuration; record with `aptk live run --record`")
    return info, steps, last_map


def _dets(res) -> list:
    return [[x.class_name, round(float(x.score), 4)] + [round(float(v), 2) for v in x.box] for x in res.detections]


def _beh(b) -> dict | None:
    if b is None:
        return None
    return {"type": b.type, "target": b.target, "goal": None if b.goal is None else [round(v, 3) for v in b.goal]}


def check(recording: Path, *, quiet: bool = True) -> CheckReport:
    from ..config import RunConfig
    from ..dataset import Dataset
    from ..ingest.core import IngestOptions, ingest
    from ..planning.controller import Controller
    from ..planning.executive import Executive
    from ..replay.metrics import TaskRecord
    from .node import TaskState, decide, make_pipeline, map_upkeep

    with tempfile.TemporaryDirectory(prefix="aptk-live-check-") as tmp:
        if recording.is_dir():
            raise CheckError(f"{recording}: give the --record MCAP file (the status topic is read from it)")
        info, steps, last_map = read_run(recording)
        out = Path(tmp) / "dataset"
        ingest([recording], out, IngestOptions(quiet=quiet))
        ds = Dataset.open(out)
        cfg = RunConfig.from_dict(info["config"], where=f"{recording} (run config)")
        pipe = make_pipeline(cfg, tuple(info["bounds"]), float(info["sensing_range"]))
        ex = Executive(pipe.grid, Controller(max_step_m=cfg.speed_limit_m_per_cycle), bumps=pipe.bumps)
        wanted = {s["frame_stamp_ns"]: s for s in steps}
        pending = sorted(ds.instructions())
        rep = CheckReport(len(steps), 0, 0, 0, False, len(ds))
        task = None
        seen = 0
        for frame in ds.frames():
            s = wanted.get(frame.stamp_ns)
            if s is None:
                continue
            while pending and pending[0][0] <= frame.stamp_ns:
                stamp, text = pending.pop(0)
                pipe.instruct(text, stamp)
                task = TaskState(text, TaskRecord(text), stamp)
            if task is None:
                raise CheckError(f"{recording}: the live run stepped on frame {frame.stamp_ns} before any instruction")
            res = pipe.step(frame)
            dec = decide(pipe, ex, task, res, frame)
            map_upkeep(pipe)  # where the live node does it
            seen += 1
            if _dets(res) == s.get("detections"):
                rep.detections_same += 1
            else:
                rep.differences.append(f"frame {frame.stamp_ns}: detections {_dets(res)} vs live {s.get('detections')}")
            if _beh(res.behavior) == (None if s.get("behavior") is None else {k: s["behavior"][k] for k in ("type", "target", "goal")}):
                rep.behaviors_same += 1
            else:
                rep.differences.append(f"frame {frame.stamp_ns}: behavior {_beh(res.behavior)} vs live {s.get('behavior')}")
            if dec.arm:
                task = None
        if seen < len(steps):
            rep.differences.append(f"{len(steps) - seen} stepped frames of the live run are not in the ingested dataset")
        top = pipe.top_world()
        mine = sorted((o.class_name + ("?" if o.is_predicted else ""), round(o.position[0], 3), round(o.position[1], 3))
                      for o in (top.objects if top else ()))
        rep.map_objects = len(mine)
        rep.map_same = mine == last_map
        if not rep.map_same:
            rep.differences.append(f"final map: {len(mine)} objects vs live {len(last_map)}")
        pipe.close()
    return rep


def format_check(rep: CheckReport) -> str:
    lines = [f"stepped {rep.steps} frames of the live run again ({rep.dataset_frames} frames in the ingested recording)",
             f"  detections identical on {rep.detections_same} of {rep.steps}, behaviors on {rep.behaviors_same} of {rep.steps}",
             f"  final map: {rep.map_objects} objects, {'identical' if rep.map_same else 'DIFFERENT'}",
             "same detections, map and decisions as the live run" if rep.identical else "the replay differs from the live run:"]
    lines += [f"  {d}" for d in rep.differences[:10]]
    return "\n".join(lines)
