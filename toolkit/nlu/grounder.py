"""The language front end the pipeline calls: text or tree in, detectors, annotations and a behavior
distribution per world hypothesis out (the ``Grounder`` Protocol of ``toolkit/pipeline/stages.py``:
``.ground``, ``.behaviors``)."""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..classes import BEHAVIOR_TYPES, CLASS_NAMES, RELATIONS
from ..messages import Annotation, Behavior, WorldHypothesis
from .build import label
from .chunk import chunk
from .dcg import LogLinearModel, set_log_prob
from ..errors import ModelError
from .models import DEFAULT_DIR, load_model
from .parser import Parser, read_tree_or_text
from .spaces import WorldContext
from .tree import Phrase

MIN_BEHAVIOR_PROB = 1e-4  # behaviors below this (after normalizing) are left out of the distribution
MEMO_WORLDS = 32  # world signatures whose behaviors are kept per grounding (16 already hit as often as 256) ...
MEMO_GROUNDINGS = 4  # ... for the groundings used last


@dataclass(frozen=True)
class Grounding:
    text: str
    parse: str
    detectors: tuple[str, ...]
    detector_probability: float
    annotations: tuple[Annotation, ...]
    warnings: tuple[str, ...] = ()
    confidence: float = 1.0  # fraction of the words the models know; scales reported probabilities
    annotation_probability: float = 1.0
    tree: Phrase | None = field(default=None, repr=False, compare=False)
    _uvec: dict = field(default_factory=dict, repr=False, compare=False)  # behavior model phi.W per phrase


