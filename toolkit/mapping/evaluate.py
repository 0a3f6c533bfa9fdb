"""Map quality against ground truth: objects (Hungarian matching), positions, relations, trajectory,
and the NLL of the true target location under the particle mixture, per frame.

``run_map_eval`` drives the pipeline core (``Pipeline`` with ``NullPolicy``: the same instructions,
detector selection, re-analysis and mapping as replay and the closed loop, without behaviors) over any
frame sequence and scores its ``SemanticMap`` (the CLI wires the dataset reader, the detector bank,
the lifter and the language grounder into it: ``mapping.run``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Iterable, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..messages import Frame, WorldHypothesis
from .semantic_map import SemanticMap

if TYPE_CHECKING:
    from ..pipeline.core import Pipeline

MATCH_GATE_M = 0.5  # a mapped object matches a true one of the same class within this distance
NLL_FLOOR_SIGMA = 0.10  # metres added to every object's spread in the target NLL
VISIBLE_PIXELS = 50  # a true object counts as observed once this many pixels of it were visible


def match_objects(pred: Sequence[tuple[str, np.ndarray]], truth: Sequence[tuple[str, np.ndarray]],
                  gate: float = MATCH_GATE_M) -> list[tuple[int, int, float]]:
    """Hungarian matching on 3D distance with a class match and a distance gate: [(i, j, distance)]."""
    if not pred or not truth:
        return []
    big = 1e6
    cost = np.full((len(pred), len(truth)), big)
    for i, (pc, pp) in enumerate(pred):
        for j, (tc, tp) in enumerate(truth):
            d = float(np.linalg.norm(np.asarray(pp) - np.asarray(tp)))
            if pc == tc and d <= gate:
                cost[i, j] = d
    rows, cols = linear_sum_assignment(cost)
    return [(int(i), int(j), float(cost[i, j])) for i, j in zip(rows, cols) if cost[i, j] < big]


def precision_recall(tp: int, n_pred: int, n_truth: int) -> tuple[float, float]:
    return (tp / n_pred if n_pred else 1.0), (tp / n_truth if n_truth else 1.0)


def target_nll(hyps: Sequence[WorldHypothesis], target_class: str, true_xy, bounds) -> float:
    """-log p(true target xy) under the weighted mixture of each particle's objects of that class.

    Each particle spreads its mass evenly over its objects of the class (Gaussian with the object's
    spread plus a 10 cm floor); a particle with none is uniform over the bounds.
    """
    area = (bounds[2] - bounds[0]) * (bounds[3] - bounds[1])
    x = np.asarray(true_xy, dtype=float)[:2]
    p = 0.0
    for h in hyps:
        objs = [o for o in h.objects if o.class_name == target_class]
        if not objs:
            p += h.weight / area
            continue
        s = 0.0
        for o in objs:
            var = NLL_FLOOR_SIGMA**2 + (0.75**2 if o.is_predicted else 0.0)
            d2 = float(np.sum((x - np.asarray(o.position[:2])) ** 2))
            s += math.exp(-0.5 * d2 / var) / (2 * math.pi * var)
        p += h.weight * s / len(objs)
    return -math.log(max(p, 1e-300))


@dataclass
class EvalState:
    world: Any  # WorldSpec
    target_id: str | None
    nll: list[float | None] = field(default_factory=list)
    traj_err: list[float] = field(default_factory=list)
    believed_err: list[float] = field(default_factory=list)
    visible: dict[str, int] = field(default_factory=dict)
    update_s: list[float] = field(default_factory=list)
    detect_s: list[float] = field(default_factory=list)
    reanalysis_s: float = 0.0
    targets: list[tuple[int, str | None]] = field(default_factory=list)  # (first frame, target id) per instruction
    skipped: int = 0  # frames before the first instruction (the pipeline acts on instructions)


def _true_xy(gt) -> np.ndarray | None:
    if not gt or "robot_pose" not in gt:
        return None
    return np.asarray(gt["robot_pose"][:2], dtype=float)


def run_map_eval(
    frames: Iterable[Frame],
    pipeline: "Pipeline",
    smap: SemanticMap,
    world,
    schedule: Sequence[tuple[int, str, str | None]],
    *,
    progress: Callable[..., None] | None = None,
) -> EvalState:
    """Step ``pipeline`` (whose map is ``smap``) over ``frames``; ``schedule`` lists instructions as
    (stamp_ns, text, target id), each given to ``Pipeline.instruct`` at the first frame at or after its
    stamp (annotations, detector selection and AP's re-analysis of stored keyframes happen there, as in
    replay). Frames before the first instruction are counted in ``skipped``, not mapped."""
    st = EvalState(world, None)
    pending = sorted(schedule, key=lambda s: s[0])
    for frame in frames:
        while pending and pending[0][0] <= frame.stamp_ns:
            stamp, text, target = pending.pop(0)
            st.reanalysis_s += pipeline.instruct(text, max(int(stamp), 0)).reanalysis_s
            st.target_id = target if target is not None else st.target_id
            if target is not None:
                st.targets.append((smap.frames, target))
        if progress:
            progress(1)
        if pipeline.grounding is None:
            st.skipped += 1
            continue
        res = pipeline.step(frame)
        t = res.timings_s
        st.update_s.append(t.get("predict", 0.0) + t.get("map", 0.0))
        st.detect_s.append(t.get("detect", 0.0) + t.get("lift", 0.0))
        gt = frame.ground_truth
        for v in (gt or {}).get("visible", []):
            st.visible[v["id"]] = max(st.visible.get(v["id"], 0), int(v.get("pixels", 0)))
        txy = _true_xy(gt)
        if txy is not None and res.robot_pose is not None:
            est = np.asarray(res.robot_pose.translation[:2])  # the top world's pose estimate
            st.traj_err.append(float(np.linalg.norm(est - txy)))
            st.believed_err.append(float(np.linalg.norm(np.asarray(frame.base_pose.translation[:2]) - txy)))
        if st.target_id is not None and world is not None:
            obj = world.object(st.target_id)
            st.nll.append(target_nll(res.hypotheses, obj.class_name, obj.position, smap.config.bounds))
        else:
            st.nll.append(None)  # no target yet: keeps the list aligned with the mapped frames
    return st


def summarize(smap: SemanticMap, st: EvalState, mapped_classes: set[str]) -> dict:
    """The metrics of the highest-weight particle against the world's ground truth."""
    world = st.world
    best = smap.best()
    seen = [o for o in best.objects if not o.is_predicted]
    truth = [o for o in world.objects if o.class_name in mapped_classes]
    observed = [o for o in truth if st.visible.get(o.id, 0) >= VISIBLE_PIXELS]
    matches = match_objects([(o.class_name, np.asarray(o.position)) for o in seen],
                            [(o.class_name, np.asarray(o.position)) for o in truth])
    prec, rec = precision_recall(len(matches), len(seen), len(truth))
    obs_ids = {o.id for o in observed}
    rec_obs = (sum(1 for _, j, _ in matches if truth[j].id in obs_ids) / len(observed)) if observed else 1.0
    rmse = math.sqrt(sum(d * d for _, _, d in matches) / len(matches)) if matches else None
    to_truth = {seen[i].id: truth[j].id for i, j, _ in matches}
    truth_ids = {o.id for o in truth}
    true_rels = {(s, r, t) for s, r, t in world.relations() if s in truth_ids and t in truth_ids}
    pred_rels = {(to_truth.get(r.subject), r.relation, to_truth.get(r.reference)) for r in best.relations
                 if not r.subject.startswith("hyp") and not r.reference.startswith("hyp")}
    n_pred_rels = sum(1 for r in best.relations
                      if not r.subject.startswith("hyp") and not r.reference.startswith("hyp"))
    tp_rels = len({r for r in pred_rels if r in true_rels})
    rp, rr = precision_recall(tp_rels, n_pred_rels, len(true_rels))

    def rms(v):
        return math.sqrt(float(np.mean(np.square(v)))) if v else None

    return {
        "frames": smap.frames,
        "skipped_frames": st.skipped,
        "particles": len(smap.particles),
        "mapped_classes": sorted(mapped_classes),
        "objects": {
            "predicted": len(seen), "truth": len(truth), "observed_truth": len(observed), "matched": len(matches),
            "precision": prec, "recall": rec, "recall_observed": rec_obs,
            "hypothesized": sum(1 for o in best.objects if o.is_predicted),
        },
        "position_rmse_m": rmse,
        "relations": {"predicted": n_pred_rels, "truth": len(true_rels), "correct": tp_rels,
                      "precision": rp, "recall": rr},
        "trajectory": {"rmse_m": rms(st.traj_err), "believed_rmse_m": rms(st.believed_err), "frames": len(st.traj_err)},
        "target": {"id": st.target_id, "segments": [{"from_frame": i, "id": t} for i, t in st.targets],
                   "nll_per_frame": [None if v is None else round(v, 4) for v in st.nll],
                   "nll_first": next((v for v in st.nll if v is not None), None),
                   "nll_final": st.nll[-1] if st.nll else None},
        "timing": {
            "map_update_mean_s": float(np.mean(st.update_s)) if st.update_s else 0.0,
            "map_update_max_s": float(np.max(st.update_s)) if st.update_s else 0.0,
            "detect_mean_s": float(np.mean(st.detect_s)) if st.detect_s else 0.0,
            "reanalysis_s": st.reanalysis_s,
        },
        "resamples": smap.resamples,
        "effective_sample_size": smap.effective_sample_size(),
        "keyframes": len(smap.keyframes),
    }
