"""Chunking backoff: when the grammar covers no reading of a sentence, build a tree in the corpus's
conventions from what the lexicon recognizes (the command verb, noun phrases ending in a class word,
prepositions with their relative-clause or participle words) and keep every other word, in order, in
the phrase where it occurs. The models then still see each named class, each relation between two noun
phrases and the verb, so an instruction that names a known class never grounds to nothing."""

from __future__ import annotations

from .build import _NOUN_FORMS, modifier_at, prep_at
from .lexicon import (
    ADJECTIVES, CLASS_TOKENS, COORDINATORS, DETERMINERS, FILLER_TAGS, PARTICLE_VERBS, PREPOSITIONS, PRONOUNS,
    REL_PREFIX, SUPERLATIVES, VERBS,
)
from .tree import Phrase, Word

MAX_PREFIX = 4  # words between a noun phrase and its preposition that may still belong to the modifier


def _tag(tok: str) -> str:
    for table in (REL_PREFIX, FILLER_TAGS):
        if tok in table:
            return table[tok]
    if tok in VERBS:
        return "VB"
    if tok in COORDINATORS:
        return "CC"
    if tok in DETERMINERS:
        return "DT"
    if tok in ADJECTIVES:
        return "JJ"
    return "FW"


def _noun_at(t: list[str], i: int) -> tuple[str, ...] | None:
    for form, _cls in _NOUN_FORMS:
        if tuple(t[i : i + len(form)]) == form:
            return form
    return None


class _Chunker:
    def __init__(self, tokens: list[str]) -> None:
        self.t = tokens
        self.i = 0

    def base_np(self) -> Phrase | None:
        """Determiner, modifiers (any words) and a class word; None (nothing consumed) if none comes
        before the next preposition."""
        j = self.i
        while j < len(self.t) and _noun_at(self.t, j) is None:
            if prep_at(self.t, j) is not None or self.t[j] in VERBS or j - self.i > MAX_PREFIX:
                return None
            j += 1
        form = _noun_at(self.t, j) if j < len(self.t) else None
        if form is None:
            return None
        kids: list = []
        for tok in self.t[self.i : j]:
            kids.append(Word("DT" if tok in DETERMINERS else "JJS" if tok in SUPERLATIVES else "JJ", tok))
        for tok in form:
            kids.append(Word("NNS" if tok == "crackers" else ("IN" if tok == "of" else "NN"), tok))
        self.i = j + len(form)
        return Phrase("NP", tuple(kids))

    def modifier(self) -> tuple[int, tuple[str, ...], tuple[str, ...]] | None:
        """A relation preposition ahead, with the words before it ("that you see on", "lying in")."""
        for skip in range(MAX_PREFIX + 1):
            k = self.i + skip
            if k >= len(self.t):
                return None
            if skip and (_noun_at(self.t, k) or self.t[k] in VERBS):
                return None
            m = modifier_at(self.t, k)
            if m and self._np_follows(k + m[0] + len(m[1])):
                return skip + m[0], m[1], m[2]
        return None

    def _np_follows(self, j: int) -> bool:
        for k in range(j, min(len(self.t), j + MAX_PREFIX + 1)):
            if _noun_at(self.t, k):
                return True
            if prep_at(self.t, k) is not None and k > j:
                return False
        return False

    def np(self, particle: str | None = None) -> Phrase | None:
        base = self.base_np()
        if base is None:
            return None
        extra: list = []
        if particle and self.i < len(self.t) and self.t[self.i] == particle:
            extra.append(Phrase("PRT", (Word("RP", particle),)))
            self.i += 1
        m = self.modifier()
        if m is None:
            if extra:  # the particle belongs to the verb after all
                self.i -= 1
            return base
        return Phrase("NP", (base, *extra, self.pp(m)))

    def pp(self, m: tuple[int, tuple[str, ...], tuple[str, ...]]) -> Phrase:
        n_prefix, toks, tags = m
        words = [Word(_tag(tok), tok) for tok in self.t[self.i : self.i + n_prefix]]
        self.i += n_prefix
        words += [Word(tag, tok) for tok, tag in zip(toks, tags)]
        self.i += len(toks)
        obj = self.np()
        return Phrase("PP", (*words, obj) if obj is not None else tuple(words))

    def vp(self) -> Phrase:
        kids: list = []
        if self.i < len(self.t) and self.t[self.i] in VERBS:
            v = self.t[self.i]
            kids.append(Word("VB", v))
            self.i += 1
        else:
            v = ""
        particle = PARTICLE_VERBS.get(v)
        if particle and self.i < len(self.t) and self.t[self.i] == particle:
            kids.append(Phrase("PRT", (Word("RP", particle),)))
            self.i += 1
            particle = None
        if self.i < len(self.t) and self.t[self.i] in PRONOUNS:
            kids.append(Phrase("NP", (Word("PRP", self.t[self.i]),)))
            self.i += 1
        hit = prep_at(self.t, self.i)
        if hit is not None and PREPOSITIONS[hit[0]][0] is None or (hit is not None and self._np_follows(self.i + len(hit[0]))):
            kids.append(self.pp((0, hit[0], hit[1])))
        else:
            obj = self.np(particle)
            if obj is not None:
                kids.append(obj)
                if particle and any(isinstance(c, Phrase) and c.label == "PRT" for c in obj.children):
                    particle = None
        if particle and self.i < len(self.t) and self.t[self.i] == particle:
            kids.append(Phrase("PRT", (Word("RP", particle),)))
            self.i += 1
        # whatever else follows up to the end stays in the verb phrase, chunked where it can be
        while self.i < len(self.t):
            obj = self.np()
            if obj is not None:
                kids.append(obj)
                continue
            hit = prep_at(self.t, self.i)
            if hit is not None and self._np_follows(self.i + len(hit[0])):
                kids.append(self.pp((0, hit[0], hit[1])))
                continue
            kids.append(Word(_tag(self.t[self.i]), self.t[self.i]))
            self.i += 1
        return Phrase("VP", tuple(kids) if kids else (Word("FW", ""),))


def _command_verb(t: list[str]) -> int | None:
    """The verb that takes the object: the last verb before the first class word (so "go and get
    the ball" is "get"); None when no verb comes before it (the words before it are never set aside)."""
    first_noun = next((i for i in range(len(t)) if t[i] in CLASS_TOKENS and _noun_at(t, i)), len(t))
    verbs = [i for i in range(first_noun) if t[i] in VERBS]
    return verbs[-1] if verbs else None


def chunk(tokens: list[str], start: str = "S") -> Phrase:
    """A tree for any token sequence: INTJ (the words before the command verb), then the verb phrase."""
    t = list(tokens)
    v = _command_verb(t)
    kids: list = []
    if v:
        kids.append(Phrase("INTJ", tuple(Word(_tag(tok), tok) for tok in t[:v])))
    c = _Chunker(t)
    c.i = v or 0
    vp = c.vp()
    if len(vp.children) == 1 and isinstance(vp.children[0], Word) and not vp.children[0].text:
        vp = Phrase("VP", tuple(Word(_tag(tok), tok) for tok in t))
        kids = []
    kids.append(vp)
    return Phrase(start, tuple(kids)) if start != "VP" else vp
