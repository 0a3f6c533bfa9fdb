"""Build corpus entries from the compact hand-written source (``corpus/source/*.txt``).

Each source line is an instruction as a person typed it, its context and its behavior, e.g.
``b001 @kitchen r:ball_1 | retrieve the ball inside the box``. This module brackets the text with the
corpus's tree conventions (flat multi-word prepositions, right-branching NP -> NP PP) and fills the
per-phrase groundings of the three layers from the tree and the context world; it fails loudly when the
annotated target does not fit what the words say, which is how the hand annotation gets checked.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..classes import BEHAVIOR_TYPES
from ..errors import CorpusError
from ..messages import WorldHypothesis
from .corpus import Context, Entry, context_world
from .lexicon import (
    ADJECTIVES, CLASS_WORDS, COORDINATORS, DETERMINERS, FILLER_TAGS, PARTICLE_VERBS, PREPOSITIONS, PRONOUNS,
    REL_PREFIX, SOURCE, SUPERLATIVES, VERBS, source_relation,
)
from .spatial import relation_matrices, robot_distances
from .symbols import Symbol
from .tree import Phrase, Word

TYPE_CODES = {"r": "retrieve", "p": "pickup", "n": "navigate"}
_PREPS_LONGEST_FIRST = sorted(PREPOSITIONS.items(), key=lambda kv: len(kv[0]), reverse=True)
_NOUN_FORMS = sorted(((f, c) for c, fs in CLASS_WORDS.items() for f in fs), key=lambda x: len(x[0]), reverse=True)


_CLITIC = re.compile(r"(\w)('s|'re|'d|'ll|'m|'ve)\b")


def tokenize(text: str) -> list[str]:
    """Lower-case words; clitics are words of their own ("that's" -> "that", "'s"; "i'd" -> "i", "'d")."""
    text = _CLITIC.sub(r"\1 \2", text.lower().replace("\u2019", "'"))
    return [t for t in re.split(r"[\s,.!?;:\"()]+", text) if t]


def prep_at(tokens: list[str], i: int) -> tuple[tuple[str, ...], tuple[str, ...]] | None:
    """The longest preposition of the lexicon starting at token i, with its tags."""
    for toks, (_rel, tags) in _PREPS_LONGEST_FIRST:
        if tuple(tokens[i : i + len(toks)]) == toks:
            return toks, tags
    return None


def modifier_at(tokens: list[str], i: int) -> tuple[int, tuple[str, ...], tuple[str, ...]] | None:
    """A modifier starting at token i: (number of relative-clause/participle words before the
    preposition, preposition tokens, tags), for prepositions with a relation ("that is inside", "lying on")."""
    j = i
    while j < len(tokens) and prep_at(tokens, j) is None and tokens[j] in REL_PREFIX:
        j += 1
    hit = prep_at(tokens, j)
    if hit is None or PREPOSITIONS[hit[0]][0] is None:
        return None
    return j - i, hit[0], hit[1]


class _Bracketer:
    def __init__(self, tokens: list[str], where: str) -> None:
        self.t = tokens
        self.i = 0
        self.where = where

    def fail(self, msg: str):
        raise CorpusError(f"{self.where}: {msg} at word {self.i + 1} of {' '.join(self.t)!r}")

    def peek(self, k: int = 0) -> str | None:
        return self.t[self.i + k] if self.i + k < len(self.t) else None

    def prep(self) -> tuple[tuple[str, ...], tuple[str, ...]] | None:
        return prep_at(self.t, self.i)

    def filler(self) -> Phrase | None:
        """Request wording ("could you please", "i need you to", "for me") as one flat INTJ."""
        ws = []
        while self.peek() in FILLER_TAGS and not (self.peek() in VERBS and ws):
            ws.append(Word(FILLER_TAGS[self.t[self.i]], self.t[self.i]))
            self.i += 1
        return Phrase("INTJ", tuple(ws)) if ws else None

    def sentence(self) -> Phrase:
        kids: list = []
        pre = self.filler()
        if pre:
            kids.append(pre)
        vp = self.vp()
        kids.append(vp)
        if len(vp.children) == 1 and self.peek() in COORDINATORS:
            # "go and get the ball": a bare verb, the coordinator, then the command
            kids.append(Word("CC", self.t[self.i]))
            self.i += 1
            kids.append(self.vp())
        post = self.filler()
        if post:
            kids.append(post)
        if self.i != len(self.t):
            self.fail("unexpected words")
        return Phrase("S", tuple(kids))

    def vp(self) -> Phrase:
        v = self.peek()
        if v not in VERBS:
            self.fail(f"expected a verb ({', '.join(sorted(VERBS))})")
        kids: list = [Word("VB", v)]
        self.i += 1
        if self.peek() in COORDINATORS:
            return Phrase("VP", tuple(kids))
        particle = PARTICLE_VERBS.get(v)
        if particle and self.peek() == particle:
            kids.append(Phrase("PRT", (Word("RP", particle),)))
            self.i += 1
            particle = None
        if self.peek() in PRONOUNS:
            kids.append(Phrase("NP", (Word("PRP", self.t[self.i]),)))
            self.i += 1
        if self.prep():
            kids.append(self.pp())
        else:
            obj = self.np(particle)
            if particle and any(isinstance(c, Phrase) and c.label == "PRT" for c in obj.children):
                particle = None
            kids.append(obj)
        if particle and self.peek() == particle:
            kids.append(Phrase("PRT", (Word("RP", particle),)))
            self.i += 1
        return Phrase("VP", tuple(kids))

    def base_np(self) -> Phrase:
        kids: list = []
        if self.peek() in DETERMINERS:
            kids.append(Word("DT", self.t[self.i]))
            self.i += 1
        while self.peek() in ADJECTIVES or self.peek() in SUPERLATIVES:
            kids.append(Word("JJS" if self.peek() in SUPERLATIVES else "JJ", self.t[self.i]))
            self.i += 1
        for form, _cls in _NOUN_FORMS:
            if tuple(self.t[self.i : self.i + len(form)]) == form:
                for k, tok in enumerate(form):
                    kids.append(Word("NNS" if tok == "crackers" else ("IN" if tok == "of" else "NN"), tok))
                self.i += len(form)
                return Phrase("NP", tuple(kids))
        self.fail("expected an object word")
        raise AssertionError

    def np(self, particle: str | None = None) -> Phrase:
        base = self.base_np()
        if particle and self.peek() == particle and modifier_at(self.t, self.i + 1):
            # "pick the mug up from the box": the particle stays where it was said, the source
            # phrase still modifies the object
            self.i += 1
            return Phrase("NP", (base, Phrase("PRT", (Word("RP", particle),)), self.pp()))
        if modifier_at(self.t, self.i):
            return Phrase("NP", (base, self.pp()))
        return base

    def pp(self) -> Phrase:
        words: list = []
        m = modifier_at(self.t, self.i)
        if m:
            for tok in self.t[self.i : self.i + m[0]]:
                words.append(Word(REL_PREFIX[tok], tok))
            self.i += m[0]
        toks, tags = self.prep()  # type: ignore[misc]
        words += [Word(tag, tok) for tok, tag in zip(toks, tags)]
        self.i += len(toks)
        return Phrase("PP", (*words, self.np()))


def bracket(text: str, where: str = "source") -> Phrase:
    """The corpus convention's tree for an instruction made of the lexicon's words."""
    return _Bracketer(tokenize(text), where).sentence()


# ---- labelling -------------------------------------------------------------------------------

def head_class(p: Phrase) -> str | None:
    """The class an NP's own noun words name (longest lexicon match), or None."""
    toks = tuple(w.text for w in p.words if w.pos.startswith("NN") or w.pos == "IN")
    for form, cls in _NOUN_FORMS:
        n = len(form)
        for k in range(len(toks) - n + 1):
            if toks[k : k + n] == form:
                return cls
    return None


