"""The tiny single-shot detector network (torch), its training targets, loss and ONNX export.

A CenterNet / FCOS-style fully convolutional net in the spirit of tiny YOLO: five stride-2 stages
take a 320x240 RGB image to stride 16 for context, one upsampling step brings it back to stride 8,
and a 1x1 head predicts per cell a centre heat map (one channel per class) and the box as distances
(left, top, right, bottom) from the cell centre. ``width`` scales the channel counts, so the same
code makes the per-class detectors (one heat channel) and the wider multi-class "general" detector.

The exported ONNX graph takes ``image`` (1, 3, H, W) float32 RGB in [0, 1] and returns
``heat`` (1, C, H/8, W/8) sigmoid scores, ``peak`` (the 3x3 max-pooled heat, so peaks are
``heat == peak``) and ``ltrb`` (1, 4, H/8, W/8) in pixels; decoding is a few numpy lines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from .boxes import nms

STRIDE = 8


@dataclass(frozen=True)
class NetSpec:
    """The architecture of one detector: classes it predicts and its channel width multiplier."""

    num_classes: int = 1
    width: float = 1.0

    def channels(self) -> tuple[int, ...]:
        base = (12, 24, 32, 40, 48, 40)
        return tuple(max(4, int(round(c * self.width / 4)) * 4) for c in base)

    def to_json(self) -> dict:
        return {"num_classes": self.num_classes, "width": self.width, "stride": STRIDE}


def _block(cin: int, cout: int, stride: int = 1, dilation: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, stride, padding=dilation, dilation=dilation, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


class TinyDet(nn.Module):
    def __init__(self, spec: NetSpec) -> None:
        super().__init__()
        c1, c2, c3, c4, c5, c6 = spec.channels()
        self.spec = spec
        self.s2 = _block(3, c1, 2)  # 1/2
        self.s4 = _block(c1, c2, 2)  # 1/4
        self.s8 = nn.Sequential(_block(c2, c3, 2), _block(c3, c3))  # 1/8
        self.s16 = nn.Sequential(_block(c3, c4, 2), _block(c4, c4, dilation=2))  # 1/16, wide context
        self.s32 = _block(c4, c6, 2)  # 1/32: context for objects that fill much of the image
        self.fuse = nn.Sequential(nn.Conv2d(c3 + c4 + c6, c5, 1, bias=False), nn.BatchNorm2d(c5), nn.ReLU(inplace=True))
        self.head = nn.Sequential(_block(c5, c5), nn.Conv2d(c5, spec.num_classes + 4, 1))
        # Heat-map prior of 1 %, so the focal loss starts balanced (as in RetinaNet / CenterNet).
        nn.init.constant_(self.head[-1].bias[: spec.num_classes], -math.log(99.0))
        nn.init.constant_(self.head[-1].bias[spec.num_classes :], math.log(2.0))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Returns raw heat logits (N, C, h, w) and log box distances in stride units (N, 4, h, w)."""
        f8 = self.s8(self.s4(self.s2(x)))
        f16 = self.s16(f8)
        f32 = self.s32(f16)
        up16 = F.interpolate(f16, size=f8.shape[-2:], mode="nearest")
        up32 = F.interpolate(f32, size=f8.shape[-2:], mode="nearest")
        out = self.head(self.fuse(torch.cat([f8, up16, up32], 1)))
        c = self.spec.num_classes
        return out[:, :c], out[:, c:]


class ExportWrapper(nn.Module):
    """The inference graph: uint8-range-free float input, sigmoid heat, pooled peaks, pixel boxes."""

    def __init__(self, net: TinyDet) -> None:
        super().__init__()
        self.net = net

    def forward(self, image: torch.Tensor):
        logits, ltrb = self.net(image)
        heat = torch.sigmoid(logits)
        peak = F.max_pool2d(heat, 3, 1, 1)
        return heat, peak, torch.exp(ltrb.clamp(max=6.0)) * STRIDE


def export_onnx(net: TinyDet, path, height: int = 240, width: int = 320, *, fp16_weights: bool = True) -> None:
    """Export to ONNX (opset 17, fixed input size). BatchNorm is folded into the convolutions first;
    with ``fp16_weights`` the weights are stored as float16 behind Cast nodes (half the file size,
    onnxruntime folds the casts at load, so inference still runs in float32)."""
    import copy
    import io

    import onnx

    net = fold_batchnorm(copy.deepcopy(net).eval())
    dummy = torch.zeros(1, 3, height, width)
    buf = io.BytesIO()
    torch.onnx.export(
        ExportWrapper(net), (dummy,), buf, input_names=["image"], output_names=["heat", "peak", "ltrb"],
        opset_version=17, do_constant_folding=True, dynamo=False,
    )
    model = onnx.load_from_string(buf.getvalue())
    if fp16_weights:
        model = _weights_to_fp16(model)
    onnx.checker.check_model(model)
    from ..atomic import write_bytes_atomic

    write_bytes_atomic(path, model.SerializeToString())


