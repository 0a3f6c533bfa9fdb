"""The out-of-generator held-out set, precision and false positives in the evaluation, calibration on
its own set, domain randomization and mined hard negatives."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from toolkit.cli import main
from toolkit.errors import PerceptionError
from toolkit.perception import data as D
from toolkit.perception.evaluate import score_class
from toolkit.perception.outside import WORLDS_DIR, build_outside, load_manifest
from toolkit.perception.scenes import random_looks, random_scene

TINY_MANIFEST = """format: aptk-perception-heldout/1
views: {per_object: 1, distance: [1.2, 2.5], close_per_object: 0, seed: 5}
worlds:
  - file: kitchen.yaml
    lighting: [0.8, 1.0]
    background: "2a2a2a"
    looks:
      floor: {a: "e4e4e0", b: "c8c8c4", pattern: check, scale: 0.15}
      wall: {a: "e8c860", b: "dcbc54", pattern: plain}
"""


@pytest.fixture(scope="module")
def tiny_outside(tmp_path_factory):
    folder = tmp_path_factory.mktemp("outside-worlds")
    shutil.copy(WORLDS_DIR / "kitchen.yaml", folder / "kitchen.yaml")
    (folder / "manifest.yaml").write_text(TINY_MANIFEST)
    cache = tmp_path_factory.mktemp("outside-cache")
    return folder, cache, build_outside(cache, folder, quiet=True)


def test_bundled_worlds_are_valid_and_not_the_generators():
    from toolkit.sim.world import load_world

    man = load_manifest()
    assert len(man.worlds) >= 6 and man.distance == (1.2, 3.5)
    shapes = set()
    for w in man.worlds:
        world = load_world(w.path)  # validates
        assert {"floor", "wall"} <= set(w.looks)  # never the generator's default looks
        assert any(ob.kind == "box" for ob in world.obstacles)  # cabinets, crates or rocks: the generator has none
        shapes.add(len([ob for ob in world.obstacles if ob.kind == "wall"]))
    assert len(shapes) >= 4  # different room shapes, not the generator's four walls


def test_outside_set_has_depth_labels_and_a_version_that_follows_the_worlds(tiny_outside, tmp_path):
    folder, cache, s = tiny_outside
    from toolkit.sim.world import load_world

    world = load_world(folder / "kitchen.yaml")
    assert len(s) == len(world.objects) and s.depth.shape == (len(s), 240, 320) and s.poses.shape == (len(s), 2, 7)
    lab = s.labels
    assert (lab["box"][:, 2] > lab["box"][:, 0]).all() and (lab["pixels"] > 0).all()
    # every view shows its target: most objects appear in the labels of their own view
    names = s.meta["views"]
    shown = sum(any(int(lab["cls"][r]) == D.CLASS_NAMES.index(world.by_id[n.split(":")[1]].class_name)
                    for r in s.rows(i)) for i, n in enumerate(names))
    assert shown >= 0.8 * len(s)
    assert build_outside(cache, folder, quiet=True).path == s.path  # cached
    f2 = tmp_path / "w"
    shutil.copytree(folder, f2)
    (f2 / "manifest.yaml").write_text(TINY_MANIFEST.replace("seed: 5", "seed: 6"))
    assert load_manifest(f2).version != load_manifest(folder).version


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("kitchen.yaml", "nope.yaml"), "not found"),
    (lambda t: t.replace("pattern: check", "pattern: tartan"), "unknown pattern 'tartan'"),
    (lambda t: t.replace('"2a2a2a"', '"2a2a"'), "6 hex digits"),
    (lambda t: t.replace("aptk-perception-heldout/1", "x/2"), "format must be"),
])
def test_bad_manifests_name_the_problem(tmp_path, edit, message):
    shutil.copy(WORLDS_DIR / "kitchen.yaml", tmp_path / "kitchen.yaml")
    (tmp_path / "manifest.yaml").write_text(edit(TINY_MANIFEST))
    with pytest.raises(PerceptionError, match=message):
        load_manifest(tmp_path)


def test_precision_and_what_false_positives_lie_on():
    gts = [[((10, 10, 50, 50), True), ((200, 10, 204, 14), False)]]
    others = [[("ball", (10, 10, 50, 50)), ("ball", (200, 10, 204, 14)), ("can", (100, 100, 140, 140))]]
    dets = [[(0.9, (11, 11, 50, 50)),  # true positive
             (0.8, (12, 10, 52, 49)),  # a second box on the same ball: a false positive, but on a ball
             (0.7, (101, 100, 140, 141)),  # on the can
             (0.6, (250, 150, 300, 200)),  # on nothing: background
             (0.5, (200, 10, 204, 14)),  # on the ignored small ball: neither
             (0.2, (0, 200, 20, 220))]]  # below the operating point
    s = score_class(dets, gts, recall_threshold=0.3, others_per_image=others)
    assert (s.tp, s.fp) == (1, 3) and s.precision == pytest.approx(0.25)
    assert s.false_on == {"can": 1, "background": 1} and s.false_positives == 2


def test_domain_randomized_scenes_looks_and_camera_effects_are_seeded():
    plain = random_scene(12)
    assert [ob.kind for ob in plain.obstacles] in ([], ["wall"] * 4)
    a, b = random_scene(12, randomize=True), random_scene(12, randomize=True)
    assert [(o.id, o.position) for o in a.objects] == [(o.id, o.position) for o in b.objects]
    kinds = [ob.kind for s in range(30_000, 30_010) for ob in random_scene(s, randomize=True).obstacles]
    assert kinds.count("box") >= 10
    la, bga = random_looks(12, a)
    lb, bgb = random_looks(12, a)
    assert la == lb and bga == bgb and la["wall"] != random_looks(13, a)[0]["wall"]
    img = np.full((24, 32, 3), 128, np.uint8)
    e1 = D.camera_effects(img, np.random.default_rng(1))
    assert e1.shape == img.shape and e1.dtype == np.uint8 and not np.array_equal(e1, img)
    assert np.array_equal(e1, D.camera_effects(img, np.random.default_rng(1)))
    assert D.TRAIN_DR.version() != D.DataSpec(**{**D.TRAIN_DR.__dict__, "randomize": False}).version()
    assert D.TRAIN.version() == "064b6f278afc"  # the plain sets keep their version (and their images)


def test_scene_looks_change_the_rendered_walls():
    from toolkit.sim.camera import camera_in_base, default_intrinsics
    from toolkit.sim.render import Renderer, SceneModel
    from toolkit.sim.shapes import PLAIN, Material
    from toolkit.transforms import Transform

    world = random_scene(3, randomize=True)
    cam = Transform.from_xy_yaw(0.0, 0.0, 0.0) @ camera_in_base()
    k = default_intrinsics()
    plain = Renderer(world, k, noise=False).render(cam)
    red = Material((0.9, 0.05, 0.05), (0.9, 0.05, 0.05), PLAIN, 0.1)
    looks = {"wall": red, "obstacle": red, **{ob.id: red for ob in world.obstacles}}
    ren = Renderer(world, k, noise=False, model=SceneModel(world, looks)).render(cam)
    static = plain.object_ids < 0  # walls, floor, obstacles, background
    assert np.array_equal(plain.object_ids, ren.object_ids) and np.array_equal(plain.depth, ren.depth)
    changed = np.abs(plain.rgb.astype(int) - ren.rgb.astype(int)).sum(-1) > 30
    assert changed[static].mean() > 0.05 and not changed[~static].any()


def test_mined_false_positives_lie_off_the_class_and_feed_the_sampler(tmp_path):
    import torch

    from toolkit.perception.model import NetSpec, TinyDet
    from toolkit.perception.train import MINE_THRESHOLD, Sampler, mine_false_positives

    s = D.build(D.SMOKE, tmp_path, quiet=True)
    torch.manual_seed(0)
    net = TinyDet(NetSpec(1, 1.0))
    with torch.no_grad():  # fire everywhere: every peak off a ball is a false positive
        net.head[-1].bias[0] = 4.0
    mined = mine_false_positives(net, s, ["ball"], np.random.default_rng(0), n_images=6)
    assert mined and MINE_THRESHOLD > 0
    lab = s.labels
    from toolkit.perception.boxes import iou

    for i, box in mined:
        balls = [tuple(lab["box"][r]) for r in s.rows(i) if lab["cls"][r] == D.CLASS_NAMES.index("ball")]
        assert all(iou(box, g) < 0.3 for g in balls)
    smp = Sampler(s, ["ball"], np.random.default_rng(1), zoom=2.0, mine=1.0)
    smp.set_mined(mined[:1])
    x = smp.sample()[0]
    assert x.shape == (3, 120, 160)


def test_training_with_mining_is_reproducible(tmp_path):
    from toolkit.perception.train import SMOKE_CONFIG, TrainConfig, train_bank

    cfg = TrainConfig(**{**SMOKE_CONFIG.to_json(), "steps": 6,
                         "overrides": (("ball", 6, 0.3, 2.0, 8.0, 64, (("mine", 0.5),)),)})
    for out in (tmp_path / "a", tmp_path / "b"):
        train_bank(out, ["ball"], general=False, cfg=cfg, train_spec=D.SMOKE, quiet=True, log=lambda *a: None)
    assert (tmp_path / "a" / "ball.onnx").read_bytes() == (tmp_path / "b" / "ball.onnx").read_bytes()
    meta = json.loads((tmp_path / "a" / "ball.json").read_text())
    assert meta["training"]["sampling"]["mine"] == 0.5 and len(meta["training"]["mined_false_positives"]) == 2


def test_cli_eval_reports_the_outside_set_and_records_calibrations_fitted_elsewhere(tiny_outside, tmp_path, capsys):
    from toolkit.perception.bank import DetectorBank
    from toolkit.perception.train import GENERAL_CLASSES, SMOKE_CONFIG, train_bank

    folder, _, _ = tiny_outside
    out = tmp_path / "bank"
    train_bank(out, ["ball", "box"], general=True, cfg=SMOKE_CONFIG, train_spec=D.SMOKE, quiet=True, log=lambda *a: None)
    rc = main(["perception", "eval", "--bank", str(out / "bank.yaml"), "--smoke", "--outside", str(folder), "--json"])
    assert rc == 0
    r = json.loads(capsys.readouterr().out)
    o = r["outside"]
    assert o["data"]["worlds"] == ["kitchen.yaml"] and o["false_positives_per_frame"] >= 0
    assert o["classes"]["ball"]["detector"] == "ball" and "false_on" in o["classes"]["ball"]
    assert o["classes"]["mug"]["detector"] == "general"  # no per-class mug detector here
    assert set(o["multi_class"]["general"]) == set(GENERAL_CLASSES)  # the general detector outside, per class
    assert "precision" in r["classes"]["box"] and "calibration" not in r
    rc = main(["perception", "eval", "--bank", str(out / "bank.yaml"), "--smoke", "--outside", str(folder), "--record"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "out-of-generator set outside" in text and "operating thresholds picked on smoke-calib " in text
    assert "calibrations fitted on smoke-calib-default " in text  # not on the set the thresholds were picked on
    meta = json.loads((out / "ball.json").read_text())
    assert meta["metrics"]["calibration_data"]["name"] == "smoke-calib-default" and "outside" in meta["metrics"]
    assert meta["metrics"]["thresholds_data"]["name"] == "smoke-calib"
    meta = json.loads((out / "general.json").read_text())
    assert set(meta["metrics"]["outside"]["per_class"]) == set(GENERAL_CLASSES)
    from toolkit.perception.report import THRESHOLD_GRID

    bank = DetectorBank.load(out / "bank.yaml")  # loads with what was written
    assert all(bank.get(n).threshold in THRESHOLD_GRID for n in ("ball", "box"))
    assert set(bank.get("ball").calibration) == {"ball"}


def test_cached_raw_outputs_give_the_banks_detections(tmp_path):
    from toolkit.perception.bank import DetectorBank
    from toolkit.perception.evaluate import CachedDetections, raw_detections
    from toolkit.perception.train import SMOKE_CONFIG, train_bank

    out = tmp_path / "bank"
    train_bank(out, ["ball", "box"], general=False, cfg=SMOKE_CONFIG, train_spec=D.SMOKE, quiet=True, log=lambda *a: None)
    import torch

    from toolkit.integrity import sha256_file
    from toolkit.perception.model import NetSpec, TinyDet, export_onnx

    torch.manual_seed(0)
    net = TinyDet(NetSpec(1, 1.0)).eval()
    with torch.no_grad():  # an untrained net that fires: scores around 0.3 with peaks all over
        net.head[-1].bias[0] = -0.8
    export_onnx(net, out / "ball.onnx")
    meta = json.loads((out / "ball.json").read_text())
    meta["sha256"] = sha256_file(out / "ball.onnx")
    (out / "ball.json").write_text(json.dumps(meta))
    bank = DetectorBank.load(out / "bank.yaml")
    bank.get("ball").threshold = 0.3
    s = D.build(D.SMOKE_EVAL, tmp_path / "cache", quiet=True)
    cached = CachedDetections(bank, s)
    assert list((s.path / "raw").glob("ball-*.json"))  # written once, read back the second time
    assert raw_detections(bank.get("ball"), s) == cached.raws["ball"]
    n = 0
    for i in range(len(s)):
        a = bank.detect(np.asarray(s.images[i]), bank.names)
        b = cached.detect(i, bank.names)
        assert [(d.class_name, d.box, d.score, d.evidence) for d in a] == [(d.class_name, d.box, d.score, d.evidence) for d in b]
        n += len(a)
    assert n > 0


def test_cli_record_keep_calibrations_writes_thresholds_only(tmp_path, capsys):
    import yaml

    from toolkit.perception.report import THRESHOLD_GRID
    from toolkit.perception.train import SMOKE_CONFIG, train_bank

    out = tmp_path / "bank"
    train_bank(out, ["ball", "box"], general=True, cfg=SMOKE_CONFIG, train_spec=D.SMOKE, quiet=True, log=lambda *a: None)
    d = yaml.safe_load((out / "bank.yaml").read_text())
    kept = {"a": 1.5, "b": -0.25, "base_rate": 0.4, "n": 99}
    for e in d["detectors"]:
        e["calibration"] = {c: dict(kept) for c in e["classes"]}
        e["threshold"] = 0.7  # the pick below starts from the lowest of the grid
    (out / "bank.yaml").write_text(yaml.safe_dump(d, sort_keys=False))
    rc = main(["perception", "eval", "--bank", str(out / "bank.yaml"), "--smoke", "--record", "--keep-calibrations"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "operating thresholds picked (calibrations kept) on smoke-calib " in text
    assert "calibrations kept, their recalls measured on smoke-calib-default " in text
    after = {e["name"]: e for e in yaml.safe_load((out / "bank.yaml").read_text())["detectors"]}
    for name in ("ball", "box"):
        assert after[name]["threshold"] in THRESHOLD_GRID
        # not refitted: only the recall (when enough objects count) is measured at the new threshold
        assert {k: v for k, v in after[name]["calibration"][name].items() if k != "recall"} == kept
    assert after["general"]["threshold"] == 0.7  # the multi-class detector keeps its own
    meta = json.loads((out / "ball.json").read_text())["metrics"]
    assert meta["thresholds_data"]["name"] == "smoke-calib" and "note" in meta["calibration_data"]


def test_cli_record_recall_keep_sets_every_threshold_and_refuses_bad_shares(tmp_path, capsys):
    import yaml

    from toolkit.perception.report import THRESHOLD_GRID
    from toolkit.perception.train import SMOKE_CONFIG, train_bank

    out = tmp_path / "bank"
    train_bank(out, ["ball", "box"], general=True, cfg=SMOKE_CONFIG, train_spec=D.SMOKE, quiet=True, log=lambda *a: None)
    bank = str(out / "bank.yaml")
    for bad in (["--recall-keep", "0.7"], ["--record", "--recall-keep", "1.5"], ["--record", "--recall-keep", "0"]):
        assert main(["perception", "eval", "--bank", bank, "--smoke", *bad]) == 2
        assert "--recall-keep needs --record and a share in (0, 1]" in capsys.readouterr().err
    d = yaml.safe_load((out / "bank.yaml").read_text())
    for e in d["detectors"]:
        e["threshold"] = 0.123  # off the grid: a threshold kept rather than picked stays this
    (out / "bank.yaml").write_text(yaml.safe_dump(d, sort_keys=False))
    rc = main(["perception", "eval", "--bank", bank, "--smoke", "--record", "--recall-keep", "0.5", "--json"])
    assert rc == 0
    r = json.loads(capsys.readouterr().out)
    assert r["calibration"]["rule"] == {"recall_keep": 0.5}
    after = {e["name"]: e for e in yaml.safe_load((out / "bank.yaml").read_text())["detectors"]}
    assert all(after[n]["threshold"] in THRESHOLD_GRID for n in ("ball", "box", "general"))  # the general one too