def np_head(p: Phrase) -> str | None:
    """Head class of an NP, looking through NP -> NP PP."""
    h = head_class(p)
    if h:
        return h
    for c in p.phrases:
        if c.label == "NP":
            return np_head(c)
    return None


def pp_tokens(p: Phrase) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """A PP's own words split into the relative-clause/participle words and the preposition."""
    toks = tuple(w.text for w in p.words)
    k = 0
    while k < len(toks) and toks[k:] not in PREPOSITIONS and toks[k] in REL_PREFIX:
        k += 1
    return toks[:k], toks[k:]


def pp_relation(p: Phrase) -> str | None:
    _prefix, toks = pp_tokens(p)
    hit = PREPOSITIONS.get(toks)
    if not hit:
        return None
    if hit[0] == SOURCE:
        ref = next((np_head(c) for c in p.phrases if c.label == "NP"), None)
        return source_relation(ref)
    return hit[0]


def label(tree: Phrase, world: WorldHypothesis | None, behavior: tuple[str, str] | None, where: str) -> dict[str, dict[str, frozenset[Symbol]]]:
    """Per-phrase groundings of the three layers (behavior only with a world)."""
    out: dict[str, dict[str, frozenset[Symbol]]] = {}
    if world is not None:
        ids = [o.id for o in world.objects]
        idx = {o: i for i, o in enumerate(ids)}
        cls = np.array([o.class_name for o in world.objects])
        rel = relation_matrices(world)
        dist = robot_distances(world)
    for path, p in tree.postorder():
        kids = [out[c] for c in p.child_paths(path)]
        kid_phr = p.phrases
        perc: set[Symbol] = set()
        ann: set[Symbol] = set()
        beh: set[Symbol] = set()
        for k in kids:
            perc |= k["perception"]
            ann |= {s for s in k["annotation"] if s[0] != "region"}
        if p.label == "NP":
            h = head_class(p)
            if h:
                perc.add((h,))
                ann.add(("exists", h))
                if world is not None:
                    beh |= {("object", i) for i, c in zip(ids, cls) if c == h}
            nps = [(c, k) for c, k in zip(kid_phr, kids) if c.label == "NP"]
            pps = [(c, k) for c, k in zip(kid_phr, kids) if c.label == "PP"]
            if nps and pps:
                subj = np_head(nps[0][0])
                for _c, k in pps:
                    for s in k["annotation"]:
                        if s[0] == "region" and subj:
                            ann.add((s[1], subj, s[2]))
                if world is not None:
                    cand = {s for s in nps[0][1]["behavior"] if s[0] == "object"}
                    regions = [s for _c, k in pps for s in k["behavior"] if s[0] == "region"]
                    if any(pp_relation(c) for c, _k in pps):
                        cand = {s for s in cand if any(rel[r[1]][idx[s[1]], idx[r[2]]] for r in regions)}
                    beh |= cand
        elif p.label == "PP":
            r = pp_relation(p)
            for c, k in zip(kid_phr, kids):
                if c.label == "NP":
                    objs = {s for s in k.get("behavior", ()) if s[0] == "object"}
                    beh |= objs
                    head = np_head(c)
                    if r and head:
                        ann.add(("region", r, head))
                    if r:
                        beh |= {("region", r, s[1]) for s in objs}
                    ann |= {s for s in k["annotation"] if s[0] == "exists"}
        elif p.label == "VP" and not any(c.label in ("NP", "PP") for c in kid_phr):
            pass  # a bare verb ("go" of "go and get X") refers to nothing
        elif p.label in ("VP", "S") and world is not None and behavior is not None:
            btype, target = behavior
            reachable = {s[1] for k in kids for s in k["behavior"] if s[0] == "object"}
            reachable |= {s[1] for k in kids for s in k["behavior"] if s[0] in BEHAVIOR_TYPES}
            if target not in reachable:
                raise CorpusError(f"{where}: behavior target {target!r} is not what the words describe here; they fit {sorted(reachable) or 'no object'}")
            if p.label == "VP" and len(reachable) > 1:
                nearest = min(reachable, key=lambda o: dist[idx[o]])
                if nearest != target:
                    raise CorpusError(f"{where}: behavior target {target!r} is not the nearest of {sorted(reachable)} "
                                      f"({nearest!r}); the corpus convention picks the nearest")
            beh = {(btype, target)}
        out[path] = {"perception": frozenset(perc), "annotation": frozenset(ann)}
        if world is not None:
            out[path]["behavior"] = frozenset(beh)
    return out