def fold_batchnorm(net: nn.Module) -> nn.Module:
    """Fold every Conv2d + BatchNorm2d pair (eval statistics) into one biased Conv2d."""
    for name, mod in list(net.named_children()):
        if isinstance(mod, nn.Sequential):
            layers = list(mod.children())
            out: list[nn.Module] = []
            i = 0
            while i < len(layers):
                a = layers[i]
                b = layers[i + 1] if i + 1 < len(layers) else None
                if isinstance(a, nn.Conv2d) and isinstance(b, nn.BatchNorm2d):
                    conv = nn.Conv2d(a.in_channels, a.out_channels, a.kernel_size, a.stride, a.padding, a.dilation,
                                     a.groups, bias=True)
                    scale = b.weight / torch.sqrt(b.running_var + b.eps)
                    conv.weight.data = a.weight.data * scale[:, None, None, None]
                    bias = a.bias.data if a.bias is not None else torch.zeros_like(b.running_mean)
                    conv.bias.data = (bias - b.running_mean) * scale + b.bias.data
                    out.append(conv)
                    i += 2
                else:
                    out.append(fold_batchnorm(a))
                    i += 1
            setattr(net, name, nn.Sequential(*out))
        else:
            fold_batchnorm(mod)
    return net


def _weights_to_fp16(model):
    import onnx
    from onnx import helper, numpy_helper

    g = model.graph
    casts = []
    keep = []
    for init in g.initializer:
        arr = numpy_helper.to_array(init)
        if arr.dtype == np.float32 and arr.size >= 16:
            half = numpy_helper.from_array(arr.astype(np.float16), init.name + "__fp16")
            keep.append(half)
            casts.append(helper.make_node("Cast", [half.name], [init.name], to=onnx.TensorProto.FLOAT))
        else:
            keep.append(init)
    del g.initializer[:]
    g.initializer.extend(keep)
    nodes = casts + list(g.node)
    del g.node[:]
    g.node.extend(nodes)
    return model


# ---------------------------------------------------------------- training targets and loss


def encode_targets(boxes: np.ndarray, labels: np.ndarray, num_classes: int, h: int, w: int):
    """Targets at stride 8 for one image.

    ``boxes`` (K, 4) x0 y0 x1 y1 pixels, ``labels`` (K,) class index in [0, num_classes) (-1 means
    "ignore this object": its centre region gets neither positive nor negative heat loss).
    Returns heat (C, gh, gw) Gaussian peaks, ignore mask (C, gh, gw), ltrb (4, gh, gw) pixel
    distances and reg weight (gh, gw) on the cells near each centre (inside the box).
    """
    gh, gw = h // STRIDE, w // STRIDE
    heat = np.zeros((num_classes, gh, gw), np.float32)
    ignore = np.zeros((num_classes, gh, gw), np.float32)
    ltrb = np.zeros((4, gh, gw), np.float32)
    regw = np.zeros((gh, gw), np.float32)
    area_at = np.full((gh, gw), np.inf, np.float32)
    ys, xs = np.mgrid[0:gh, 0:gw].astype(np.float32)
    cxs, cys = (xs + 0.5) * STRIDE, (ys + 0.5) * STRIDE
    for (x0, y0, x1, y1), lab in zip(boxes, labels):
        bw, bh = max(x1 - x0, 1.0), max(y1 - y0, 1.0)
        cx, cy = (x0 + x1) / 2 / STRIDE, (y0 + y1) / 2 / STRIDE
        # CenterNet's radius rule, simplified: sigma ~ box size / 6 in cells, at least half a cell.
        sx, sy = max(bw / STRIDE / 6, 0.5), max(bh / STRIDE / 6, 0.5)
        g = np.exp(-(((xs + 0.5 - cx) ** 2) / (2 * sx * sx) + ((ys + 0.5 - cy) ** 2) / (2 * sy * sy)))
        ix, iy = min(max(int(cx), 0), gw - 1), min(max(int(cy), 0), gh - 1)
        g[iy, ix] = 1.0  # the centre cell is the one positive
        if lab < 0:
            for c in range(num_classes):
                ignore[c] = np.maximum(ignore[c], (g > 0.1).astype(np.float32))
            continue
        heat[lab] = np.maximum(heat[lab], g)
        # Regression on cells close to the centre and inside the box; a smaller box wins a cell.
        inside = (cxs > x0) & (cxs < x1) & (cys > y0) & (cys < y1)
        near = (g > 0.5) | ((ys == iy) & (xs == ix))
        cells = (inside | ((ys == iy) & (xs == ix))) & near & (bw * bh < area_at)
        area_at[cells] = bw * bh
        ltrb[0][cells] = cxs[cells] - x0
        ltrb[1][cells] = cys[cells] - y0
        ltrb[2][cells] = x1 - cxs[cells]
        ltrb[3][cells] = y1 - cys[cells]
        regw[cells] = g[cells]
    np.maximum(ltrb, 0.5, out=ltrb)
    ignore[heat > 0] = 0.0
    return heat, ignore, ltrb, regw


