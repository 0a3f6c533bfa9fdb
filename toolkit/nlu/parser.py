"""An offline, deterministic constituency parser: a PCFG induced from the corpus's own trees (nltk's
``induce_pcfg``) read with ``ViterbiParser``. Unknown words get a part of speech from the lexicon or from
suffix rules and are parsed as that tag's placeholder word; text that no rule covers falls back to a flat
tree, with a warning, so the models can still read its words."""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

from ..atomic import write_json_atomic
from ..errors import ModelError, ParseError
from .build import tokenize
from .lexicon import ADJECTIVES, CLASS_TOKENS, DETERMINERS, INTERJECTIONS, PRONOUNS, SUPERLATIVES, VERBS, PREPOSITIONS
from .tree import Phrase, Word, parse_tree

FORMAT = "aptk-pcfg/1"
UNK = "<unk-{}>"
UNK_COUNT = 0.5  # pseudo-count of each tag's placeholder word: unknown words are possible, not likely
SUFFIXES = (("ly", "RB"), ("ing", "VB"), ("ed", "VB"), ("est", "JJS"), ("ous", "JJ"), ("ful", "JJ"), ("ish", "JJ"), ("s", "NNS"))


def guess_tag(word: str, tags: set[str]) -> str:
    """Part of speech of a word the grammar has not seen: lexicon first, then suffixes, then NN."""
    preps = {t for toks in PREPOSITIONS for t in toks}
    for cond, tag in (
        (word in VERBS, "VB"), (word in CLASS_TOKENS, "NN"), (word in DETERMINERS, "DT"), (word in ADJECTIVES, "JJ"),
        (word in SUPERLATIVES, "JJS"), (word in PRONOUNS, "PRP"), (word in INTERJECTIONS, "UH"), (word in preps, "IN"),
    ):
        if cond and tag in tags:
            return tag
    for suf, tag in SUFFIXES:
        if word.endswith(suf) and len(word) > len(suf) + 2 and tag in tags:
            return tag
    return "NN"


@dataclass
class ParseResult:
    tree: Phrase
    unknown: tuple[str, ...]
    fallback: bool
    probability: float

    @property
    def warnings(self) -> tuple[str, ...]:
        w = []
        if self.unknown:
            w.append(f"unknown word(s) {', '.join(repr(u) for u in self.unknown)}: read by their guessed part of speech")
        if self.fallback:
            w.append("no parse for this sentence under the corpus grammar: read as a flat verb phrase")
        return tuple(w)


