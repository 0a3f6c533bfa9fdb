"""Wiring for ``aptk map eval``: dataset frames, detector bank, lifter and language grounder."""

from __future__ import annotations

from pathlib import Path

from ..errors import ConfigError, DatasetError
from ..progress import progress_bar
from .config import MapConfig
from .evaluate import run_map_eval, summarize


def _target_for(world, text: str) -> str | None:
    t = " ".join(text.lower().split())
    for task in getattr(world, "tasks", ()):
        if " ".join(task.text.lower().split()) == t:
            return task.target
    return None


class TruthDetector:
    """Detections from the recorded /sim/ground_truth boxes: one 'detector' per class, named truth_<class>."""

    def __init__(self, classes) -> None:
        from types import SimpleNamespace

        self.detectors = tuple(SimpleNamespace(name=f"truth_{c}", classes=(c,), cost_s=0.0) for c in sorted(classes))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.detectors)

    def detect_frame(self, frame, names, min_pixels: int = 40):
        from ..messages import Detection

        classes = {n.removeprefix("truth_") for n in names}
        gt = frame.ground_truth or {}
        return [Detection(v["class"], tuple(float(b) for b in v["box"]), 0.95, f"truth_{v['class']}")
                for v in gt.get("visible", []) if v["class"] in classes and v.get("pixels", 0) >= min_pixels]


def evaluate_dataset(path, *, mode="ap", instructions=None, particles=10, seed=0, max_frames=None, bank_path=None, quiet=False,
                     detections="bank") -> dict:
    if not Path(path).exists():
        raise DatasetError(f"{path}: no such dataset directory (make one with 'aptk ingest' or 'aptk sim record')")
    try:
        try:
            from ..dataset import Dataset
        except ImportError:  # older layout: the reader module only
            from ..dataset.reader import Dataset
        from ..nlu.grounder import Grounder
        from ..perception.bank import DetectorBank
        from ..perception.lift import Lifter
        from ..perception.select import select_detectors
    except ImportError as e:
        raise ConfigError(f"map eval needs the dataset, perception and language packages: {e}") from None

    ds = Dataset.open(path)
    world = ds.world()
    if world is None:
        raise DatasetError(f"{path}: no ground truth (/sim/world) in this dataset; map eval needs a simulated log")
    if instructions:
        schedule_text = [(0, t) for t in instructions]
    else:
        schedule_text = list(ds.instructions())
        if not schedule_text and world.tasks:
            schedule_text = [(0, world.tasks[0].text)]
    if not schedule_text:
        raise DatasetError(f"{path}: no /instruction messages and no tasks; pass --instruction TEXT")
    grounder = Grounder.load()
    if detections == "truth":
        from ..classes import CLASS_NAMES

        bank = TruthDetector(CLASS_NAMES)
    else:
        bank = DetectorBank.load(bank_path)
    lifter = Lifter(max_range=world.sensing_range, size_evidence=getattr(bank, "size_evidence", None))
    all_classes = sorted({c for d in bank.detectors for c in d.classes})
    schedule = []
    detectors_used: list[str] = []
    mapped_all: set[str] = set()
    for stamp, text in schedule_text:
        g = grounder.ground(text)
        if mode == "ep":
            dets, classes = tuple(bank.names), all_classes
        else:
            sel = select_detectors(bank, g.detectors)
            dets, classes = sel.detectors, sorted(sel.covered)
        mapped_all |= set(classes)
        detectors_used += [d for d in dets if d not in detectors_used]
        schedule.append((int(stamp), text, tuple(g.annotations), dets, classes, _target_for(world, text)))

    if mode == "ep":  # exhaustive perception runs every detector from the first frame
        schedule.insert(0, (-(2**62), "", (), tuple(bank.names), all_classes, None))

    def detect_and_lift(frame, names):
        dets = bank.detect_frame(frame, names) if detections == "truth" else bank.detect(frame.rgb, names)
        return lifter.lift(frame, dets) if dets else []

    cfg = MapConfig(particles=particles, sensing_range=world.sensing_range, bounds=world.bounds)
    n = len(ds) if max_frames is None else min(len(ds), max_frames)
    frames = ds.frames(0, n)
    with progress_bar("mapping", n, quiet=quiet, unit="frames") as advance:
        smap, st = run_map_eval(frames, detect_and_lift, world, schedule, config=cfg, seed=seed, progress=advance)
    out = {"dataset": str(Path(path)), "mode": mode, "detections": detections, "instructions": [t for _, t in schedule_text], "detectors": detectors_used,
           "seed": seed}
    out.update(summarize(smap, st, mapped_all))
    out["config"] = cfg.to_dict()
    return out
