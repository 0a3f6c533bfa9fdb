"""Training the bank's detectors from a rendered set: shared pretraining, then one fine-tune each.

One 20-class network of the per-class architecture is pretrained on every image (cached). Each
detector (a per-class one, or the multi-class general one) starts from it with only its own heat
channels and fine-tunes on its own class-balanced batches: half are crops around its objects, 30 %
crops around other classes' objects (hard negatives), the rest whole images at half resolution;
crops are sometimes zoomed in, with flips and brightness / contrast jitter. Objects too small or too
truncated to learn from are "ignore" rather than negative. Every random choice follows the
detector's seed, so ``aptk perception train`` reproduces the committed weights, and training a subset
of classes gives the same weights for those as a full run.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from ..atomic import write_json_atomic
from ..classes import CLASS_NAMES, class_index
from ..errors import PerceptionError
from ..progress import progress_bar

SAMPLE_W, SAMPLE_H = 160, 120
MIN_PIXELS = 30  # objects with fewer visible pixels are ignored in training
MIN_SIDE = 4.0  # ... and objects whose box side in the sample is below this

# The general detector covers the catalogue classes a stock COCO model also knows (as the paper's
# YOLOv3 COCO detector did); the per-class tiny detectors cover every class.
GENERAL_CLASSES: tuple[str, ...] = ("ball", "bottle", "mug", "bowl", "banana", "apple", "chair", "plant", "table",
                                    "laptop", "backpack", "book")


# Detectors of large objects, which can show several separate heat peaks for one object, get box NMS
# at this IoU in a new bank.yaml; the others keep the peak test alone (measurements: docs/perception.md).
NMS_DETECTORS = ("chair", "table", "barrel")
NMS_IOU = 0.5


@dataclass(frozen=True)
class TrainConfig:
    pretrain_steps: int = 1500
    steps: int = 500  # fine-tuning steps per per-class detector
    general_steps: int = 800
    batch: int = 16
    lr: float = 3e-3
    finetune_lr: float = 2e-3
    weight_decay: float = 1e-4
    width: float = 1.0
    seed: int = 0
    threads: int = 1  # the machine is shared: one thread trains faster than two fighting for cores
    # Sampling recipe: crops are zoomed in up to ``zoom`` times (half of them), and objects smaller
    # than ``min_side`` pixels or ``min_pixels`` visible pixels in the sample are "ignore".
    zoom: float = 2.0
    min_side: float = 8.0
    min_pixels: int = 64
    # Per-detector departures: (name, steps, hard-negative fraction, zoom, min_side, min_pixels[, extras]).
    # ``confusers`` are the classes each detector fired on; every recipe was kept only where its
    # held-out AP50 improved (the history of each: docs/perception.md, "Training history").
    overrides: tuple[tuple, ...] = (
        ("ball", 3000, 0.55, 2.0, 8.0, 64, (("close", True), ("positives", 0.4), ("confusers", ("crackers_box", "can", "mug", "apple"))),),
        ("box", 500, 0.3, 1.0, 4.0, 30),
        ("crackers_box", 1400, 0.35, 1.0, 4.0, 30, (("close", True), ("confusers", ("ball", "apple", "bottle"))),),
        ("bowl", 3000, 0.35, 2.0, 8.0, 64, (("close", True), ("confusers", ("laptop", "book", "ball")), ("dr", True),
                                            ("mine", 0.25)),),
        ("mug", 3000, 0.35, 2.0, 8.0, 64, (("close", True), ("confusers", ("can", "bottle", "book", "bucket")),
                                           ("small", True), ("width", 2.0)),),
        # table and chair run on the half-resolution image (``input_scale``): full-resolution crops of
        # 160x120 never showed them whole at the size they have close up.
        ("table", 4500, 0.35, 2.0, 8.0, 64, (("close", True), ("confusers", ("chair", "box")), ("input_scale", 0.5)),),
        ("chair", 3000, 0.35, 2.0, 8.0, 64, (("close", True), ("confusers", ("table", "barrel", "backpack")),
                                             ("input_scale", 0.5)),),
        # apple, banana, mug and hammer: twice the channels (``width`` 2) and the very close views of
        # ``data.TRAIN_SMALL`` (``small``): too few learnable instances and too small a net otherwise.
        ("apple", 3000, 0.4, 2.0, 8.0, 64, (("close", True), ("confusers", ("ball", "crackers_box", "banana")),
                                            ("small", True), ("width", 2.0)),),
        ("hammer", 3600, 0.35, 2.0, 8.0, 64, (("close", True), ("confusers", ("banana", "book", "drill")),
                                              ("small", True), ("width", 2.0)),),
        ("bottle", 3000, 0.3, 2.0, 8.0, 64, (("dr", True), ("mine", 0.25)),),
        ("bucket", 3000, 0.3, 2.0, 8.0, 64, (("dr", True), ("mine", 0.25)),),
        ("cone", 3000, 0.3, 2.0, 8.0, 64, (("dr", True), ("mine", 0.25)),),
        ("book", 3000, 0.3, 2.0, 8.0, 64, (("dr", True), ("mine", 0.25)),),
        ("can", 1400, 0.35, 2.0, 8.0, 64, (("close", True), ("confusers", ("ball", "drill", "bottle", "mug"))),),
        ("banana", 3000, 0.35, 2.0, 8.0, 64, (("close", True), ("confusers", ("drill", "hammer", "apple")),
                                              ("small", True), ("width", 2.0), ("dr", True), ("mine", 0.25)),),
        ("laptop", 3000, 0.35, 2.0, 8.0, 64, (("close", True), ("confusers", ("backpack", "chair", "bucket"))),),
        ("backpack", 1400, 0.35, 2.0, 8.0, 64, (("close", True), ("confusers", ("laptop", "chair", "barrel"))),),
        ("drill", 1400, 0.35, 2.0, 8.0, 64, (("close", True), ("confusers", ("can", "bottle", "ball"))),),
        ("barrel", 3000, 0.35, 2.0, 8.0, 64, (("close", True), ("confusers", ("plant", "chair", "backpack")),
                                              ("dr", True), ("mine", 0.25)),),
    )

    def plan(self, name: str, default_steps: int) -> dict:
        """Steps and sampling recipe of one detector.

        An override may carry a 7th item, ``((key, value), ...)`` extras: ``close`` (also train on
        ``data.TRAIN_CLOSE``, the close views of small objects), ``small`` (and on ``data.TRAIN_SMALL``,
        very close views of the four smallest classes), ``width`` (channel multiplier, default 1),
        ``input_scale`` (0.5: the detector runs on the half-resolution image), ``positives`` (share of crops around
        the detector's own objects, default 0.5), ``confusers`` (classes whose objects make up
        half of the hard-negative crops: the ones this detector mistakes for its own), ``dr`` (also
        train on the domain-randomized views of ``data.TRAIN_DR``) and ``mine`` (share of crops around
        the detector's own false positives, mined during training: ``mine_false_positives``).
        """
        for n, steps, neg, zoom, side, pix, *extra in self.overrides:
            if n == name:
                plan = {"steps": steps, "negatives": neg, "zoom": zoom, "min_side": side, "min_pixels": pix}
                for k, v in (extra[0] if extra else ()):
                    plan[k] = list(v) if isinstance(v, tuple) else v
                return plan
        return {"steps": default_steps, "negatives": 0.3, "zoom": self.zoom, "min_side": self.min_side,
                "min_pixels": self.min_pixels}

    def to_json(self) -> dict:
        return asdict(self)


PRETRAIN_FIELDS = ("pretrain_steps", "batch", "lr", "weight_decay", "width", "seed", "threads")
# (pretraining used the first recipe: no zoom, 4 px / 30 px; see pretrain())
SMOKE_CONFIG = TrainConfig(pretrain_steps=10, steps=4, general_steps=4, batch=4, overrides=())


@dataclass
class TrainResult:
    name: str
    classes: tuple[str, ...]
    seed: int
    steps: int
    seconds: float
    final_loss: float
    losses: list[float] = field(default_factory=list)
    mined: list[int] = field(default_factory=list)  # false positives found in each mining round


def detector_seed(base: int, name: str) -> int:
    """A detector's own seed: the run's base seed plus a stable number for its name."""
    return base * 1000 + (CLASS_NAMES.index(name) if name in CLASS_NAMES else 999)


class Sampler:
    """Draws (image, heat, ignore, ltrb, regw) training samples for a set of classes.

    ``balanced``: half the samples are crops around this detector's objects, ``negatives`` (0.3) crops
    around other classes' objects (hard negatives), the rest whole images; otherwise (pretraining) crops
    around any object or whole images.
    """

    def __init__(self, data, classes: Sequence[str], rng: np.random.Generator, balanced: bool = True,
                 negatives: float = 0.3, zoom: float = 1.0, min_side: float = MIN_SIDE,
                 min_pixels: int = MIN_PIXELS, positives: float = 0.5, confusers: Sequence[str] = (),
                 scale: float = 1.0, mine: float = 0.0) -> None:
        self.data = data
        # share of samples cropped around mined false positives (``set_mined``: where this detector,
        # part-trained, fired on no object of its classes), drawn first once there are any
        self.mine = float(mine)
        self.mined: list[tuple[int, tuple[float, float, float, float]]] = []
        self.scale = float(scale)  # the detector's input is the image scaled by this (0.5: half resolution)
        self.negatives = float(negatives)
        self.positives = float(positives)
        self.zoom, self.min_side, self.min_pixels = float(zoom), float(min_side), int(min_pixels)
        self.cls_idx = np.array([class_index(c) for c in classes])
        self.local = {int(c): i for i, c in enumerate(self.cls_idx)}
        self.rng = rng
        self.balanced = balanced
        lab = data.labels
        big = lab["pixels"] >= MIN_PIXELS
        mine = np.isin(lab["cls"], self.cls_idx) & big
        self.pos_rows = np.flatnonzero(mine)
        self.neg_rows = np.flatnonzero(~np.isin(lab["cls"], self.cls_idx) & big)
        self.any_rows = np.flatnonzero(big)
        conf = np.array([class_index(c) for c in confusers], dtype=np.int64)
        self.confuser_rows = np.flatnonzero(np.isin(lab["cls"], conf) & big) if len(conf) else np.zeros(0, np.int64)
        if len(self.pos_rows) == 0:
            raise PerceptionError(f"no training objects of classes {list(classes)} in {data.path}; "
                                  "train other classes (--classes), or render a larger set")

    def _pick_row(self) -> int:
        rng = self.rng
        u = rng.random()
        if not self.balanced:
            return int(self.any_rows[rng.integers(len(self.any_rows))]) if u < 0.6 else -1
        if u < self.positives:
            return int(self.pos_rows[rng.integers(len(self.pos_rows))])
        if u < self.positives + self.negatives and len(self.neg_rows):
            if len(self.confuser_rows) and rng.random() < 0.5:
                return int(self.confuser_rows[rng.integers(len(self.confuser_rows))])
            return int(self.neg_rows[rng.integers(len(self.neg_rows))])
        return -1

    def set_mined(self, mined: list[tuple[int, tuple[float, float, float, float]]]) -> None:
        self.mined = list(mined)

    def sample(self):
        from .model import encode_targets
        import cv2

        rng = self.rng
        lab = self.data.labels
        centre = None  # the box a crop is taken around
        if self.mined and self.mine > 0 and rng.random() < self.mine:
            img_i, centre = self.mined[int(rng.integers(len(self.mined)))]
            row = -2
        else:
            row = self._pick_row()
            img_i = int(lab["image"][row]) if row >= 0 else int(rng.integers(len(self.data)))
            centre = lab["box"][row] if row >= 0 else None
        img = np.asarray(self.data.images[img_i])
        h, w = img.shape[:2]
        rows = self.data.rows(img_i)
        boxes = lab["box"][rows].astype(np.float32).copy()
        full_area = np.maximum((boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1]), 1.0)
        if row == -1 or rng.random() < 0.2:  # whole image at half resolution
            s = SAMPLE_W / w
            x = cv2.resize(img, (SAMPLE_W, SAMPLE_H), interpolation=cv2.INTER_AREA)
            boxes *= s
            px_scale = s * s
        else:  # full-resolution crop near the chosen object, sometimes zoomed in (small objects look bigger)
            z = 1.0 if self.zoom <= 1.0 or rng.random() < 0.5 else float(rng.uniform(1.0, self.zoom))
            z *= self.scale  # a half-resolution detector sees objects at half their size, zoomed up to 2x
            cw, ch = min(w, int(round(SAMPLE_W / z))), min(h, int(round(SAMPLE_H / z)))
            b = centre
            cx = (b[0] + b[2]) / 2 + rng.uniform(-0.35, 0.35) * cw
            cy = (b[1] + b[3]) / 2 + rng.uniform(-0.35, 0.35) * ch
            x0 = int(np.clip(cx - cw / 2, 0, w - cw))
            y0 = int(np.clip(cy - ch / 2, 0, h - ch))
            x = img[y0 : y0 + ch, x0 : x0 + cw]
            boxes -= np.array([x0, y0, x0, y0], np.float32)
            if (cw, ch) != (SAMPLE_W, SAMPLE_H):
                sx, sy = SAMPLE_W / cw, SAMPLE_H / ch
                # shrinking as the detector's runner does (INTER_AREA), enlarging smoothly
                x = cv2.resize(x, (SAMPLE_W, SAMPLE_H), interpolation=cv2.INTER_AREA if cw > SAMPLE_W else cv2.INTER_LINEAR)
                boxes *= np.array([sx, sy, sx, sy], np.float32)
                px_scale = sx * sy
            else:
                px_scale = 1.0
        cl = boxes.copy()
        cl[:, [0, 2]] = np.clip(cl[:, [0, 2]], 0, SAMPLE_W)
        cl[:, [1, 3]] = np.clip(cl[:, [1, 3]], 0, SAMPLE_H)
        kept = (cl[:, 2] - cl[:, 0]) * (cl[:, 3] - cl[:, 1]) / (full_area * px_scale)
        x = np.ascontiguousarray(x)
        if rng.random() < 0.5:
            x = x[:, ::-1]
            cl = np.stack([SAMPLE_W - cl[:, 2], cl[:, 1], SAMPLE_W - cl[:, 0], cl[:, 3]], 1)
        # brightness / contrast jitter
        a = rng.uniform(0.75, 1.25)
        bsh = rng.uniform(-20, 20)
        x = np.clip(x.astype(np.float32) * a + bsh, 0, 255)
        labels = []
        use_boxes = []
        for k, r in enumerate(rows):
            c = int(lab["cls"][r])
            if c not in self.local:
                continue
            bw, bh = cl[k, 2] - cl[k, 0], cl[k, 3] - cl[k, 1]
            if bw <= 0 or bh <= 0:
                continue
            ok = lab["pixels"][r] * px_scale >= self.min_pixels and min(bw, bh) >= self.min_side and kept[k] >= 0.5
            use_boxes.append(cl[k])
            labels.append(self.local[c] if ok else -1)
        bx = np.array(use_boxes, np.float32).reshape(-1, 4)
        heat, ign, ltrb, regw = encode_targets(bx, np.array(labels, np.int64), len(self.cls_idx), SAMPLE_H, SAMPLE_W)
        return x.transpose(2, 0, 1) / 255.0, heat, ign, ltrb, regw

    def batch(self, n: int):
        import torch

        parts = [self.sample() for _ in range(n)]
        return [torch.from_numpy(np.stack([p[i] for p in parts]).astype(np.float32)) for i in range(5)]


MINE_IMAGES = 500  # training images a part-trained detector runs on to find where it fires falsely
MINE_THRESHOLD = 0.2
MINE_ROUNDS = (0.3, 0.65)  # when (share of the steps) the false positives are mined again


def mine_false_positives(net, data, classes: Sequence[str], rng: np.random.Generator, scale: float = 1.0,
                         n_images: int = MINE_IMAGES) -> list[tuple[int, tuple[float, float, float, float]]]:
    """(image index, box in image pixels) of ``net``'s detections scoring at least MINE_THRESHOLD that
    overlap no object of ``classes`` (IoU < 0.3, objects of any size): walls, cabinets, other classes."""
    import cv2
    import torch

    from .boxes import iou
    from .model import ExportWrapper, decode

    cls_idx = {class_index(c) for c in classes}
    lab = data.labels
    picks = np.sort(rng.choice(len(data), size=min(n_images, len(data)), replace=False))
    wrapper = ExportWrapper(net)
    was_training = net.training
    net.eval()
    out = []
    with torch.no_grad():
        for i in picks:
            img = np.asarray(data.images[int(i)])
            h, w = img.shape[:2]
            iw, ih = int(round(w * scale)), int(round(h * scale))
            x = cv2.resize(img, (iw, ih), interpolation=cv2.INTER_AREA) if (iw, ih) != (w, h) else img
            heat, peak, ltrb = wrapper(torch.from_numpy(np.ascontiguousarray(x.transpose(2, 0, 1)[None], np.float32) / 255.0))
            dets = decode(heat[0].numpy(), peak[0].numpy(), ltrb[0].numpy(), MINE_THRESHOLD, 20, (iw, ih))
            own = [tuple(lab["box"][r]) for r in data.rows(int(i)) if int(lab["cls"][r]) in cls_idx]
            for _, _, b in dets:
                box = (b[0] / scale, b[1] / scale, b[2] / scale, b[3] / scale)
                if box[2] - box[0] >= 4 and box[3] - box[1] >= 4 and not any(iou(box, g) >= 0.3 for g in own):
                    out.append((int(i), box))
    net.train(was_training)
    return out


def slice_classes(state: dict, all_classes: Sequence[str], keep: Sequence[str]) -> dict:
    """A pretrained state dict cut down to the heat channels of ``keep`` (the box rows stay)."""
    import torch

    rows = [list(all_classes).index(c) for c in keep] + list(range(len(all_classes), len(all_classes) + 4))
    out = dict(state)
    for key in ("head.1.weight", "head.1.bias"):
        out[key] = state[key][torch.tensor(rows)].clone()
    return out


def train_detector(data, name: str, classes: Sequence[str], cfg: TrainConfig, *, width: float, steps: int,
                   init: dict | None = None, balanced: bool = True, lr: float | None = None, negatives: float = 0.3,
                   zoom: float = 1.0, min_side: float = MIN_SIDE, min_pixels: int = MIN_PIXELS, positives: float = 0.5,
                   confusers: Sequence[str] = (), scale: float = 1.0, mine: float = 0.0, quiet: bool = False):
    """Train one detector (from ``init`` weights when given); returns (net, TrainResult). With ``mine``,
    the part-trained detector's false positives on the training images are mined at MINE_ROUNDS of the
    steps and that share of later samples is cropped around them."""
    import torch

    from .model import NetSpec, TinyDet, focal_loss, giou_loss

    seed = detector_seed(cfg.seed, name)
    torch.manual_seed(seed)
    torch.set_num_threads(cfg.threads)
    rng = np.random.default_rng(seed)
    net = TinyDet(NetSpec(len(classes), width))
    if init is not None:
        net.load_state_dict(init)
    sampler = Sampler(data, classes, rng, balanced=balanced, negatives=negatives, zoom=zoom, min_side=min_side,
                      min_pixels=min_pixels, positives=positives, confusers=confusers, scale=scale, mine=mine)
    mine_rng = np.random.default_rng([seed, 3])
    mine_at = {int(round(f * steps)) for f in MINE_ROUNDS} if mine > 0 else set()
    mined_counts: list[int] = []
    lr = cfg.lr if lr is None else lr
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=cfg.weight_decay)
    warm = max(1, steps // 20)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda i: min(1.0, (i + 1) / warm) * 0.5 * (1 + math.cos(math.pi * min(i, steps) / steps)))
    losses: list[float] = []
    t0 = time.perf_counter()
    net.train()
    with progress_bar(f"train {name}", steps, quiet=quiet, unit="step") as advance:
        for step in range(steps):
            if step in mine_at:
                sampler.set_mined(mine_false_positives(net, data, classes, mine_rng, scale))
                mined_counts.append(len(sampler.mined))
            x, heat, ign, ltrb, regw = sampler.batch(cfg.batch)
            logits, box = net(x)
            loss = focal_loss(logits, heat, ign) + 2.0 * giou_loss(box, ltrb, regw)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
            opt.step()
            sched.step()
            losses.append(float(loss.detach()))
            advance(1, loss=f"loss {np.mean(losses[-20:]):.3f}")
    net.eval()
    res = TrainResult(name, tuple(classes), seed, steps, time.perf_counter() - t0, float(np.mean(losses[-20:])), losses,
                      mined_counts)
    return net, res


def pretrain(data, cfg: TrainConfig, cache_dir: Path, *, quiet: bool = False, log=print) -> dict:
    """The shared starting point: one 20-class net of the per-class width, trained on every class.

    Cached (safetensors) by data version and config, so training a subset of classes later starts
    from the same weights and reproduces the same detectors.
    """
    import hashlib

    from safetensors.torch import load_file, save_file

    relevant = {k: v for k, v in cfg.to_json().items() if k in PRETRAIN_FIELDS}
    key = hashlib.sha1(json.dumps({"data": data.version, "cfg": relevant}, sort_keys=True).encode()).hexdigest()[:12]
    path = Path(cache_dir) / f"pretrain-{key}.safetensors"
    if path.is_file():
        return load_file(str(path))
    net, res = train_detector(data, "pretrain", list(CLASS_NAMES), cfg, width=cfg.width, steps=cfg.pretrain_steps,
                              balanced=False, quiet=quiet)
    log(f"pretrained the shared 20-class net: {res.steps} steps in {res.seconds:.1f} s, loss {res.final_loss:.3f}")
    state = {k: v.detach().clone().contiguous() for k, v in net.state_dict().items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    from ..atomic import atomic_path

    with atomic_path(path) as tmp:
        save_file(state, str(tmp))
    return state


def train_bank(out_dir: Path, classes: Sequence[str] | None = None, *, general: bool = True,
               cfg: TrainConfig = TrainConfig(), train_spec=None, quiet: bool = False, command: str | None = None,
               jobs: int = 1, log=print) -> list[TrainResult]:
    """Render (or reuse) the training set, pretrain (or reuse) the shared net, fine-tune each detector,
    export ONNX + metadata, write bank.yaml. ``jobs`` > 1 fine-tunes in that many processes."""
    from . import data as D

    classes = list(classes) if classes else list(CLASS_NAMES)
    bad = [c for c in classes if c not in CLASS_NAMES and c != "general"]
    if bad:
        raise PerceptionError(f"unknown classes {bad}; classes are {', '.join(CLASS_NAMES)} (and general, the "
                              "multi-class detector)")
    spec = train_spec or D.TRAIN
    ds = D.build(spec, quiet=quiet)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    command = command or " ".join(["aptk", *sys.argv[1:]])
    # "general" among the classes trains the multi-class detector in that place (and only once)
    gen = ("general", list(GENERAL_CLASSES), cfg.plan("general", cfg.general_steps)["steps"])
    todo = [gen if c == "general" else (c, [c], cfg.plan(c, cfg.steps)["steps"]) for c in dict.fromkeys(classes)]
    if general and "general" not in classes:
        todo.append(gen)
    cache_dir = D.CACHE if train_spec is None else ds.path.parent
    for width in sorted({float(cfg.plan(name, steps).get("width", cfg.width)) for name, _, steps in todo}):
        pretrain(ds, replace(cfg, width=width), cache_dir, quiet=quiet, log=log)
    for x in {x.name: x for name, _, steps in todo for x in extra_sets(cfg.plan(name, steps))}.values():
        D.build(x, cache_dir, quiet=quiet)  # once here, not in each worker
    args = [(str(ds.path), str(cache_dir), str(out_dir), name, cls, steps, cfg, spec, command, quiet or jobs > 1)
            for name, cls, steps in todo]
    results = []
    if jobs <= 1:
        for a in args:
            results.append(_finetune_one(a))
            write_bank_yaml(out_dir)  # after each detector, so a long run can be used (and evaluated) as it goes
            log(_line(results[-1]))
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(jobs, mp_context=mp.get_context("spawn")) as pool:
            futs = [pool.submit(_finetune_one, a) for a in args]
            for f in as_completed(futs):
                results.append(f.result())
                write_bank_yaml(out_dir)
                log(_line(results[-1]))
    order = {a[3]: i for i, a in enumerate(args)}
    results.sort(key=lambda r: order[r.name])
    return results


def _line(res: TrainResult) -> str:
    return f"trained {res.name:14s} {res.steps} steps in {res.seconds:6.1f} s, final loss {res.final_loss:.3f}"


def extra_sets(plan: dict) -> list:
    """The rendered sets a detector trains on besides ``data.TRAIN``: the close views (``close``), the
    very close views of the smallest classes (``small``) and the domain-randomized views (``dr``)."""
    from . import data as D

    return [x for key, x in (("close", D.TRAIN_CLOSE), ("small", D.TRAIN_SMALL), ("dr", D.TRAIN_DR)) if plan.get(key)]


def _finetune_one(a) -> TrainResult:
    """One detector from the shared pretrained weights (a top-level function, so worker processes can run it)."""
    from . import data as D
    from .model import NetSpec, export_onnx

    data_path, cache_dir, out_dir, name, cls, steps, cfg, spec, command, quiet = a
    ds = D.RenderedSet(Path(data_path))
    plan = cfg.plan(name, steps)
    width = float(plan.get("width", cfg.width))
    scale = float(plan.get("input_scale", 1.0))
    if not SAMPLE_W / spec.width <= scale <= 1.0:
        raise PerceptionError(f"detector {name}: input_scale must be in [{SAMPLE_W / spec.width}, 1], got {scale}")
    base = pretrain(ds, replace(cfg, width=width), Path(cache_dir), quiet=True, log=lambda *x: None)
    init = slice_classes(base, CLASS_NAMES, cls)
    data = {"name": spec.name, "version": spec.version(), "spec": asdict(spec)}
    extra = extra_sets(plan)
    train_ds = D.ConcatSet([ds] + [D.build(x, Path(cache_dir), quiet=True) for x in extra]) if extra else ds
    if extra:
        data["extra"] = [{"name": x.name, "version": x.version(), "spec": asdict(x)} for x in extra]
    net, res = train_detector(train_ds, name, cls, cfg, width=width, steps=steps, init=init, lr=cfg.finetune_lr,
                              negatives=plan["negatives"], zoom=plan["zoom"], min_side=plan["min_side"],
                              min_pixels=plan["min_pixels"], positives=plan.get("positives", 0.5),
                              confusers=plan.get("confusers", ()), scale=scale, mine=plan.get("mine", 0.0),
                              quiet=quiet)
    out_dir = Path(out_dir)
    in_w, in_h = int(round(spec.width * scale)), int(round(spec.height * scale))
    export_onnx(net, out_dir / f"{name}.onnx", height=in_h, width=in_w)
    from ..integrity import sha256_file

    meta = {
        "format": "aptk-detector/1", "name": name, "classes": cls,
        "sha256": sha256_file(out_dir / f"{name}.onnx"),  # checked on every load (toolkit/integrity.py)
        "architecture": NetSpec(len(cls), width).to_json(),
        "input": {"width": in_w, "height": in_h, "layout": "NCHW RGB float32 in [0, 1]"},
        "training": {"seed": res.seed, "steps": steps, "sampling": plan, "init": "shared 20-class pretraining",
                     "pretrain_seed": detector_seed(cfg.seed, "pretrain"), "pretrain_steps": cfg.pretrain_steps,
                     "seconds": round(res.seconds, 1), "final_loss": round(res.final_loss, 4), "config": cfg.to_json(),
                     **({"mined_false_positives": res.mined} if res.mined else {}),
                     "data": data},
        "command": command,
    }
    write_json_atomic(out_dir / f"{name}.json", meta)
    res.losses = []
    return res


def write_bank_yaml(out_dir: Path) -> Path:
    """bank.yaml listing every detector in ``out_dir`` (per-class first, in catalogue order), keeping
    measured costs, thresholds and the runtime setting of an existing bank.yaml."""
    import yaml

    from ..atomic import write_text_atomic
    from .bank import FORMAT

    out_dir = Path(out_dir)
    path = out_dir / "bank.yaml"
    old = {}
    runtime = {"intra_op_threads": 1, "workers": 2}
    extra: list[dict] = []
    if path.is_file():
        d = yaml.safe_load(path.read_text()) or {}
        runtime = d.get("runtime", runtime)
        for e in d.get("detectors", []):
            old[e["name"]] = e
            if e.get("type", "tiny") != "tiny":
                extra.append(e)
    metas = [json.loads(p.read_text()) for p in sorted(out_dir.glob("*.json"))]
    metas = [m for m in metas if m.get("format") == "aptk-detector/1"]
    order = {c: i for i, c in enumerate(CLASS_NAMES)}
    metas.sort(key=lambda m: order.get(m["name"], 1000))
    entries = []
    for m in metas:
        prev = old.get(m["name"], {})
        e = {"name": m["name"], "type": "tiny", "model": f"{m['name']}.onnx", "classes": m["classes"],
             "cost_s": prev.get("cost_s", 0.0), "threshold": prev.get("threshold", 0.3)}
        nms = prev["nms_iou"] if "nms_iou" in prev else (NMS_IOU if m["name"] in NMS_DETECTORS else None)
        if nms is not None:
            e["nms_iou"] = nms
        entries.append(e)
    d = {"format": FORMAT, "runtime": runtime, "detectors": entries + extra}
    write_text_atomic(path, yaml.safe_dump(d, sort_keys=False, width=120))
    return path
