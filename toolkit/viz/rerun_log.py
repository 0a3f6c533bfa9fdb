"""Rerun logging of pipeline runs: one recording, one root per run (``/ap``, ``/ep``), a shared timeline.

Under each root:
``camera/image`` (JPEG), ``camera/detections`` (2D boxes with labels), ``world/objects`` (the top
particle's seen objects as 3D boxes with labels), ``world/hypotheses`` (hypothesized objects of all
particles as translucent points sized by particle weight), ``world/robot``, ``world/path`` (the robot's
path so far), ``world/goal``, ``world/plan`` (the planned path), ``world/truth`` (ground truth objects,
static, when the source knows them), ``timings/<stage>`` (seconds, time series) and ``log`` (text log of
instructions and chosen behaviors). The timeline ``sim_time`` is seconds since the run's start.
"""

from __future__ import annotations

import colorsys
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from ..classes import CLASS_NAMES
from ..errors import AptkError
from ..messages import Frame, StepResult, WorldHypothesis
from ..transforms import Transform

TIMELINE = "sim_time"


class VizError(AptkError):
    """The Rerun viewer cannot be started or a recording cannot be written."""


def class_color(name: str, alpha: int = 255) -> tuple[int, int, int, int]:
    i = CLASS_NAMES.index(name) if name in CLASS_NAMES else len(CLASS_NAMES)
    r, g, b = colorsys.hsv_to_rgb((i * 0.618034) % 1.0, 0.75, 0.95)
    return int(r * 255), int(g * 255), int(b * 255), alpha


def ap_vs_ep_blueprint(roots: Sequence[str] = ("ap", "ep")):
    """Side by side, one column per run: camera with boxes, 3D map, stage timings, text log."""
    import rerun.blueprint as rrb

    cols = []
    for root in roots:
        cols.append(rrb.Vertical(
            rrb.Spatial2DView(origin=f"/{root}/camera", name=f"{root.upper()} camera"),
            rrb.Spatial3DView(origin=f"/{root}/world", name=f"{root.upper()} map"),
            rrb.TimeSeriesView(origin=f"/{root}/timings", name=f"{root.upper()} stage timings (s)"),
            rrb.TextLogView(origin=f"/{root}/log", name=f"{root.upper()} log"),
            row_shares=[3, 3, 2, 1],
        ))
    return rrb.Blueprint(rrb.Horizontal(*cols), collapse_panels=True)


class RerunRecording:
    """One .rrd (or a spawned viewer) holding several runs side by side."""

    def __init__(self, path: str | Path | None = None, *, spawn: bool = False, roots: Sequence[str] = ("ap", "ep"),
                 recording_id: str = "aptk", force: bool = False) -> None:
        """An existing file at ``path`` is replaced (when the run ends normally) only with ``force``."""
        import rerun as rr

        self.rr = rr
        self.rec = rr.RecordingStream("aptk", recording_id=recording_id, send_properties=False)
        bp = ap_vs_ep_blueprint(roots)
        self.path = Path(path) if path else None
        self._tmp: Path | None = None
        if self.path is not None:
            # written to a hidden sibling and renamed by close(): a failed or interrupted run keeps the old .rrd
            from ..atomic import check_output_path, recover, temp_name

            check_output_path(self.path, what="--rerun", force=force)
            self.path.parent.mkdir(parents=True, exist_ok=True)
            recover(self.path)
            self._tmp = self.path.with_name(temp_name(self.path) + "rrd")
            self.rec.save(self._tmp, default_blueprint=bp)
        elif spawn:
            try:
                self.rec.spawn(default_blueprint=bp)
            except Exception as e:  # no viewer binary, no display
                raise VizError(f"cannot start the Rerun viewer ({e}); write a file with --rerun OUT.rrd and open it "
                               "with `rerun OUT.rrd` where a display is") from None
        else:
            self.rec.memory_recording()

    def run(self, root: str) -> "RunLogger":
        return RunLogger(self, root)

    def close(self) -> None:
        """Finish the recording; the .rrd replaces ``path`` only when no exception is in flight (called
        from a ``finally`` of a failing run, it is discarded and an old file at ``path`` stays)."""
        import sys

        self.rec.flush()
        self.rec.disconnect()
        if self._tmp is not None:
            from ..atomic import replace_file

            if sys.exc_info()[1] is None and self._tmp.exists():
                replace_file(self._tmp, self.path)
            else:
                self._tmp.unlink(missing_ok=True)
            self._tmp = None


