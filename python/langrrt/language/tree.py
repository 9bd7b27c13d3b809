"""Command trees (DESIGN §3): the structure of the network, written as s-expressions.

Nouns are leaves; a colour or size takes the noun phrase below it; a relation takes two noun
phrases (the object, then the landmark); a preposition takes one; a verb takes its patient and,
where it has one, a prepositional phrase; several sentences become `seq`.
"""

from __future__ import annotations

from dataclasses import dataclass

from .lexicon import LEXICON


@dataclass(frozen=True)
class Node:
    word: str
    children: tuple["Node", ...] = ()

    def __str__(self) -> str:
        if not self.children:
            return self.word
        return "(" + " ".join([self.word] + [str(c) for c in self.children]) + ")"

    @property
    def concepts(self) -> int:
        """Lexicon words in the tree (`seq` is structure, not a concept)."""
        own = 0 if self.word == "seq" else 1
        return own + sum(c.concepts for c in self.children)

    @property
    def arity(self) -> int:
        return len(self.children)

    def nodes(self):
        yield self
        for c in self.children:
            yield from c.nodes()

    @property
    def words(self) -> frozenset[str]:
        """Every word the tree uses (`seq` among them where it is one)."""
        return frozenset(n.word for n in self.nodes())

    @property
    def clauses(self) -> tuple["Node", ...]:
        """The sentences of the command, in order."""
        return self.children if self.word == "seq" else (self,)


class TreeSyntaxError(ValueError):
    pass


def parse_sexpr(text: str) -> Node:
    """Reads an s-expression like `(push (red block) (towards house))`."""
    tokens = text.replace("(", " ( ").replace(")", " ) ").split()
    pos = 0

    def read() -> Node:
        nonlocal pos
        if pos >= len(tokens):
            raise TreeSyntaxError(f"tree: unexpected end of {text!r}")
        tok = tokens[pos]
        pos += 1
        if tok == ")":
            raise TreeSyntaxError(f"tree: unexpected ')' in {text!r}")
        if tok != "(":
            if tok not in LEXICON:
                raise TreeSyntaxError(f"tree: unknown word {tok!r}")
            return Node(tok)
        if pos >= len(tokens) or tokens[pos] in "()":
            raise TreeSyntaxError(f"tree: expected a word after '(' in {text!r}")
        word = tokens[pos]
        pos += 1
        if word != "seq" and word not in LEXICON:
            raise TreeSyntaxError(f"tree: unknown word {word!r}")
        children = []
        while pos < len(tokens) and tokens[pos] != ")":
            children.append(read())
        if pos >= len(tokens):
            raise TreeSyntaxError(f"tree: missing ')' in {text!r}")
        pos += 1
        if not children:
            raise TreeSyntaxError(f"tree: ({word}) has no arguments")
        return Node(word, tuple(children))

    node = read()
    if pos != len(tokens):
        raise TreeSyntaxError(f"tree: trailing text in {text!r}")
    return node
