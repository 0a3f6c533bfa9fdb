"""The depth check: its features tell an object from a patch of wall, its fit keeps what it says it keeps,
a damaged one is refused, and the lifter and the CLI use it."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from toolkit.errors import PerceptionError
from toolkit.messages import Detection, Frame
from toolkit.perception import verify as V
from toolkit.sim.camera import default_intrinsics
from toolkit.transforms import Transform

K = default_intrinsics()


def _camera(height: float = 0.8) -> np.ndarray:
    """A camera at ``height`` looking along the map's +x (optical z forward, x right, y down)."""
    m = np.eye(4)
    m[:3, :3] = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    m[2, 3] = height
    return m


def _wall_with_ball(wall_m: float = 3.0, ball_m: float = 2.0, box=(150, 110, 170, 130)):
    """A flat wall at ``wall_m`` with a ball-sized disc at ``ball_m`` where ``box`` is."""
    d = np.full((K.height, K.width), wall_m, np.float32)
    x0, y0, x1, y1 = box
    yy, xx = np.mgrid[0:K.height, 0:K.width]
    r = (x1 - x0) / 2
    d[(xx + 0.5 - (x0 + x1) / 2) ** 2 + (yy + 0.5 - (y0 + y1) / 2) ** 2 <= r * r] = ball_m
    return d


def test_features_tell_an_object_in_front_of_a_wall_from_the_wall_itself():
    box = (150.0, 110.0, 170.0, 130.0)  # 20 px at 2 m: 0.14 m, about a ball
    cam = _camera()
    obj = V.features(Detection("ball", box, 0.6, "ball"), _wall_with_ball(box=tuple(int(v) for v in box)), K, cam)
    wall = V.features(Detection("ball", box, 0.6, "ball"), np.full((K.height, K.width), 2.0, np.float32), K, cam)
    i = V.FEATURES.index("ring_behind")
    assert obj[i] > 0.5 and wall[i] == 0.0  # the ring behind the ball; the wall's ring at its own depth
    assert abs(obj[V.FEATURES.index("depth_m")] - 2.0) < 1e-6
    assert abs(obj[V.FEATURES.index("height_m")] - 0.8) < 0.05  # the box's centre is on the optical axis
    assert obj[V.FEATURES.index("width_known")] == 1.0
    # no depth in the middle of the box: nothing to check, the detection is kept
    assert V.features(Detection("ball", box, 0.6, "ball"), np.zeros((K.height, K.width), np.float32), K, cam) is None


def test_quantiles_and_the_width_ratio_are_numpys_own():
    from toolkit.perception.lift import log_width_ratio

    rng = np.random.default_rng(3)
    for n in (1, 2, 3, 10, 999, 4000):
        a = rng.uniform(0.5, 5.0, n)
        assert np.allclose(V.quantiles(a, (0.1, 0.5, 0.9)), np.percentile(a, [10, 50, 90]), rtol=0, atol=1e-12)
    depth = _wall_with_ball() + rng.normal(0, 0.01, (K.height, K.width)).astype(np.float32)
    for box in ((150.0, 110.0, 170.0, 130.0), (40.3, 60.7, 131.2, 200.9), (3.0, 3.0, 9.5, 8.2)):
        det = Detection("ball", box, 0.5, "ball")
        r = log_width_ratio(det, depth, K)
        f = V.features(det, depth, K, _camera())
        assert f[V.FEATURES.index("width_ratio")] == (0.0 if r is None else r)


def _records(rng, n=400):
    """Real detections with their ring behind them, false ones without, two classes."""
    out = []
    for i in range(n):
        real = i % 2 == 0
        f = rng.normal(0, 1, len(V.FEATURES))
        f[V.FEATURES.index("ring_behind")] = rng.uniform(0.4, 1.0) if real else rng.uniform(0.0, 0.5)
        out.append(("ball" if i % 4 < 2 else "can", f, real, real))
    return out


def test_fit_keeps_the_share_of_true_detections_it_says_and_drops_most_false_ones():
    recs = _records(np.random.default_rng(0))
    ver = V.fit(recs, keep=0.9)
    for c in ("ball", "can"):
        true = [ver.p_real(c, f) >= ver.threshold[c] for cc, f, real, _ in recs if cc == c and real]
        false = [ver.p_real(c, f) >= ver.threshold[c] for cc, f, real, _ in recs if cc == c and not real]
        assert np.mean(true) >= 0.9 and np.mean(false) < 0.5
    assert V.fit(recs, keep=1.0).threshold == {"ball": 0.0, "can": 0.0}  # keep everything: no gate
    few = [r for r in recs if r[0] == "ball"][:20]  # 10 true ones: too few to set a threshold on
    assert V.fit(few + [r for r in recs if r[0] == "can"], keep=0.9).threshold["ball"] == 0.0
    with pytest.raises(PerceptionError, match="no detections"):
        V.fit([])


