"""How people say the fixed classes, relations and behaviors: the lexicon shared by the corpus
builder, augmentation, the parser's unknown-word rules and the models' lexical-match features."""

from __future__ import annotations

from ..classes import CLASSES, CONTAINERS

# class name -> surface forms (token tuples), longest first so "crackers box" wins over "box".
CLASS_WORDS: dict[str, tuple[tuple[str, ...], ...]] = {
    c.name: tuple(sorted((tuple(w.split()) for w in c.words), key=len, reverse=True)) for c in CLASSES
}
# every token that can be part of a class name -> classes whose forms contain it
CLASS_TOKENS: dict[str, set[str]] = {}
for _name, _forms in CLASS_WORDS.items():
    for _f in _forms:
        for _t in _f:
            CLASS_TOKENS.setdefault(_t, set()).add(_name)

# spatial prepositions: token sequence -> (relation or None, Penn tags of the tokens)
PREPOSITIONS: dict[tuple[str, ...], tuple[str | None, tuple[str, ...]]] = {
    ("inside", "of"): ("inside", ("IN", "IN")),
    ("inside",): ("inside", ("IN",)),
    ("in",): ("inside", ("IN",)),
    ("within",): ("inside", ("IN",)),
    ("into",): ("inside", ("IN",)),
    ("on", "top", "of"): ("on", ("IN", "NN", "IN")),
    ("on",): ("on", ("IN",)),
    ("onto",): ("on", ("IN",)),
    ("atop",): ("on", ("IN",)),
    ("near",): ("near", ("IN",)),
    ("next", "to"): ("near", ("JJ", "TO")),
    ("close", "to"): ("near", ("JJ", "TO")),
    ("beside",): ("near", ("IN",)),
    ("by",): ("near", ("IN",)),
    ("to", "the", "left", "of"): ("left_of", ("TO", "DT", "NN", "IN")),
    ("on", "the", "left", "of"): ("left_of", ("IN", "DT", "NN", "IN")),
    ("left", "of"): ("left_of", ("NN", "IN")),
    ("to", "the", "right", "of"): ("right_of", ("TO", "DT", "NN", "IN")),
    ("on", "the", "right", "of"): ("right_of", ("IN", "DT", "NN", "IN")),
    ("right", "of"): ("right_of", ("NN", "IN")),
    ("in", "front", "of"): ("in_front_of", ("IN", "NN", "IN")),
    ("behind",): ("behind", ("IN",)),
    ("in", "back", "of"): ("behind", ("IN", "NN", "IN")),
    ("to",): (None, ("TO",)),
    ("toward",): (None, ("IN",)),
    ("towards",): (None, ("IN",)),
    ("over", "to"): (None, ("RB", "TO")),
    ("up", "to"): (None, ("RB", "TO")),
    # where an object is taken from: "out of" is inside, "off" is on, plain "from" depends on the
    # reference (SOURCE: inside a container-like thing, else on it)
    ("out", "of"): ("inside", ("IN", "IN")),
    ("from", "inside"): ("inside", ("IN", "IN")),
    ("from", "in"): ("inside", ("IN", "IN")),
    ("from", "within"): ("inside", ("IN", "IN")),
    ("from", "on"): ("on", ("IN", "IN")),
    ("from", "on", "top", "of"): ("on", ("IN", "IN", "NN", "IN")),
    ("from", "atop"): ("on", ("IN", "IN")),
    ("off",): ("on", ("IN",)),
    ("off", "of"): ("on", ("IN", "IN")),
    ("from",): ("source", ("IN",)),
    ("from", "next", "to"): ("near", ("IN", "JJ", "TO")),
    ("from", "beside"): ("near", ("IN", "IN")),
    ("from", "near"): ("near", ("IN", "IN")),
    ("from", "behind"): ("behind", ("IN", "IN")),
    ("from", "under"): (None, ("IN", "IN")),
}
SOURCE = "source"  # the relation of plain "from X": resolved by X's class (source_relation)
SOURCE_INSIDE = frozenset(CONTAINERS) | {"bowl", "backpack"}


def source_relation(reference_class: str | None) -> str:
    """"the apple from the bucket" is inside it, "the apple from the table" on it."""
    return "inside" if reference_class in SOURCE_INSIDE else "on"
RELATION_WORDS: dict[str, set[str]] = {}
for _toks, (_rel, _tags) in PREPOSITIONS.items():
    if _rel and _rel != SOURCE:
        for _t in _toks:
            if _t not in ("the", "of", "to"):
                RELATION_WORDS.setdefault(_t, set()).add(_rel)

