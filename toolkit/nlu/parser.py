"""An offline, deterministic constituency parser: a PCFG induced from the corpus's own trees (relative
frequencies) read by a Viterbi CKY chart over a word lattice. A known word takes the tags the corpus gave
it; an unknown word may take any open-class tag (the one its spelling suggests preferred) as that tag's
placeholder word, all in one chart, so the work is bounded by the sentence length (no retry per word and
tag). Text the grammar cannot cover is chunked (``chunk.py``) into the same tree conventions, with a
warning, so the models still see its noun phrases and prepositions."""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

from ..atomic import write_json_atomic
from ..errors import ModelError, ParseError
from .build import tokenize
from .chunk import chunk
from .lexicon import (
    ADJECTIVES, CLASS_TOKENS, DETERMINERS, FILLER_TAGS, INTERJECTIONS, PRONOUNS, REL_PREFIX, SUPERLATIVES, VERBS,
    PREPOSITIONS, lemma,
)
from .tree import Phrase, Word, parse_tree

FORMAT = "aptk-pcfg/1"
UNK = "<unk-{}>"
UNK_COUNT = 0.5  # pseudo-count of each tag's placeholder word: unknown words are possible, not likely
SUFFIXES = (
    ("ly", "RB"), ("ing", "VBG"), ("ed", "VBN"), ("est", "JJS"), ("ous", "JJ"), ("ful", "JJ"), ("ish", "JJ"),
    ("s", "NNS"),
)
# the tags an unknown word may take besides its guessed one (closed classes are all in the lexicon)
OPEN_TAGS = ("NN", "NNS", "JJ", "VB", "VBG", "VBN", "RB", "UH")
OTHER_TAG_LOGP = math.log(0.05)  # an open tag other than the guessed one: possible, much less likely
MAX_WORDS = 60  # longer text is not one instruction: refused with a message
MAX_CHART_WORDS = 50  # the chart is cubic in the length; beyond this the sentence is chunked