class RunLogger:
    """Logs one run under ``/<root>``."""

    def __init__(self, recording: RerunRecording, root: str) -> None:
        self.rr = recording.rr
        self.rec = recording.rec
        self.root = root.strip("/")
        self.trail: list[tuple[float, float, float]] = []

    def _p(self, sub: str) -> str:
        return f"/{self.root}/{sub}"

    def time(self, t_s: float) -> None:
        self.rec.set_time(TIMELINE, duration=float(t_s))

    def log_truth(self, objects: Iterable) -> None:
        """Ground-truth objects (PlacedObject-like: class_name, position, size), static, as wireframes."""
        objs = list(objects)
        if not objs:
            return
        rr = self.rr
        self.rec.log(self._p("world/truth"), rr.Boxes3D(
            centers=[o.position for o in objs], sizes=[o.size for o in objs],
            colors=[class_color(o.class_name, 90) for o in objs], labels=[o.class_name for o in objs], show_labels=False),
            static=True)

    def log_text(self, t_s: float, text: str, level: str = "INFO") -> None:
        self.time(t_s)
        self.rec.log(self._p("log"), self.rr.TextLog(text, level=level))

    def log_step(self, t_s: float, frame: Frame, result: StepResult, *, hypotheses: Sequence[WorldHypothesis] = (),
                 robot_pose: Transform | None = None, plan: Sequence[tuple[float, float]] = (), image: bool = True) -> None:
        rr = self.rr
        self.time(t_s)
        if image:
            self._image(frame)
        dets = result.detections
        self.rec.log(self._p("camera/detections"), rr.Boxes2D(
            array=np.array([d.box for d in dets], dtype=np.float32).reshape(-1, 4), array_format=rr.Box2DFormat.XYXY,
            labels=[f"{d.class_name} {d.score:.2f}" for d in dets], colors=[class_color(d.class_name) for d in dets]))
        pose = robot_pose or frame.base_pose
        x, y, z = pose.translation
        self.trail.append((x, y, 0.02))
        self.rec.log(self._p("world/robot"), rr.Boxes3D(centers=[(x, y, 0.2)], sizes=[(0.99, 0.67, 0.4)],
                                                        quaternions=[pose.rotation], colors=[(200, 200, 40, 160)]))
        self.rec.log(self._p("world/path"), rr.LineStrips3D([self.trail], colors=[(230, 230, 60)], radii=0.02))
        top = max(hypotheses, key=lambda h: h.weight) if hypotheses else None
        if top is not None:
            seen = [o for o in top.objects if not o.is_predicted]
            self.rec.log(self._p("world/objects"), rr.Boxes3D(
                centers=[o.position for o in seen], sizes=[o.size for o in seen],
                colors=[class_color(o.class_name) for o in seen], labels=[o.class_name for o in seen]))
        pts, radii, colors, labels = [], [], [], []
        for h in hypotheses:
            for o in h.objects:
                if o.is_predicted:
                    pts.append(o.position)
                    radii.append(0.05 + 0.25 * float(h.weight))
                    colors.append(class_color(o.class_name, 70))
                    labels.append(f"{o.class_name}? p{h.particle}")
        self.rec.log(self._p("world/hypotheses"), rr.Points3D(np.array(pts, dtype=np.float32).reshape(-1, 3), radii=radii,
                                                             colors=colors, labels=labels, show_labels=False))
        b = result.behavior
        if b is not None and b.goal is not None:
            gx, gy, gyaw = b.goal
            self.rec.log(self._p("world/goal"), rr.Arrows3D(origins=[(gx, gy, 0.05)], vectors=[(0.5 * np.cos(gyaw), 0.5 * np.sin(gyaw), 0.0)],
                                                           colors=[(255, 60, 60)], labels=[f"{b.type} {b.target_class}"]))
        else:
            self.rec.log(self._p("world/goal"), rr.Clear(recursive=False))
        self.rec.log(self._p("world/plan"), rr.LineStrips3D([[(x, y, 0.03)] + [(px, py, 0.03) for px, py in plan]],
                                                           colors=[(255, 120, 120)], radii=0.015))
        for stage, secs in result.timings_s.items():
            self.rec.log(self._p(f"timings/{stage}"), rr.Scalars(float(secs)))

    def _image(self, frame: Frame) -> None:
        import cv2

        rgb = frame.rgb
        ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(rgb[:, :, ::-1]), [cv2.IMWRITE_JPEG_QUALITY, 80])
        if ok:
            self.rec.log(self._p("camera/image"), self.rr.EncodedImage(contents=buf.tobytes(), media_type="image/jpeg"))


def rrd_entities(path: str | Path) -> dict[str, list[str]]:
    """Entity paths in an .rrd and the component columns each holds (rerun's own RRD reader)."""
    from rerun.chunk import RrdReader

    out: dict[str, set[str]] = {}
    for line in RrdReader(Path(path)).store().summary().splitlines():
        parts = line.split()
        if not parts:
            continue
        cols = line.split("cols=", 1)[1] if "cols=" in line else "[]"
        names = [c.strip(" '[]") for c in cols.split(",") if c.strip(" '[]")]
        out.setdefault(parts[0], set()).update(names)
    return {k: sorted(v) for k, v in sorted(out.items())}


def rrd_view_origins(path: str | Path) -> list[str]:
    """Space origins of the views in the .rrd's blueprint, sorted (what the side-by-side layout shows)."""
    from rerun.chunk import RrdReader

    reader = RrdReader(Path(path))
    out: list[str] = []
    for bp in reader.blueprints():
        for ch in reader.stream(store=bp):
            rb = ch.to_record_batch()
            for name in rb.schema.names:
                if name.endswith("space_origin"):
                    out += [str(v) for cell in rb.column(name).to_pylist() if cell for v in cell]
    return sorted(out)