def focal_loss(logits: torch.Tensor, heat: torch.Tensor, ignore: torch.Tensor) -> torch.Tensor:
    """CenterNet's penalty-reduced focal loss, normalized by the number of peaks."""
    p = torch.sigmoid(logits).clamp(1e-4, 1 - 1e-4)
    pos = heat.eq(1.0).float()
    neg = (1.0 - pos) * (1.0 - ignore)
    pos_loss = torch.log(p) * (1 - p) ** 2 * pos
    neg_loss = torch.log(1 - p) * p**2 * (1 - heat) ** 4 * neg
    n = pos.sum().clamp(min=1.0)
    return -(pos_loss.sum() + neg_loss.sum()) / n


def giou_loss(pred_log: torch.Tensor, target: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """GIoU loss between predicted and target (l, t, r, b) distances, weighted per cell."""
    pred = torch.exp(pred_log.clamp(max=6.0)) * STRIDE
    pl, pt, pr, pb = pred.unbind(1)
    tl, tt, tr, tb = target.unbind(1)
    inter = (torch.minimum(pl, tl) + torch.minimum(pr, tr)) * (torch.minimum(pt, tt) + torch.minimum(pb, tb))
    area_p = (pl + pr) * (pt + pb)
    area_t = (tl + tr) * (tt + tb)
    union = area_p + area_t - inter
    iou = inter / union.clamp(min=1e-6)
    enclose = (torch.maximum(pl, tl) + torch.maximum(pr, tr)) * (torch.maximum(pt, tt) + torch.maximum(pb, tb))
    giou = iou - (enclose - union) / enclose.clamp(min=1e-6)
    w = weight
    return ((1 - giou) * w).sum() / w.sum().clamp(min=1.0)


# ---------------------------------------------------------------- decoding


def decode(heat: np.ndarray, peak: np.ndarray, ltrb: np.ndarray, threshold: float, max_dets: int = 50,
           image_size: tuple[int, int] | None = None, nms_iou: float | None = None):
    """Peaks of one image's outputs -> list of (class index, score, (x0, y0, x1, y1)), best first.

    The 3x3 peak test keeps one cell per small object; a large object (a table across the image)
    can have several separated peaks, so with ``nms_iou`` a box overlapping a higher-scoring one of
    its class that much is dropped too (the bank sets it per detector: ``nms_iou`` in bank.yaml).
    """
    c_idx, ys, xs = np.nonzero((heat >= peak) & (heat >= threshold))
    if len(c_idx) == 0:
        return []
    scores = heat[c_idx, ys, xs]
    cx, cy = (xs + 0.5) * STRIDE, (ys + 0.5) * STRIDE
    l, t, r, b = ltrb[:, ys, xs]
    boxes = np.stack([cx - l, cy - t, cx + r, cy + b], 1).astype(np.float64)
    if image_size is not None:
        w, h = image_size
        boxes[:, 0] = np.maximum(boxes[:, 0], 0.0)
        boxes[:, 1] = np.maximum(boxes[:, 1], 0.0)
        boxes[:, 2] = np.minimum(boxes[:, 2], float(w))
        boxes[:, 3] = np.minimum(boxes[:, 3], float(h))
    if nms_iou is None:
        order = np.argsort(-scores)[:max_dets]
    else:
        kept = []
        for c in np.unique(c_idx):
            rows = np.flatnonzero(c_idx == c)
            kept.extend(rows[nms(boxes[rows], scores[rows], nms_iou)])
        kept = np.array(kept, dtype=np.int64)
        order = kept[np.argsort(-scores[kept], kind="stable")][:max_dets]
    return [(int(c_idx[k]), float(scores[k]), tuple(float(v) for v in boxes[k])) for k in order]
