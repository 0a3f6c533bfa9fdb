"""Rerun: both runs under /ap and /ep in one .rrd with a side-by-side blueprint, read back with rerun's reader."""


from toolkit.messages import Behavior, Detection, StepResult, WorldHypothesis, WorldObject
from toolkit.viz.rerun_log import RerunRecording, rrd_entities, rrd_view_origins

from pipeline_fakes import frame


def test_rrd_holds_both_roots_and_the_expected_entities(tmp_path):
    path = tmp_path / "x.rrd"
    rec = RerunRecording(path)
    for root in ("ap", "ep"):
        lg = rec.run(root)
        lg.log_truth([WorldObject("b", "box", (1.0, 1.0, 0.15), (0.5, 0.4, 0.3))])
        lg.log_text(0.0, "instruction: retrieve the ball inside the box")
        for i in range(3):
            objects = (WorldObject("obj0", "box", (1.0, 1.0, 0.15)), WorldObject("p1", "ball", (2.0, 1.0, 0.1), is_predicted=True))
            hyp = WorldHypothesis(objects, weight=0.7, particle=0)
            res = StepResult(i, root, ("ball",), (Detection("ball", (2, 2, 8, 8), 0.9, "ball"),), (),
                             Behavior("retrieve", "p1", "ball", 0.5, (1.5, 1.0, 0.0), True), 0.7,
                             {"detect": 0.01, "map": 0.002, "cycle": 0.02})
            lg.log_step(0.5 * i, frame(i, x=0.3 * i), res, hypotheses=[hyp], plan=[(1.5, 1.0)])
    rec.close()
    ents = rrd_entities(path)
    for root in ("ap", "ep"):
        for sub in ("camera/image", "camera/detections", "world/objects", "world/hypotheses", "world/robot", "world/path",
                    "world/goal", "world/plan", "world/truth", "timings/detect", "timings/cycle", "log"):
            assert f"/{root}/{sub}" in ents, f"/{root}/{sub} missing"
    assert "Boxes3D:labels" in ents["/ap/world/objects"]
    assert "EncodedImage:blob" in ents["/ep/camera/image"]
    origins = rrd_view_origins(path)
    for root in ("ap", "ep"):
        for sub in ("camera", "world", "timings", "log"):
            assert f"/{root}/{sub}" in origins  # the side-by-side blueprint is in the file
