"""Data augmentation: consistent substitution of object words and verbs across the text, the tree and
all three grounding layers; every variant records what it was made from (reproducible by seed)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .build import head_class
from .corpus import Context, Entry
from .build import pp_relation
from .lexicon import CLASS_WORDS, PREPOSITIONS
from .symbols import Symbol
from .tree import Phrase, Word

# classes swap only within a group, so relations stay physically sensible (things inside containers)
SWAP_GROUPS = (
    ("box", "bucket"),
    ("chair", "table"),
    ("cone", "barrel", "plant"),
    ("ball", "crackers_box", "drill", "mug", "bottle", "bowl", "can", "book", "hammer", "banana", "apple", "laptop", "backpack"),
)
GROUP_OF = {c: g for g in SWAP_GROUPS for c in g}
# the ways of saying each relation ("near", "next to", "beside", "by", "close to"...)
PREP_FORMS: dict[str, list[tuple[tuple[str, ...], tuple[str, ...]]]] = {}
for _toks, (_rel, _tags) in PREPOSITIONS.items():
    if _rel:
        PREP_FORMS.setdefault(_rel, []).append((_toks, _tags))
# verbs that take the same frame and mean the same behavior; a tuple is verb + particle
VERB_FRAMES = {
    ("retrieve", "NP"): (("retrieve",), ("get",), ("fetch",), ("bring",), ("collect",)),
    ("pickup", "NP"): (("pick", "up"), ("grab",), ("take",), ("lift",), ("grasp",)),
    ("navigate", "NP"): (("approach",), ("reach",), ("visit",)),
    ("navigate", "PP"): (("go",), ("drive",), ("navigate",), ("move",), ("head",), ("walk",), ("travel",)),
}


def _noun_words(form: tuple[str, ...]) -> list[Word]:
    return [Word("NNS" if t == "crackers" else ("IN" if t == "of" else "NN"), t) for t in form]


def _swap_tree(p: Phrase, swap: dict[str, str], rng: np.random.Generator, forms: dict[str, tuple[str, ...]]) -> Phrase:
    kids = [(_swap_tree(c, swap, rng, forms) if isinstance(c, Phrase) else c) for c in p.children]
    if p.label == "NP":
        h = head_class(p)
        if h in swap:
            new = swap[h]
            keep = [w for w in p.words if not (w.pos.startswith("NN") or w.pos == "IN")]
            if new not in forms:
                opts = CLASS_WORDS[new]
                forms[new] = opts[int(rng.integers(len(opts)))]
            kids = [*keep, *_noun_words(forms[new])] + [c for c in kids if isinstance(c, Phrase)]
    return Phrase(p.label, tuple(kids))


def _map_symbol(s: Symbol, swap: dict[str, str], layer: str) -> Symbol:
    if layer == "behavior":
        return s
    return tuple(swap.get(a, a) if k > 0 or layer == "perception" else a for k, a in enumerate(s))


def _verb_frame(tree: Phrase) -> tuple[Phrase, str, tuple[str, ...]] | None:
    vp = next((c for c in tree.phrases if c.label == "VP"), None)
    if vp is None or not vp.words:
        return None
    verb = vp.words[0].text
    prt = tuple(w.text for c in vp.phrases if c.label == "PRT" for w in c.words)
    obj = [c for c in vp.phrases if c.label in ("NP", "PP") and not (c.label == "NP" and c.words and c.words[0].pos == "PRP")]
    return vp, (obj[-1].label if obj else ""), (verb, *prt)


def _swap_verb(tree: Phrase, new: tuple[str, ...]) -> Phrase:
    out = []
    for c in tree.children:
        if isinstance(c, Phrase) and c.label == "VP":
            rest = [k for k in c.children[1:] if not (isinstance(k, Phrase) and k.label == "PRT")]
            kids: list = [Word("VB", new[0])]
            if len(new) > 1:
                kids.append(Phrase("PRT", (Word("RP", new[1]),)))
            out.append(Phrase("VP", tuple(kids + rest)))
        else:
            out.append(c)
    return Phrase(tree.label, tuple(out))


def _swap_preps(p: Phrase, rng: np.random.Generator, done: dict) -> Phrase:
    kids = [(_swap_preps(c, rng, done) if isinstance(c, Phrase) else c) for c in p.children]
    if p.label == "PP":
        rel = pp_relation(p)
        own = tuple(w.text for w in p.words)
        forms = [f for f in PREP_FORMS.get(rel or "", []) if f[0] != own]
        if forms:
            toks, tags = forms[int(rng.integers(len(forms)))]
            done[" ".join(own)] = " ".join(toks)
            kids = [Word(t, w) for w, t in zip(toks, tags)] + [c for c in kids if isinstance(c, Phrase)]
    return Phrase(p.label, tuple(kids))


def _phrase_paths(tree: Phrase) -> list[str]:
    return [p for p, ph in tree.walk() if ph.label != "PRT"]


def variant(e: Entry, rng: np.random.Generator, k: int, seed: int) -> Entry | None:
    """One variant of an entry: a class swap and/or a verb swap (None when nothing applies)."""
    classes = sorted({s[0] for g in e.groundings.values() for s in g.get("perception", ())})
    swap: dict[str, str] = {}
    if classes and rng.random() < 0.85:
        a = classes[int(rng.integers(len(classes)))]
        others = [c for c in GROUP_OF[a] if c != a]
        b = others[int(rng.integers(len(others)))]
        swap = {a: b, b: a}
    tree = _swap_tree(e.tree, swap, rng, {}) if swap else e.tree
    subs: dict[str, str] = {f"{a}": b for a, b in swap.items()}
    if rng.random() < 0.5:
        preps: dict[str, str] = {}
        tree = _swap_preps(tree, rng, preps)
        subs.update({f"prep {a}": b for a, b in preps.items()})
    frame = _verb_frame(tree)
    root = e.groundings.get("0", {}).get("behavior") or frozenset()
    btype = next((s[0] for s in root), None)
    if frame and btype and rng.random() < 0.7:
        _vp, kind, verb = frame
        opts = [v for v in VERB_FRAMES.get((btype, kind), ()) if v != verb]
        if opts:
            new = opts[int(rng.integers(len(opts)))]
            tree = _swap_verb(tree, new)
            subs["verb"] = f"{' '.join(verb)} -> {' '.join(new)}"
    if not subs:
        return None
    old_paths, new_paths = _phrase_paths(e.tree), _phrase_paths(tree)
    pmap = dict(zip(old_paths, new_paths))
    groundings: dict[str, dict] = {}
    for old, g in e.groundings.items():
        if old in pmap:
            groundings[pmap[old]] = {layer: frozenset(_map_symbol(s, swap, layer) for s in syms) for layer, syms in g.items()}
    for p, ph in tree.walk():
        if ph.label == "PRT":
            groundings[p] = {layer: frozenset() for layer in e.layers()}
    ctx = e.context
    if swap and ctx.world:
        composed = dict(ctx.swap)
        # relabel what the world says after any earlier swap of this context
        full = {c: swap.get(composed.get(c, c), composed.get(c, c)) for c in set(composed) | set(swap)}
        ctx = replace(ctx, swap=tuple(sorted((a, b) for a, b in full.items() if a != b)))
    text = tree.text()
    origin = {"kind": "augmented", "from": e.base_id, "seed": seed, "variant": k, "substitutions": subs}
    return Entry(f"{e.id}-a{k:02d}", text, tree, ctx, groundings, origin)


def augment(entries: list[Entry], *, per_entry: int = 8, seed: int = 0) -> list[Entry]:
    """The base entries plus up to ``per_entry`` distinct variants each; same seed, same set."""
    out: list[Entry] = []
    for i, e in enumerate(entries):
        out.append(e)
        rng = np.random.default_rng([seed, i])
        texts = {e.text}
        k = 0
        for _attempt in range(per_entry * 3):
            if k >= per_entry:
                break
            v = variant(e, rng, k + 1, seed)
            if v is None or v.text in texts:
                continue
            texts.add(v.text)
            k += 1
            out.append(replace(v, id=f"{e.id}-a{k:02d}", origin={**v.origin, "variant": k}))
    return out