class Grounder:
    def __init__(self, perception: LogLinearModel, annotation: LogLinearModel, behavior: LogLinearModel,
                 parser: Parser | None, meta: dict | None = None) -> None:
        self.perception = perception
        self.annotation = annotation
        self.behavior = behavior
        self.parser = parser
        self.meta = meta or {}
        # per grounding (equal groundings infer alike), behaviors per world signature, newest last: a
        # robot's worlds change little from one cycle to the next, so most cycles find theirs here
        self._memo: OrderedDict[Grounding, OrderedDict[tuple, tuple[Behavior, ...]]] = OrderedDict()
        self._memo_lock = threading.Lock()

    @classmethod
    def load(cls, model_dir: str | Path | None = None) -> "Grounder":
        d = Path(model_dir) if model_dir else DEFAULT_DIR
        models = {}
        meta = {}
        for name in ("perception", "annotation", "behavior"):
            models[name], meta[name] = load_model(name, d)
        runs = {(m.get("corpus_version"), m.get("trained_at")) for m in meta.values()}
        if len(runs) > 1:  # a folder left half-replaced by an older, interrupted training
            raise ModelError(f"{d}: the models come from different trainings ({sorted(map(str, runs))}); "
                             f"retrain them together with 'aptk nlu train --out {d}'")
        parser = Parser.load(d / "parser.json") if (d / "parser.json").is_file() else None
        return cls(models["perception"], models["annotation"], models["behavior"], parser, meta)

    def ground(self, text: str | None = None, tree: str | None = None) -> Grounding:
        pr = read_tree_or_text(text, tree, self.parser)
        t = pr.tree
        warnings = list(pr.warnings)
        words = t.leaves()
        vocab = self.perception.pindex
        unknown = sorted({w.text for w in words if f"w={w.text}" not in vocab} - set(pr.unknown))
        if unknown:
            warnings.append(f"word(s) the models never saw: {', '.join(repr(u) for u in unknown)}")
        known = sum(f"w={w.text}" in vocab for w in words) / max(1, len(words))
        conf = known if not pr.fallback else 0.5 * known

        detectors, det_p, anns, ann_p = self._root(t)
        named = label(chunk([w.text for w in words]), None, None, "backoff")["0"]
        if not detectors and named["perception"]:
            # the words name classes but this reading grounds to none: back off to the chunked reading,
            # then, if the models still find nothing, to what the chunks' words say by the corpus rules
            ct = chunk([w.text for w in words], t.label)
            if ct != t:
                t = ct
                detectors, det_p, anns, ann_p = self._root(t)
                warnings.append("the full parse grounds to no object class: read by chunks")
                conf *= 0.5
            if not detectors:
                detectors = tuple(c for c in CLASS_NAMES if (c,) in named["perception"])
                anns = _annotations(named["annotation"])
                det_p = ann_p = 1.0
                warnings.append("the models ground no object class: detectors and relations are the ones the words name")
                conf *= 0.5
        det_p *= conf
        ann_p *= conf
        if not detectors:
            warnings.append("no object class recognized in the instruction: no detectors selected")
        uvec = {path: self.behavior.phrase_vector(p) for path, p in t.walk()}
        return Grounding(
            pr.tree.text() if text is None else " ".join(text.split()), t.bracketed(), detectors, det_p,
            tuple(anns), tuple(warnings), conf, ann_p, t, uvec,
        )

    def _root(self, t: Phrase) -> tuple[tuple[str, ...], float, list[Annotation], float]:
        """Detectors, their probability, annotations and theirs at the root of one reading."""
        per = self.perception.infer(t, None)["0"][0]
        detectors = tuple(c for c in CLASS_NAMES if (c,) in per.grounding)
        det_p = float(np.exp(set_log_prob(per.probs, np.array([c in per.grounding for c in per.candidates]))))
        ann = self.annotation.infer(t, None)["0"][0]
        ann_p = float(np.exp(set_log_prob(ann.probs, np.array([c in ann.grounding for c in ann.candidates]))))
        return detectors, det_p, _annotations(ann.grounding), ann_p

    def behaviors(self, grounding: Grounding, world: WorldHypothesis) -> list[Behavior]:
        """A distribution over behaviors in one world, best first (goal left to the planner)."""
        if grounding.tree is None or not world.objects:
            return []
        wc = WorldContext(world)
        key = wc.signature()
        with self._memo_lock:
            memo = self._memo.get(grounding)
            if memo is None:
                memo = self._memo[grounding] = OrderedDict()
                if len(self._memo) > MEMO_GROUNDINGS:
                    self._memo.popitem(last=False)
            self._memo.move_to_end(grounding)
            got = memo.get(key)
            if got is not None:
                memo.move_to_end(key)
                return list(got)
        out = self._infer_behaviors(grounding, wc)
        with self._memo_lock:
            memo[key] = tuple(out)
            if len(memo) > MEMO_WORLDS:
                memo.popitem(last=False)
        return out

    def infer_behaviors(self, grounding: Grounding, world: WorldHypothesis) -> list[Behavior]:
        """``behaviors`` inferred afresh, neither read from nor written to the memory (what it costs)."""
        if grounding.tree is None or not world.objects:
            return []
        return self._infer_behaviors(grounding, WorldContext(world))

    def remembered_worlds(self, grounding: Grounding) -> int:
        """How many world signatures ``behaviors`` answers for ``grounding`` from memory."""
        with self._memo_lock:
            return len(self._memo.get(grounding, ()))

    def _infer_behaviors(self, grounding: Grounding, wc: WorldContext) -> list[Behavior]:
        world = wc.world
        res = self.behavior.infer(grounding.tree, wc, uvec=grounding._uvec)
        n = wc.n
        nb = len(BEHAVIOR_TYPES) * n
        probs = res["0"][0].probs[-nb:]
        scale = grounding.confidence
        if probs.max(initial=0.0) < 0.5:
            # nothing in this world fits every word: drop the modifiers that ground to nothing
            # ("the ball near the gizmo" -> "the ball") and answer that, with half the confidence
            relaxed = _relax(grounding.tree, "0", res)
            if relaxed != grounding.tree:
                probs2 = self.behavior.infer(relaxed, wc)["0"][0].probs[-nb:]
                if probs2.max(initial=0.0) > probs.max(initial=0.0):
                    probs, scale = probs2, 0.5 * scale
        total = float(probs.sum())
        if total <= 0:
            return []
        dist = probs / total
        order = np.argsort(-dist, kind="stable")
        out = []
        objs = world.objects
        for k in order:
            p = float(dist[k])
            if p < MIN_BEHAVIOR_PROB and out:
                break
            b, i = divmod(int(k), n)
            o = objs[i]
            out.append(Behavior(BEHAVIOR_TYPES[b], o.id, o.class_name, p * scale, None, o.is_predicted))
        return out


def _annotations(symbols) -> list[Annotation]:
    out = []
    for s in sorted(symbols):
        if s[0] == "exists":
            out.append(Annotation("exists", s[1]))
        elif s[0] in RELATIONS:
            out.append(Annotation("relation", s[1], s[0], s[2]))
    return out


def _relax(p: Phrase, path: str, res: dict) -> Phrase:
    """The tree without NP -> NP PP modifiers whose PP grounded to no object in this world."""
    kids = list(p.children)
    if p.label == "NP":
        for i, c in enumerate(kids):
            if isinstance(c, Phrase) and c.label == "PP":
                g = res.get(f"{path}.{i}")
                if g and not any(s[0] in ("object", "region") for s in g[0].grounding):
                    first = next((j for j, k in enumerate(kids) if isinstance(k, Phrase) and k.label == "NP"), None)
                    if first is not None:
                        return _relax(kids[first], f"{path}.{first}", res)
    out = [(_relax(c, f"{path}.{i}", res) if isinstance(c, Phrase) else c) for i, c in enumerate(kids)]
    return Phrase(p.label, tuple(out))