# verbs: token sequence (a particle may follow the object) -> behavior type
VERBS: dict[str, str] = {
    "retrieve": "retrieve", "get": "retrieve", "fetch": "retrieve", "bring": "retrieve",
    "collect": "retrieve", "return": "retrieve",
    "grab": "pickup", "take": "pickup", "lift": "pickup", "grasp": "pickup", "pick": "pickup",
    "go": "navigate", "drive": "navigate", "navigate": "navigate", "move": "navigate",
    "approach": "navigate", "head": "navigate", "walk": "navigate", "proceed": "navigate", "travel": "navigate",
    "roll": "navigate", "visit": "navigate", "reach": "navigate", "find": "navigate",
    "give": "retrieve", "hand": "retrieve", "deliver": "retrieve",
    "hold": "pickup", "seize": "pickup",
    "come": "navigate", "steer": "navigate",
}
PARTICLE_VERBS = {"pick": "up"}  # "pick up X" and "pick X up": the particle is part of the verb
DETERMINERS = {"the", "a", "an", "that", "this", "some", "any", "my", "your", "these", "those"}
ADJECTIVES = {
    "red", "blue", "green", "yellow", "white", "black", "brown", "orange", "small", "big", "large",
    "little", "empty", "open", "old", "tall", "short", "closed", "wooden", "plastic", "metal",
}
SUPERLATIVES = {"nearest", "closest"}
PRONOUNS = {"me", "us", "it"}
INTERJECTIONS = {"please"}

# words that introduce a modifier before its preposition: relative clauses ("that is", "which is",
# "that's") and participles ("lying on", "resting in", "placed on"); the PP keeps them, flat, before
# the preposition, and its relation is the preposition's
REL_PREFIX: dict[str, str] = {
    "that": "WDT", "which": "WDT", "who": "WP",
    "is": "VBZ", "'s": "VBZ", "sits": "VBZ", "lies": "VBZ", "rests": "VBZ", "stands": "VBZ",
    "are": "VBP", "was": "VBD",
    "lying": "VBG", "sitting": "VBG", "resting": "VBG", "standing": "VBG", "waiting": "VBG", "laying": "VBG",
    "located": "VBN", "placed": "VBN", "kept": "VBN", "stored": "VBN", "found": "VBN", "put": "VBN",
    "currently": "RB", "right": "RB", "just": "RB",
}
# request wording around the command ("could you please ...", "i need you to ...", "... for me"),
# kept in an INTJ phrase at the start or end of the sentence
FILLER_TAGS: dict[str, str] = {
    "please": "UH", "hey": "UH", "ok": "UH", "okay": "UH", "thanks": "UH", "robot": "NN",
    "could": "MD", "can": "MD", "would": "MD", "will": "MD", "'d": "MD", "must": "MD", "should": "MD",
    "you": "PRP", "i": "PRP", "we": "PRP", "me": "PRP", "us": "PRP",
    "need": "VBP", "want": "VBP", "like": "VB", "have": "VBP",
    "to": "TO", "for": "IN", "kindly": "RB", "now": "RB", "then": "RB", "quickly": "RB", "first": "RB",
}
COORDINATORS = {"and", "then"}  # "go and get X", "go then get X"


def builder_vocabulary() -> frozenset[str]:
    """Every word the corpus builder (toolkit.nlu.build) reads: verbs and their particles, determiners,
    adjectives, class names, prepositions, request wording, relative-clause and participle words,
    coordinators. A tree with other words is one the builder cannot check."""
    words = set(VERBS) | set(PARTICLE_VERBS.values()) | DETERMINERS | ADJECTIVES | SUPERLATIVES | PRONOUNS
    words |= INTERJECTIONS | set(CLASS_TOKENS) | set(REL_PREFIX) | set(FILLER_TAGS) | COORDINATORS
    for toks in PREPOSITIONS:
        words.update(toks)
    return frozenset(words)

# irregular forms of the lexicon's verbs; regular ones are handled by suffix rules in lemma()
IRREGULAR = {
    "got": "get", "gotten": "get", "brought": "bring", "took": "take", "taken": "take", "gave": "give",
    "given": "give", "went": "go", "gone": "go", "came": "come", "drove": "drive", "driven": "drive",
    "held": "hold", "found": "find", "caught": "catch", "lifted": "lift", "grasped": "grasp",
}


def lemma(word: str, known) -> str | None:
    """A known word this one inflects ("grabbing" -> "grab", "boxes" -> "box", "took" -> "take"), or None."""
    if word in IRREGULAR and IRREGULAR[word] in known:
        return IRREGULAR[word]
    cands = []
    for suf in ("ing", "ed", "es", "s"):
        if word.endswith(suf) and len(word) > len(suf) + 1:
            stem = word[: -len(suf)]
            cands += [stem, stem + "e"]
            if len(stem) > 2 and stem[-1] == stem[-2]:
                cands.append(stem[:-1])  # grabbing -> grab
            if suf in ("es", "s") and stem.endswith("ie"):
                cands.append(stem[:-2] + "y")
    return next((c for c in cands if c in known), None)
