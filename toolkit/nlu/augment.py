"""Data augmentation: consistent substitution of object words and verbs across the text, the tree and
all three grounding layers; every variant records what it was made from (reproducible by seed)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .build import head_class, np_head, pp_relation, pp_tokens
from .corpus import Entry
from .lexicon import CLASS_WORDS, FILLER_TAGS, PREPOSITIONS, REL_PREFIX, SOURCE, source_relation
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
# where a thing is taken from ("out of", "off", "from inside"): said of what is retrieved or picked up
SOURCE_FORMS: dict[str, list[tuple[tuple[str, ...], tuple[str, ...]]]] = {}
for _toks, (_rel, _tags) in PREPOSITIONS.items():
    if _rel and _rel != SOURCE:
        (SOURCE_FORMS if _toks[0] in ("from", "out", "off") else PREP_FORMS).setdefault(_rel, []).append((_toks, _tags))
# request wording before or after the command, and relative-clause or participle words before a
# preposition: the ways people wrap the same command
PREAMBLES = tuple(tuple(p.split()) for p in (
    "please", "could you", "could you please", "can you", "can you please", "would you", "would you please",
    "will you", "i need you to", "i want you to", "i 'd like you to", "please could you", "robot", "hey robot",
    "robot please", "ok robot", "now", "kindly", "you should", "i need you to please",
))
TRAILERS = tuple(tuple(p.split()) for p in ("please", "for me", "now", "thanks", "please robot", "for me please"))
REL_FORMS = tuple(tuple(p.split()) for p in (
    "that is", "which is", "that 's", "lying", "sitting", "resting", "located", "placed", "standing", "kept",
    "stored", "that is sitting", "which is lying", "that sits", "that lies", "that is located", "which is placed",
    "that is currently", "found", "that are",
))
COORDINATED = ("go", "come")  # "go and get X"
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


def _command_vp(tree: Phrase) -> int | None:
    """Index of the verb phrase that carries the command (the last one: "go and get X")."""
    idx = [i for i, c in enumerate(tree.children) if isinstance(c, Phrase) and c.label == "VP" and c.phrases]
    return idx[-1] if idx else None


def _verb_frame(tree: Phrase) -> tuple[Phrase, str, tuple[str, ...]] | None:
    k = _command_vp(tree)
    if k is None:
        return None
    vp = tree.children[k]
    assert isinstance(vp, Phrase)
    if not vp.words:
        return None
    verb = vp.words[0].text
    prt = tuple(w.text for c in vp.phrases if c.label == "PRT" for w in c.words)
    obj = [c for c in vp.phrases if c.label in ("NP", "PP") and not (c.label == "NP" and c.words and c.words[0].pos == "PRP")]
    if obj and any(isinstance(c, Phrase) and c.label == "PRT" for c in obj[-1].children):
        return None  # "pick the mug up from the box": the particle sits in the object; keep the verb
    return vp, (obj[-1].label if obj else ""), (verb, *prt)


def _swap_verb(tree: Phrase, new: tuple[str, ...]) -> Phrase:
    out = []
    k = _command_vp(tree)
    for i, c in enumerate(tree.children):
        if i == k and isinstance(c, Phrase):
            rest = [x for x in c.children[1:] if not (isinstance(x, Phrase) and x.label == "PRT")]
            kids: list = [Word("VB", new[0])]
            if len(new) > 1:
                kids.append(Phrase("PRT", (Word("RP", new[1]),)))
            out.append(Phrase("VP", tuple(kids + rest)))
        else:
            out.append(c)
    return Phrase(tree.label, tuple(out))


def _swap_preps(p: Phrase, rng: np.random.Generator, done: dict, source: bool) -> Phrase:
    kids = [(_swap_preps(c, rng, done, source) if isinstance(c, Phrase) else c) for c in p.children]
    if p.label == "PP":
        rel = pp_relation(p)
        prefix, own = pp_tokens(p)
        forms = list(PREP_FORMS.get(rel or "", []))
        if source and rel:
            forms += SOURCE_FORMS.get(rel, [])
            ref = next((np_head(c) for c in p.phrases if c.label == "NP"), None)
            if source_relation(ref) == rel:
                forms.append((("from",), ("IN",)))
        forms = [f for f in forms if f[0] != own]
        if forms:
            toks, tags = forms[int(rng.integers(len(forms)))]
            done[" ".join(own)] = " ".join(toks)
            keep = list(p.words[: len(prefix)])
            kids = keep + [Word(t, w) for w, t in zip(toks, tags)] + [c for c in kids if isinstance(c, Phrase)]
    return Phrase(p.label, tuple(kids))


def _add_rel_prefix(p: Phrase, rng: np.random.Generator, done: list) -> Phrase:
    """"the ball in the box" -> "the ball that is in the box" / "the ball lying in the box"."""
    kids = [(_add_rel_prefix(c, rng, done) if isinstance(c, Phrase) else c) for c in p.children]
    if p.label == "NP":
        for i, c in enumerate(kids):
            if isinstance(c, Phrase) and c.label == "PP" and pp_relation(c) and not pp_tokens(c)[0] and rng.random() < 0.6:
                form = REL_FORMS[int(rng.integers(len(REL_FORMS)))]
                done.append(" ".join(form))
                kids[i] = Phrase("PP", tuple(Word(REL_PREFIX[t], t) for t in form) + c.children)
    return Phrase(p.label, tuple(kids))


def _wrap(tree: Phrase, rng: np.random.Generator, subs: dict, btype: str | None) -> Phrase:
    """Request wording around the command: a preamble, "go and" before it, words after it."""
    kids = list(tree.children)
    lead = kids and isinstance(kids[0], Phrase) and kids[0].label == "INTJ"
    if rng.random() < 0.6:
        pre = PREAMBLES[int(rng.integers(len(PREAMBLES)))]
        intj = Phrase("INTJ", tuple(Word(FILLER_TAGS[t], t) for t in pre))
        kids = [intj] + kids[1:] if lead else [intj] + kids
        subs["preamble"] = " ".join(pre)
    k = next((i for i, c in enumerate(kids) if isinstance(c, Phrase) and c.label == "VP"), None)
    has_bare = k is not None and not kids[k].phrases  # type: ignore[union-attr]
    if btype in ("retrieve", "pickup") and k is not None and not has_bare and rng.random() < 0.25:
        v = COORDINATED[int(rng.integers(len(COORDINATED)))]
        kids[k:k] = [Phrase("VP", (Word("VB", v),)), Word("CC", "and")]
        subs["coordination"] = f"{v} and"
    trail = isinstance(kids[-1], Phrase) and kids[-1].label == "INTJ" and len(kids) > 1
    if not trail and rng.random() < 0.2:
        post = TRAILERS[int(rng.integers(len(TRAILERS)))]
        kids.append(Phrase("INTJ", tuple(Word(FILLER_TAGS[t], t) for t in post)))
        subs["trailing"] = " ".join(post)
    return Phrase(tree.label, tuple(kids))


def _silent(ph: Phrase) -> bool:
    """Phrases that ground to nothing in every layer: particles, request wording, a bare verb."""
    return ph.label in ("PRT", "INTJ") or (ph.label == "VP" and not ph.phrases)


def _phrase_paths(tree: Phrase) -> list[str]:
    return [p for p, ph in tree.walk() if not _silent(ph)]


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
    root = e.groundings.get("0", {}).get("behavior") or frozenset()
    btype = next((s[0] for s in root), None)
    if rng.random() < 0.5:
        preps: dict[str, str] = {}
        tree = _swap_preps(tree, rng, preps, btype in ("retrieve", "pickup"))
        subs.update({f"prep {a}": b for a, b in preps.items()})
    if rng.random() < 0.35:
        rels: list[str] = []
        tree = _add_rel_prefix(tree, rng, rels)
        if rels:
            subs["relative"] = ", ".join(rels)
    if rng.random() < 0.35:
        tree = _wrap(tree, rng, subs, btype)
    frame = _verb_frame(tree)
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
        if _silent(ph):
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