class Parser:
    def __init__(self, productions: Sequence[tuple[str, list[str], float]], start: str = "S") -> None:
        self.start = start
        self.vocab: set[str] = set()
        self.tags: set[str] = set()
        for lhs, rhs, _p in productions:
            if len(rhs) == 1 and not rhs[0].startswith("@"):
                self.tags.add(lhs.split("^")[0])
                if not rhs[0].startswith("<unk-"):
                    self.vocab.add(rhs[0])
        self.productions = list(productions)
        self._viterbi_parser = None

    @property
    def _viterbi(self):
        # nltk takes a second to import: build the grammar on the first parse, not on load
        if self._viterbi_parser is None:
            from nltk import PCFG, Nonterminal, ProbabilisticProduction, ViterbiParser

            prods = [
                ProbabilisticProduction(Nonterminal(lhs), [Nonterminal(x[1:]) if x.startswith("@") else x for x in rhs], prob=p)
                for lhs, rhs, p in self.productions
            ]
            self._viterbi_parser = ViterbiParser(PCFG(Nonterminal(self.start), prods))
        return self._viterbi_parser

    @staticmethod
    def induce(trees: Iterable[Phrase]) -> "Parser":
        """Relative-frequency PCFG of the trees, plus a placeholder word for every preterminal."""
        counts: Counter = Counter()
        tags: Counter = Counter()
        roots: Counter = Counter()

        def visit(p: Phrase) -> None:
            # preterminals carry their parent's label (NN^PP is "left" in "to the left of", NN^NP an
            # object noun), so flat multi-word prepositions do not swallow "to the chair near X"
            counts[(p.label, tuple("@" + (c.label if isinstance(c, Phrase) else f"{c.pos}^{p.label}") for c in p.children))] += 1
            for c in p.children:
                if isinstance(c, Phrase):
                    visit(c)
                else:
                    counts[(f"{c.pos}^{p.label}", (c.text,))] += 1
                    tags[f"{c.pos}^{p.label}"] += 1

        for t in trees:
            roots[t.label] += 1
            visit(t)
        for tag in tags:
            counts[(tag, (UNK.format(tag.split("^")[0]),))] += UNK_COUNT
        totals: Counter = Counter()
        for (lhs, _rhs), n in counts.items():
            totals[lhs] += n
        prods = [(lhs, list(rhs), n / totals[lhs]) for (lhs, rhs), n in sorted(counts.items())]
        return Parser(prods, roots.most_common(1)[0][0] if roots else "S")

    def parse(self, text: str) -> ParseResult:
        words = tokenize(text)
        if not words:
            raise ParseError("empty instruction: type a command such as 'go to the box'")
        toks, unknown = [], []
        for w in words:
            if w in self.vocab:
                toks.append(w)
            else:
                unknown.append(w)
                toks.append(UNK.format(guess_tag(w, self.tags)))
        best = self._best(toks)
        if best is None and unknown:
            # the guessed tag may be wrong ("red" is not a noun): try each unknown word as each tag
            tries = []
            for i, w in enumerate(words):
                if w in self.vocab:
                    continue
                for tag in sorted(self.tags):
                    alt = list(toks)
                    alt[i] = UNK.format(tag)
                    t = self._best(alt)
                    if t is not None:
                        tries.append(t)
            best = max(tries, key=lambda t: t.prob(), default=None)
        if best is None:
            return ParseResult(self._flat(words, toks), tuple(unknown), True, 0.0)
        tree = _from_nltk(best, iter(words))
        return ParseResult(tree, tuple(unknown), False, float(best.prob()))

    def _best(self, toks: list[str]):
        try:
            return next(iter(self._viterbi.parse(toks)), None)
        except ValueError:
            return None

    def _flat(self, words: list[str], toks: list[str]) -> Phrase:
        tags = []
        for w, t in zip(words, toks):
            if t.startswith("<unk-"):
                tags.append(t[5:-1])
            else:
                tags.append(max((lhs for lhs, rhs, _p in self.productions if rhs == [w]), key=lambda lhs: self._lexprob(lhs, w)).split("^")[0])
        vp = Phrase("VP", tuple(Word(t, w) for t, w in zip(tags, words)))
        return vp if self.start == "VP" else Phrase(self.start, (vp,))

    def _lexprob(self, lhs: str, w: str) -> float:
        return max((p for l, r, p in self.productions if l == lhs and r == [w]), default=0.0)

    def to_json(self, meta: dict) -> dict:
        return {"format": FORMAT, **meta, "start": self.start, "productions": [[l, r, p] for l, r, p in self.productions]}

    def save(self, path: str | Path, meta: dict) -> None:
        write_json_atomic(path, self.to_json(meta), indent=None)

    @staticmethod
    def load(path: str | Path) -> "Parser":
        import json

        p = Path(path)
        if not p.is_file():
            raise ModelError(f"no parser grammar at {p}; train with 'aptk nlu train'")
        d = json.loads(p.read_text(encoding="utf-8"))
        if d.get("format") != FORMAT:
            raise ModelError(f"{p}: format {d.get('format')!r}, expected {FORMAT!r}; retrain with 'aptk nlu train'")
        return Parser([(l, list(r), float(pr)) for l, r, pr in d["productions"]], d.get("start", "S"))


def _from_nltk(t, words) -> Phrase:
    kids = []
    for c in t:
        if isinstance(c, str):
            raise AssertionError("leaves sit under preterminals")
        if len(c) == 1 and isinstance(c[0], str):
            kids.append(Word(c.label().split("^")[0], next(words)))
        else:
            kids.append(_from_nltk(c, words))
    return Phrase(t.label(), tuple(kids))


def read_tree_or_text(text: str | None, tree: str | None, parser: "Parser | None") -> ParseResult:
    if tree:
        return ParseResult(parse_tree(tree, "--tree"), (), False, 1.0)
    if not text or not text.strip():
        raise ParseError("nothing to ground: give an instruction text or a bracketed tree")
    if parser is None:
        raise ModelError("no parser loaded: give a bracketed tree, or train with 'aptk nlu train'")
    return parser.parse(text)


_ = re  # tokenization lives in build.tokenize