_LINE = re.compile(r"^(\S+)\s+@(\S+)\s+([rpn]):(\S+)\s*\|\s*(.+)$")


def read_source(path: str | Path) -> list[Entry]:
    """Entries from a compact source file: ``@name world [predicted=a,b] [drop=c]`` lines define
    contexts; ``ID @context T:target | text`` lines are instructions (T: r retrieve, p pickup, n navigate)."""
    from .heldout import refuse_heldout

    path = Path(path)
    refuse_heldout(path, "the corpus builder")
    contexts: dict[str, Context] = {}
    entries: list[Entry] = []
    seen: set[str] = set()
    errors: list[str] = []
    for n, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        where = f"{path}:{n}"
        if not line:
            continue
        if line.startswith("@"):
            parts = line[1:].split()
            opts = dict(kv.split("=", 1) for kv in parts[2:])
            contexts[parts[0]] = Context(
                parts[1],
                tuple(x for x in opts.get("predicted", "").split(",") if x),
                tuple(x for x in opts.get("drop", "").split(",") if x),
            )
            continue
        m = _LINE.match(line)
        if not m:
            raise CorpusError(f"{where}: expected 'ID @context T:target | text', got {line!r}")
        eid, cname, tcode, target, text = m.groups()
        if eid in seen:
            raise CorpusError(f"{where}: duplicate id {eid!r}")
        seen.add(eid)
        if cname not in contexts:
            raise CorpusError(f"{where}: unknown context @{cname}; define it with a '@{cname} WORLD' line first")
        ctx = contexts[cname]
        try:
            tree = bracket(text, where)
            world = context_world(ctx)
            g = label(tree, world, (TYPE_CODES[tcode], target), where)
        except CorpusError as e:
            errors.append(str(e))
            continue
        entries.append(Entry(eid, " ".join(tokenize(text)), tree, ctx, g, {"kind": "base", "source": f"{path.name}:{n}"}))
    if errors:
        raise CorpusError(f"{len(errors)} source line(s) do not check:\n  " + "\n  ".join(errors))
    return entries
