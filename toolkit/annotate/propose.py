"""The models' proposal for an instruction: the parse tree and, per phrase, the three layers' groundings
with their probabilities, from the same ``Grounder`` the pipeline loads (parser + three DCG models).

The proposal is a pre-filled corpus entry (``groundings``) plus, per phrase and layer, the candidate
symbols worth showing as chips (chosen ones and likely alternatives), and an uncertainty score the queue
orders by (lowest first: the examples the models are least sure of teach them most).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from pathlib import Path

from ..classes import BEHAVIOR_TYPES
from ..errors import AptkError, CorpusError
from ..messages import WorldHypothesis
from ..nlu.corpus import WORLDS_DIR, Context, context_world
from ..nlu.grounder import Grounder
from ..nlu.spaces import WorldContext
from ..nlu.symbols import format_symbol

CHIP_MIN_P = 0.05  # alternatives below this probability are not offered as chips
CHIPS_PER_LAYER = 14


def corpus_worlds() -> list[str]:
    return sorted(p.stem for p in WORLDS_DIR.glob("*.yaml"))


def world_of(context: dict) -> WorldHypothesis:
    try:
        return context_world(Context.from_json(context))
    except (KeyError, TypeError, ValueError) as e:
        raise CorpusError(f"context {context!r} is not a valid context: {e}") from None


def world_map(context: dict) -> dict:
    """What the page draws: every object (id, class, position, size, yaw, hypothesized) and relation."""
    w = world_of(context)
    objs = [{
        "id": o.id, "class": o.class_name, "x": round(o.position[0], 3), "y": round(o.position[1], 3),
        "sx": round(o.size[0], 3), "sy": round(o.size[1], 3), "yaw": round(o.yaw, 4), "predicted": o.is_predicted,
    } for o in w.objects]
    rels = [{"subject": r.subject, "relation": r.relation, "reference": r.reference} for r in w.relations]
    rx, ry = w.robot_pose.translation[:2]
    xs = [o["x"] for o in objs] + [rx]
    ys = [o["y"] for o in objs] + [ry]
    pad = 0.8
    return {
        "objects": objs, "relations": rels, "robot": {"x": rx, "y": ry},
        "bounds": [min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad],
    }


@dataclass
class Models:
    """The grounder in use, swapped whole when a retraining finishes (readers hold their own reference)."""

    model_dir: Path | None
    _grounder: Grounder | None = None
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def get(self) -> Grounder:
        with self._lock:
            if self._grounder is None:
                self._grounder = Grounder.load(self.model_dir)
            return self._grounder

    def reload(self) -> Grounder:
        g = Grounder.load(self.model_dir)  # a failed load keeps the models in use
        with self._lock:
            self._grounder = g
        return g

    @property
    def version(self) -> str:
        return str(self.get().meta.get("perception", {}).get("corpus_version", "?"))


def _chips(res, chosen: frozenset) -> list[dict]:
    r = res[0]
    pairs = [(c, float(p)) for c, p in zip(r.candidates, r.probs)]
    keep = [(c, p) for c, p in pairs if c in chosen or p >= CHIP_MIN_P]
    keep.sort(key=lambda cp: (-(cp[0] in chosen), -cp[1]))
    return [{"symbol": format_symbol(c), "p": round(p, 4)} for c, p in keep[:CHIPS_PER_LAYER]]


def propose(grounder: Grounder, text: str | None, context: dict | None, tree: str | None = None) -> dict:
    """Ground ``text`` (or a bracketed ``tree``) in ``context``: a pre-filled entry and its chips."""
    g = grounder.ground(text, tree)
    t = g.tree
    assert t is not None
    phrases = [{"path": p, "label": ph.label, "text": ph.text(), "depth": p.count(".")} for p, ph in t.walk()]
    per = grounder.perception.infer(t, None)
    ann = grounder.annotation.infer(t, None)
    groundings: dict[str, dict[str, list[str]]] = {}
    chips: dict[str, dict[str, list[dict]]] = {}
    for p, _ph in t.walk():
        groundings[p] = {
            "perception": sorted(format_symbol(s) for s in per[p][0].grounding),
            "annotation": sorted(format_symbol(s) for s in ann[p][0].grounding),
        }
        chips[p] = {"perception": _chips(per[p], per[p][0].grounding), "annotation": _chips(ann[p], ann[p][0].grounding)}
    out: dict = {
        "text": g.text, "tree": g.parse, "warnings": list(g.warnings), "phrases": phrases,
        "groundings": groundings, "chips": chips, "context": context or {},
        "probabilities": {"perception": round(g.detector_probability, 4), "annotation": round(g.annotation_probability, 4)},
        "behavior": None, "alternatives": [],
    }
    scores = [g.detector_probability, g.annotation_probability]
    if context:
        world = world_of(context)
        wc = WorldContext(world)
        beh = grounder.behavior.infer(t, wc, uvec=g._uvec)
        dist = grounder.behaviors(g, world)
        best = (dist[0].type, dist[0].target) if dist else None
        for p, ph in t.walk():
            chosen = beh[p][0].grounding
            if ph.label in ("S", "VP") and best is not None:
                chosen = frozenset([best])
            else:
                chosen = frozenset(s for s in chosen if s[0] not in BEHAVIOR_TYPES)
            groundings[p]["behavior"] = sorted(format_symbol(s) for s in chosen)
            chips[p]["behavior"] = _chips(beh[p], chosen)
        if dist:
            out["behavior"] = {"type": dist[0].type, "target": dist[0].target, "p": round(dist[0].probability, 4)}
            out["alternatives"] = [{"type": b.type, "target": b.target, "p": round(b.probability, 4)} for b in dist[1:6]]
            margin = dist[0].probability - (dist[1].probability if len(dist) > 1 else 0.0)
            scores.append(margin)
        else:
            scores.append(0.0)
        out["map"] = world_map(context)
    out["uncertainty"] = round(min(scores), 4)
    return out


def score(grounder: Grounder, text: str, context: dict | None) -> float:
    """The queue's ordering key for one instruction (lowest first); unparseable text scores 0."""
    try:
        return float(propose(grounder, text, context)["uncertainty"])
    except AptkError:
        return 0.0
