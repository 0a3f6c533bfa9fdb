"""How people say the fixed classes, relations and behaviors: the lexicon shared by the corpus
builder, augmentation, the parser's unknown-word rules and the models' lexical-match features."""

from __future__ import annotations

from ..classes import CLASSES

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
}
RELATION_WORDS: dict[str, set[str]] = {}
for _toks, (_rel, _tags) in PREPOSITIONS.items():
    if _rel:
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
}
PARTICLE_VERBS = {"pick": "up"}  # "pick up X" and "pick X up": the particle is part of the verb
DETERMINERS = {"the", "a", "an", "that", "this", "some", "any"}
ADJECTIVES = {
    "red", "blue", "green", "yellow", "white", "black", "brown", "orange", "small", "big", "large",
    "little", "empty", "open", "old", "tall", "short", "closed", "wooden", "plastic", "metal",
}
SUPERLATIVES = {"nearest", "closest"}
PRONOUNS = {"me", "us", "it"}
INTERJECTIONS = {"please"}