def guess_tag(word: str, tags: set[str]) -> str:
    """Part of speech of a word the grammar has not seen: lexicon first, then suffixes, then NN."""
    preps = {t for toks in PREPOSITIONS for t in toks}
    for cond, tag in (
        (word in VERBS, "VB"), (word in CLASS_TOKENS, "NN"), (word in DETERMINERS, "DT"), (word in ADJECTIVES, "JJ"),
        (word in SUPERLATIVES, "JJS"), (word in PRONOUNS, "PRP"), (word in INTERJECTIONS, "UH"), (word in preps, "IN"),
        (word in REL_PREFIX, REL_PREFIX.get(word, "")), (word in FILLER_TAGS, FILLER_TAGS.get(word, "")),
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
    lemmas: tuple[tuple[str, str], ...] = ()  # (word as typed, the known word it was read as)

    @property
    def warnings(self) -> tuple[str, ...]:
        w = []
        if self.lemmas:
            w.append("read " + ", ".join(f"{a!r} as {b!r}" for a, b in self.lemmas))
        if self.unknown:
            w.append(f"unknown word(s) {', '.join(repr(u) for u in self.unknown)}: read by their guessed part of speech")
        if self.fallback:
            w.append("no parse for this sentence under the corpus grammar: read by chunks (verb, noun phrases, prepositions)")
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
        self._grammar: _Grammar | None = None

    @property
    def grammar(self) -> "_Grammar":
        if self._grammar is None:
            self._grammar = _Grammar(self.productions, self.start)
        return self._grammar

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
        if len(words) > MAX_WORDS:
            raise ParseError(
                f"instruction of {len(words)} words: at most {MAX_WORDS} are read (an instruction is one "
                f"command such as 'retrieve the ball inside the box'; give a longer text as separate commands)"
            )
        # an inflected form of a known word is read as that word ("grabbing" as "grab", "boxes" as "box")
        lemmas = {w: lemma(w, self.vocab) for w in set(words) if w not in self.vocab}
        read = {w: l for w, l in lemmas.items() if l}
        words = [read.get(w, w) for w in words]
        unknown = tuple(dict.fromkeys(w for w in words if w not in self.vocab))
        tree, logp = None, -math.inf
        if len(words) <= MAX_CHART_WORDS:
            tree, logp = self.grammar.parse(words, [self._lexical(w) for w in words])
        if tree is None:
            # no reading of the whole sentence under the grammar: chunk it into the verb, the noun
            # phrases and the prepositions the lexicon knows, in the corpus's tree conventions
            return ParseResult(chunk(words, self.start), unknown, True, 0.0, tuple(sorted(read.items())))
        return ParseResult(tree, unknown, False, float(math.exp(logp)), tuple(sorted(read.items())))

    def _lexical(self, w: str) -> dict[str, float]:
        """Preterminals that may cover a word, with log-probabilities."""
        g = self.grammar
        if w in self.vocab:
            return dict(g.lex.get(w, {}))
        guess = guess_tag(w, self.tags)
        out: dict[str, float] = {}
        for tag in {guess, *OPEN_TAGS}:
            prior = 0.0 if tag == guess else OTHER_TAG_LOGP
            for pre, lp in g.lex.get(UNK.format(tag), {}).items():
                out[pre] = max(out.get(pre, -math.inf), lp + prior)
        return out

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
        try:
            d = json.loads(p.read_text(encoding="utf-8"))
        except json.JSONDecodeError as e:
            raise ModelError(f"{p}: not valid JSON ({e.msg}); retrain with 'aptk nlu train'") from None
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            got = d.get("format") if isinstance(d, dict) else type(d).__name__
            raise ModelError(f"{p}: format {got!r}, expected {FORMAT!r}; retrain with 'aptk nlu train'")
        try:
            prods = [(str(l), [str(x) for x in r], float(pr)) for l, r, pr in d["productions"]]
        except (KeyError, TypeError, ValueError) as e:
            raise ModelError(f"{p}: 'productions' must be [parent, [children], probability] triples ({e}); "
                             f"retrain with 'aptk nlu train'") from None
        if not all(math.isfinite(pr) and pr >= 0 for _l, _r, pr in prods):
            raise ModelError(f"{p}: production probabilities must be finite and non-negative; retrain with 'aptk nlu train'")
        return Parser(prods, str(d.get("start", "S")))


class _Grammar:
    """The PCFG right-binarized for a Viterbi CKY chart over a lattice (several tags per word)."""

    def __init__(self, productions: Sequence[tuple[str, list[str], float]], start: str) -> None:
        self.start = start
        self.lex: dict[str, dict[str, float]] = {}  # word -> preterminal -> log p
        self.unary: dict[str, list[tuple[str, float]]] = {}  # child -> [(parent, log p)]
        self.binary: dict[str, dict[str, list[tuple[str, float]]]] = {}  # left -> right -> [(parent, log p)]
        for lhs, rhs, p in productions:
            lp = math.log(p)
            if len(rhs) == 1 and not rhs[0].startswith("@"):
                self.lex.setdefault(rhs[0], {})[lhs] = lp
                continue
            syms = [x[1:] for x in rhs]
            if len(syms) == 1:
                self.unary.setdefault(syms[0], []).append((lhs, lp))
                continue
            parent = lhs
            # A -> X1 X2 .. Xk becomes A -> X1 A|X2+..+Xk, ...; intermediates (probability 1) are shared
            while len(syms) > 2:
                rest = f"{lhs}|{'+'.join(syms[1:])}"
                self._add(parent, syms[0], rest, lp)
                parent, syms, lp = rest, syms[1:], 0.0
            self._add(parent, syms[0], syms[1], lp)

    def _add(self, parent: str, left: str, right: str, lp: float) -> None:
        rules = self.binary.setdefault(left, {}).setdefault(right, [])
        if (parent, lp) not in rules:
            rules.append((parent, lp))

    def _closure(self, cell: dict, back: dict) -> None:
        todo = list(cell)
        while todo:
            b = todo.pop()
            for a, lp in self.unary.get(b, ()):
                s = cell[b] + lp
                if s > cell.get(a, -math.inf):
                    cell[a] = s
                    back[a] = (b,)
                    todo.append(a)

    def parse(self, words: list[str], lattice: list[dict[str, float]]) -> tuple[Phrase | None, float]:
        n = len(words)
        best: dict[tuple[int, int], dict[str, float]] = {}
        back: dict[tuple[int, int], dict[str, tuple]] = {}
        for i, tags in enumerate(lattice):
            cell = dict(tags)
            bk: dict[str, tuple] = {t: () for t in cell}
            self._closure(cell, bk)
            best[(i, i + 1)], back[(i, i + 1)] = cell, bk
        binary = self.binary
        for span in range(2, n + 1):
            for i in range(n - span + 1):
                j = i + span
                cell = {}
                bk = {}
                for k in range(i + 1, j):
                    left, right = best[(i, k)], best[(k, j)]
                    if not left or not right:
                        continue
                    for b, sb in left.items():
                        rules = binary.get(b)
                        if rules is None:
                            continue
                        for c, sc in right.items():
                            for a, lp in rules.get(c, ()):
                                s = sb + sc + lp
                                if s > cell.get(a, -math.inf):
                                    cell[a] = s
                                    bk[a] = (k, b, c)
                self._closure(cell, bk)
                best[(i, j)], back[(i, j)] = cell, bk
        top = best[(0, n)]
        if self.start not in top:
            return None, -math.inf
        return self._node(back, words, 0, n, self.start), top[self.start]

    def _node(self, back: dict, words: list[str], i: int, j: int, sym: str) -> "Phrase | Word":
        if back[(i, j)][sym] == ():
            return Word(sym.split("^")[0], words[i])
        return Phrase(sym, tuple(self._kids(back, words, i, j, sym)))

    def _kids(self, back: dict, words: list[str], i: int, j: int, sym: str) -> list:
        bp = back[(i, j)][sym]
        if len(bp) == 1:
            return [self._node(back, words, i, j, bp[0])]
        k, b, c = bp
        out = [self._node(back, words, i, k, b)]
        if "|" in c:  # an intermediate of a binarized rule: its children belong to this phrase
            out += self._kids(back, words, k, j, c)
        else:
            out.append(self._node(back, words, k, j, c))
        return out


def read_tree_or_text(text: str | None, tree: str | None, parser: "Parser | None") -> ParseResult:
    if tree:
        return ParseResult(parse_tree(tree, "--tree"), (), False, 1.0)
    if not text or not text.strip():
        raise ParseError("nothing to ground: give an instruction text or a bracketed tree")
    if parser is None:
        raise ModelError("no parser loaded: give a bracketed tree, or train with 'aptk nlu train'")
    return parser.parse(text)
