"""The free-form held-out set (``corpus/heldout/``): instructions written for evaluation only, with the
detectors, relations and behavior type they mean. The corpus readers refuse it (``refuse_heldout``), so
no training run can read it by mistake; only ``read_heldout`` (the benchmark) does."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..classes import CLASS_NAMES, RELATIONS
from ..errors import CorpusError
from ..messages import WorldHypothesis, WorldObject, WorldRelation
from ..transforms import Transform
from .corpus import CORPUS_DIR
from .symbols import parse_symbol

HELDOUT_DIR = CORPUS_DIR / "heldout"
MARKER = "aptk-heldout/1"
TYPES = {"r": "retrieve", "p": "pickup", "n": "navigate"}


@dataclass(frozen=True)
class HeldOut:
    text: str
    behavior: str
    detectors: frozenset[str]
    relations: frozenset[tuple[str, str, str]]  # (relation, subject, reference)
    where: str


def is_heldout(path: str | Path) -> bool:
    p = Path(path).resolve()
    if p == HELDOUT_DIR.resolve() or HELDOUT_DIR.resolve() in p.parents:
        return True
    files = [p] if p.is_file() else (sorted(p.iterdir()) if p.is_dir() else [])
    for f in files:
        if f.is_file() and f.stat().st_size < 1 << 20:
            try:
                head = f.read_text(encoding="utf-8", errors="replace")[:200]
            except OSError:
                continue
            if MARKER in head:
                return True
    return False


def refuse_heldout(path: str | Path, what: str) -> None:
    """Training and corpus building never read the held-out set."""
    if is_heldout(path):
        raise CorpusError(
            f"{path}: this is the free-form held-out set ({MARKER}), kept out of training; {what} refuses it "
            f"(evaluate on it with 'python -m bench.nlu_freeform')"
        )


def read_heldout(path: str | Path | None = None) -> list[HeldOut]:
    p = Path(path) if path else HELDOUT_DIR / "freeform.txt"
    if not p.is_file():
        raise CorpusError(f"no held-out set at {p}")
    out = []
    for n, raw in enumerate(p.read_text(encoding="utf-8").splitlines(), 1):
        line = raw.split("#", 1)[0].strip() if raw.lstrip().startswith("#") else raw.strip()
        if not line:
            continue
        where = f"{p}:{n}"
        parts = [x.strip() for x in line.split("|")]
        if len(parts) != 4 or parts[0] not in TYPES:
            raise CorpusError(f"{where}: expected 'TYPE | DETECTORS | RELATIONS | text' with TYPE r, p or n")
        dets = frozenset(x for x in parts[1].split(",") if x)
        bad = sorted(dets - set(CLASS_NAMES))
        if bad:
            raise CorpusError(f"{where}: {bad} are not classes")
        rels = set()
        for r in parts[2].split() if parts[2] != "-" else []:
            s = parse_symbol(r)
            if len(s) != 3 or s[0] not in RELATIONS or s[1] not in CLASS_NAMES or s[2] not in CLASS_NAMES:
                raise CorpusError(f"{where}: {r!r} is not rel(class,class)")
            rels.add((s[0], s[1], s[2]))
        out.append(HeldOut(parts[3], TYPES[parts[0]], dets, frozenset(rels), where))
    return out


OFFSET = {"near": (0.0, 0.9), "left_of": (0.0, 0.9), "right_of": (0.0, -0.9), "in_front_of": (-0.9, 0.0), "behind": (0.9, 0.0)}


def world_for(h: HeldOut) -> tuple[WorldHypothesis, str]:
    """A world where the instruction's meaning holds (its relations between the first object of each
    class, the robot at the origin looking along x) beside a farther, unrelated second object of each
    class; and the object the command means: the class no relation takes as reference."""
    pos: dict[str, tuple[float, float, float]] = {}
    edges = []
    refs = {r for _rel, _s, r in h.relations}
    subj = {s for _rel, s, _r in h.relations}
    for k, c in enumerate(sorted(c for c in h.detectors if c not in subj)):
        pos[c] = (2.5 + 2.0 * k, -1.0 + 2.0 * k, 0.2)
    todo = sorted(h.relations)
    while todo:
        for rel, s, r in list(todo):
            if r in pos:
                x, y, z = pos[r]
                if rel in ("inside", "on"):
                    pos[s] = (x, y, z + (0.05 if rel == "inside" else 0.4))
                    edges.append(WorldRelation(f"{s}_1", rel, f"{r}_1"))
                else:
                    dx, dy = OFFSET[rel]
                    pos[s] = (x + dx, y + dy, z)
                todo.remove((rel, s, r))
                break
        else:
            raise CorpusError(f"{h.where}: the relations do not chain from one object to the next")
    objs = [WorldObject(f"{c}_1", c, p, (0.2, 0.2, 0.2)) for c, p in sorted(pos.items())]
    objs += [WorldObject(f"{c}_2", c, (9.0 + 1.6 * k, 7.0, 0.2), (0.2, 0.2, 0.2)) for k, c in enumerate(sorted(h.detectors))]
    target = sorted((h.detectors - refs) or h.detectors)[0]
    return WorldHypothesis(tuple(objs), tuple(edges), 1.0, Transform()), f"{target}_1"


def accuracy(grounder, items: list[HeldOut]) -> dict:
    """Detector set, relation set, behavior type and target (in ``world_for``) against the held-out gold."""
    ok = {"detectors": 0, "relations": 0, "behavior_type": 0, "behavior_target": 0, "all": 0}
    empty_named = 0
    failures = []
    for h in items:
        g = grounder.ground(h.text)
        dets = set(g.detectors)
        rels = {(a.relation, a.subject, a.reference) for a in g.annotations if a.kind == "relation"}
        world, target = world_for(h)
        bs = grounder.behaviors(g, world)
        btype = bs[0].type if bs else None
        d, r, b = dets == h.detectors, rels == h.relations, btype == h.behavior
        tg = bool(bs) and bs[0].target == target
        ok["detectors"] += d
        ok["relations"] += r
        ok["behavior_type"] += b
        ok["behavior_target"] += tg
        ok["all"] += d and r and b and tg
        if h.detectors and not dets:
            empty_named += 1
        if not (d and r and b and tg):
            failures.append({
                "text": h.text, "detectors": sorted(dets), "relations": sorted(f"{x}({y},{z})" for x, y, z in rels),
                "behavior": f"{btype}({bs[0].target if bs else None})",
                "expected": {
                    "detectors": sorted(h.detectors), "relations": sorted(f"{x}({y},{z})" for x, y, z in h.relations),
                    "behavior": f"{h.behavior}({target})",
                },
                "parse": g.parse,
            })
    n = len(items)
    return {"n": n, **{k: v / n for k, v in ok.items()}, "empty_answers_naming_a_class": empty_named, "failures": failures}