def test_json_round_trip_and_damaged_verifiers_are_refused():
    ver = V.fit(_records(np.random.default_rng(1)), keep=0.9)
    back = V.Verifier.from_json(json.loads(json.dumps(ver.to_json())), "bank.yaml: verifier")
    f = np.random.default_rng(2).normal(0, 1, len(V.FEATURES))
    assert abs(back.p_real("ball", f) - ver.p_real("ball", f)) < 1e-4 and back.threshold.keys() == ver.threshold.keys()
    good = ver.to_json()
    bad = [
        ({**good, "features": good["features"][:-1]}, "are not this toolkit's"),
        ({**good, "mean": good["mean"][:3]}, "mean must be"),
        ({**good, "weights": [float("nan")] * len(V.FEATURES)}, "weights must be"),
        ({**good, "scale": [0.0] * len(V.FEATURES)}, "scale must be positive"),
        ({**good, "classes": {"unicorn": good["classes"]["ball"]}}, "not a catalogue class"),
        ({**good, "classes": {"ball": {**good["classes"]["ball"], "threshold": 1.5}}}, "threshold must be"),
        ("nonsense", "must be a mapping"),
    ]
    for d, msg in bad:
        with pytest.raises(PerceptionError, match=msg):
            V.Verifier.from_json(d, "bank.yaml: verifier")


def test_the_lifter_drops_what_the_check_rejects():
    from toolkit.perception.lift import Lifter

    box = (150.0, 110.0, 170.0, 130.0)
    depth = _wall_with_ball(box=tuple(int(v) for v in box))
    cam = Transform.from_matrix(_camera())
    frame = Frame(0, K, cam, Transform.identity(), np.zeros((K.height, K.width, 3), np.uint8), depth)
    det = Detection("ball", box, 0.6, "ball")
    seen = []

    def verify(dets, dep, k, camera):
        seen.append((list(dets), dep.shape, np.allclose(camera, _camera())))
        return []

    assert Lifter(verify=verify).lift(frame, [det]) == []
    assert seen == [([det], depth.shape, True)]
    assert len(Lifter(verify=lambda dets, *a: list(dets)).lift(frame, [det])) == 1


def test_an_object_inside_a_kept_container_passes_unchecked():
    ver = V.fit(_records(np.random.default_rng(4)), keep=0.9)
    ver = V.Verifier(ver.mean, ver.scale, ver.weights, {**ver.class_weights, "box": ver.class_weights["ball"]},
                     {**ver.bias, "box": ver.bias["ball"]}, {"ball": 1.0, "box": 0.0, "can": 1.0})  # balls never pass
    depth = np.full((K.height, K.width), 2.0, np.float32)
    ball = Detection("ball", (150.0, 110.0, 170.0, 130.0), 0.6, "ball")
    far_ball = Detection("ball", (20.0, 20.0, 40.0, 40.0), 0.6, "ball")
    box = Detection("box", (120.0, 90.0, 200.0, 160.0), 0.6, "box")
    assert ver.kept([ball, far_ball], depth, K, _camera()) == []
    assert ver.kept([ball, far_ball, box], depth, K, _camera()) == [ball, box]  # the box shelters the ball only
    assert ver.kept([ball], depth, K, _camera(), around=[box.box]) == [ball]  # a box another detector found
    shut = V.Verifier(ver.mean, ver.scale, ver.weights, ver.class_weights, ver.bias, {"ball": 1.0, "box": 1.0})
    assert shut.kept([ball, box], depth, K, _camera()) == []  # a container the check rejects shelters nothing


def test_fit_verifier_cli_writes_the_check_the_bank_loads_and_eval_reports_it(tmp_path, capsys):
    from toolkit.cli import main
    from toolkit.perception import data as D
    from toolkit.perception.bank import DetectorBank
    from toolkit.perception.train import SMOKE_CONFIG, train_bank

    out = tmp_path / "bank"
    train_bank(out, ["ball", "box"], general=False, cfg=SMOKE_CONFIG, train_spec=D.SMOKE, quiet=True, log=lambda *a: None)
    import torch

    from toolkit.integrity import sha256_file
    from toolkit.perception.model import NetSpec, TinyDet, export_onnx

    torch.manual_seed(0)
    net = TinyDet(NetSpec(1, 1.0)).eval()
    with torch.no_grad():  # an untrained net that fires all over: detections to fit on, real and false
        net.head[-1].bias[0] = -0.8
    export_onnx(net, out / "ball.onnx")
    meta = json.loads((out / "ball.json").read_text())
    meta["sha256"] = sha256_file(out / "ball.onnx")
    (out / "ball.json").write_text(json.dumps(meta))
    bank = str(out / "bank.yaml")
    assert main(["perception", "fit-verifier", "--bank", bank, "--smoke", "--keep", "1.5"]) == 2
    assert "--keep must be a share in (0, 1]" in capsys.readouterr().err
    assert main(["perception", "fit-verifier", "--bank", bank, "--smoke", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["keep"] == V.KEEP and [x["name"] for x in r["data"]] == ["smoke-calib", "smoke-calib-default"]
    loaded = DetectorBank.load(bank)
    assert loaded.verifier is not None and set(loaded.verifier.threshold) <= {"ball", "box"}
    assert main(["perception", "eval", "--bank", bank, "--smoke", "--no-outside", "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["depth_check"] is True and set(ev["without_depth_check"]) >= {"mean_ap50", "false_positives_per_frame"}
    raw = yaml.safe_load((out / "bank.yaml").read_text())
    raw["verifier"]["weights"] = raw["verifier"]["weights"][:2]  # damaged: refused, naming the file
    (out / "bank.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    with pytest.raises(PerceptionError, match=r"bank\.yaml: verifier: weights must be"):
        DetectorBank.load(bank)
    assert main(["perception", "eval", "--bank", bank, "--smoke", "--no-outside"]) == 2
    raw["verifier"] = None
    (out / "bank.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    assert DetectorBank.load(bank).verifier is None
