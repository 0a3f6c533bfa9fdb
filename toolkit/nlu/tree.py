"""Constituency trees: a small immutable phrase structure with bracketed I/O and stable phrase paths.

A tree is a ``Phrase`` (label such as S, VP, NP, PP, PRT) whose children are phrases or ``Word`` leaves
(part-of-speech tag and text). Phrases are addressed by paths: ``"0"`` is the root and ``"0.2"`` its
third child; paths count every child, words included, so they stay stable under grounding.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Iterator

from ..errors import ParseError

_TOKEN = re.compile(r"\(|\)|[^\s()]+")


@dataclass(frozen=True)
class Word:
    pos: str
    text: str

    def bracketed(self) -> str:
        return f"({self.pos} {self.text})"


@dataclass(frozen=True)
class Phrase:
    label: str
    children: tuple["Phrase | Word", ...]

    @property
    def words(self) -> tuple[Word, ...]:
        """The phrase's own words (direct children that are leaves)."""
        return tuple(c for c in self.children if isinstance(c, Word))

    @property
    def phrases(self) -> tuple["Phrase", ...]:
        return tuple(c for c in self.children if isinstance(c, Phrase))

    def leaves(self) -> list[Word]:
        out: list[Word] = []
        for c in self.children:
            out.extend([c] if isinstance(c, Word) else c.leaves())
        return out

    def text(self) -> str:
        return " ".join(w.text for w in self.leaves())

    def bracketed(self) -> str:
        return "(" + self.label + " " + " ".join(c.bracketed() for c in self.children) + ")"

    def walk(self, path: str = "0") -> Iterator[tuple[str, "Phrase"]]:
        """Pre-order (path, phrase) pairs."""
        yield path, self
        for i, c in enumerate(self.children):
            if isinstance(c, Phrase):
                yield from c.walk(f"{path}.{i}")

    def postorder(self, path: str = "0") -> Iterator[tuple[str, "Phrase"]]:
        for i, c in enumerate(self.children):
            if isinstance(c, Phrase):
                yield from c.postorder(f"{path}.{i}")
        yield path, self

    def child_paths(self, path: str) -> list[str]:
        return [f"{path}.{i}" for i, c in enumerate(self.children) if isinstance(c, Phrase)]

    def at(self, path: str) -> "Phrase":
        parts = path.split(".")
        if parts[0] != "0":
            raise KeyError(path)
        node: Phrase = self
        for p in parts[1:]:
            c = node.children[int(p)]
            if not isinstance(c, Phrase):
                raise KeyError(path)
            node = c
        return node

    def __str__(self) -> str:
        return self.bracketed()


def parse_tree(s: str, where: str = "tree") -> Phrase:
    """Read a bracketed tree ``(S (VP (VB go) ...))``; a ``ParseError`` names what is wrong and where."""
    tokens = _TOKEN.findall(s)
    if not tokens:
        raise ParseError(f"{where}: empty tree; expected a bracketed tree like '(S (VP (VB go) ...))'")
    pos = 0

    def node() -> Phrase | Word:
        nonlocal pos
        if tokens[pos] != "(":
            raise ParseError(f"{where}: expected '(' at token {pos + 1} ({tokens[pos]!r}) in {s!r}")
        pos += 1
        if pos >= len(tokens) or tokens[pos] in "()":
            raise ParseError(f"{where}: a bracket must start with a label, at token {pos + 1} in {s!r}")
        label = tokens[pos]
        pos += 1
        if pos + 1 < len(tokens) and tokens[pos] not in "()" and tokens[pos + 1] == ")":
            text = tokens[pos]
            pos += 2
            return Word(label, text.lower())
        kids: list[Phrase | Word] = []
        while pos < len(tokens) and tokens[pos] != ")":
            kids.append(node())
        if pos >= len(tokens):
            raise ParseError(f"{where}: unbalanced brackets (missing ')') in {s!r}")
        pos += 1
        if not kids:
            raise ParseError(f"{where}: phrase {label} has no children in {s!r}")
        return Phrase(label, tuple(kids))

    try:
        root = node()
    except IndexError:
        raise ParseError(f"{where}: unbalanced brackets (missing ')') in {s!r}") from None
    if pos != len(tokens):
        raise ParseError(f"{where}: text after the end of the tree at token {pos + 1} in {s!r}")
    if isinstance(root, Word):
        raise ParseError(f"{where}: the root must be a phrase, not a single word, in {s!r}")
    return root
