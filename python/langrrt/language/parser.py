"""`parse(text)`: what a person types → the command tree, its concept count, the substitutions.

Steps: lower-case and drop punctuation; join the lexicon's multi-word entries and their common
variants ("to the left of", "next to", "toward"); join phrasal verbs (WordNet's pick_up, or a
motion verb followed by "to" / "away from"); drop filler (articles, "please", "could you", "then",
"and", "from" before a relation); give every token its candidate classes (a lexicon word its own,
any other word the lexicon word WordNet finds closest in each class); and chart-parse the class
sequence with the NLTK grammar. Among several parses the one with the fewest and closest
substitutions wins. What cannot be parsed raises ParseError naming the word or position.
"""

from __future__ import annotations

import functools
import itertools
import re
from dataclasses import dataclass, field

from nltk.parse.chart import ChartParser

from .grammar import GRAMMAR_RULES, PRETERMINALS, class_preterminals
from .lexicon import LEXICON, TEXT, VERBS, word_class
from .tree import Node


class ParseError(ValueError):
    """A command that cannot be parsed; the message names the word or position."""


@dataclass(frozen=True)
class Substitution:
    source: str  #: what was typed ("pick up")
    target: str  #: the lexicon word it became ("grab")
    kind: str  #: "variant" (a fixed spelling or synonym) or "wordnet"
    score: float = 1.0  #: WordNet similarity for kind "wordnet"
    via: str = ""  #: the WordNet sense that matched

    def __str__(self) -> str:
        return f"{self.source} → {self.target.replace('_', ' ')}"


@dataclass
class Parse:
    tree: Node
    concepts: int
    substitutions: list[Substitution] = field(default_factory=list)

    def to_json(self) -> dict:
        return {"tree": str(self.tree), "concepts": self.concepts,
                "substitutions": [{"from": s.source, "to": s.target, "kind": s.kind, "score": s.score,
                                   "via": s.via} for s in self.substitutions]}


# Multi-word entries, as written in generated text (no substitution), longest first.
_CANONICAL = {tuple(TEXT[w].split()): w for w in TEXT} | {tuple(w.split("_")): w for w in LEXICON if "_" in w}
# Spelling variants and function-word synonyms (reported as substitutions).
_VARIANTS = {
    ("to", "the", "left", "of"): "left_of", ("to", "the", "right", "of"): "right_of",
    ("at", "the", "left", "of"): "left_of", ("at", "the", "right", "of"): "right_of",
    ("top", "of"): "top_of", ("at", "the", "top", "of"): "top_of", ("on", "the", "top", "of"): "top_of",
    ("bottom", "of"): "bottom_of", ("on", "the", "bottom", "of"): "bottom_of",
    ("next", "to"): "near", ("close", "to"): "near", ("near", "to"): "near", ("beside",): "near",
    ("by",): "near", ("nearby",): "near",
    ("under",): "below", ("beneath",): "below", ("underneath",): "below", ("over",): "above",
    ("toward",): "towards", ("to",): "towards", ("in", "the", "direction", "of"): "towards",
    ("away", "of"): "away_from",
    # Multi-word verbs people use that WordNet does not list as one verb.
    ("get", "close", "to"): "approach", ("go", "over", "to"): "approach", ("come", "close", "to"): "approach",
    ("make", "contact", "with"): "touch", ("get", "far", "from"): "leave", ("get", "away", "from"): "leave",
}
# Filler, dropped wherever it stands (longest first).
_FILLER = [
    ("i", "would", "like", "you", "to"), ("i", "want", "you", "to"), ("i", "need", "you", "to"),
    ("go", "ahead", "and"), ("could", "you"), ("can", "you"), ("would", "you"), ("will", "you"),
    ("try", "to"), ("that", "is"), ("which", "is"), ("that's",), ("after", "that"),
    ("the",), ("a",), ("an",), ("please",), ("kindly",), ("now",), ("then",), ("and",), ("next",),
    ("first",), ("finally",), ("afterwards",), ("robot",), ("just",), ("one",), ("object",),
    ("thanks",), ("thank", "you"),
]
_PHRASES = sorted(list(_CANONICAL.items()) + list(_VARIANTS.items()), key=lambda kv: -len(kv[0]))
_FILLER.sort(key=lambda t: -len(t))


def _normalise(text: str) -> list[str]:
    text = text.lower().replace("’", "'")
    text = re.sub(r"[^a-z0-9' ]+", " ", text)
    return text.split()


@dataclass
class _Token:
    text: str  #: as typed (words joined by spaces)
    word: str | None = None  #: a lexicon word, when known
    sub: Substitution | None = None  #: how it became that word


def _join(tokens: list[str]) -> list[_Token]:
    """Joins multi-word entries and phrasal verbs; drops filler."""
    out: list[_Token] = []
    i = 0
    while i < len(tokens):
        for phrase, word in _PHRASES:
            n = len(phrase)
            if tuple(tokens[i:i + n]) == phrase:
                typed = " ".join(phrase)
                canonical = phrase in _CANONICAL
                out.append(_Token(typed, word, None if canonical else Substitution(typed, word, "variant")))
                i += n
                break
        else:
            for phrase in _FILLER:
                if tuple(tokens[i:i + len(phrase)]) == phrase:
                    i += len(phrase)
                    break
            else:
                out.append(_Token(tokens[i], tokens[i] if tokens[i] in LEXICON else None))
                i += 1
    return out


def _phrasal(tokens: list[_Token]) -> list[_Token]:
    """Phrasal verbs: WordNet's own (pick up), or a motion verb + towards / away from."""
    from .similarity import is_motion_verb, is_phrasal_verb

    out: list[_Token] = []
    i = 0
    while i < len(tokens):
        t = tokens[i]
        nxt = tokens[i + 1] if i + 1 < len(tokens) else None
        if t.word is None and nxt is not None:
            if nxt.word in ("towards", "away_from") and is_motion_verb(t.text):
                target = "approach" if nxt.word == "towards" else "leave"
                typed = f"{t.text} {nxt.text}"
                out.append(_Token(typed, target, Substitution(typed, target, "wordnet", 1.0, "travel.v.01")))
                i += 2
                continue
            if nxt.word is None and is_phrasal_verb((t.text, nxt.text)):
                out.append(_Token(f"{t.text}_{nxt.text}"))
                i += 2
                continue
        if t.word is not None and nxt is not None and nxt.word is None and t.word in VERBS \
                and is_phrasal_verb((t.text, nxt.text)):
            # A lexicon verb with a particle ("open up"): the phrasal verb, mapped like any other.
            out.append(_Token(f"{t.text}_{nxt.text}"))
            i += 2
            continue
        out.append(t)
        i += 1
    return out


def _drop_from(tokens: list[_Token]) -> list[_Token]:
    """A "from" left after "away from" is joined is filler: "grab the ball from below the
    triangle" means the ball below the triangle, "depart from the house" departs the house."""
    return [t for t in tokens if t.text != "from"]


def _candidates(tok: _Token) -> list[tuple[str, str, Substitution | None, float]]:
    """(preterminal, lexicon word, substitution, cost) for one token."""
    if tok.word is not None:
        cost = 0.0 if tok.sub is None else 0.1
        return [(p, tok.word, tok.sub, cost) for p in class_preterminals(word_class(tok.word), tok.word)]
    from .similarity import best_match

    out = []
    for cls in ("verb", "noun", "color", "size"):
        m = best_match(tok.text.replace(" ", "_"), cls)
        if m is not None:
            sub = Substitution(tok.text.replace("_", " "), m.word, "wordnet", m.score, m.via)
            out += [(p, m.word, sub, 1.0 - m.score + 0.1) for p in class_preterminals(cls, m.word)]
    return out


@functools.lru_cache(maxsize=1)
def _parser() -> ChartParser:
    from nltk import CFG

    rules = GRAMMAR_RULES + "\n".join(f"{p} -> '{p.lower()}'" for p in PRETERMINALS)
    return ChartParser(CFG.fromstring(rules))


@functools.lru_cache(maxsize=8192)
def _parse_classes(classes: tuple[str, ...]):
    return list(_parser().parse([c.lower() for c in classes]))


def _build(t, words) -> Node:
    """The command tree of a class-level parse, taking lexicon words from `words` in order."""
    label = t.label()
    if label == "S":
        sents = []
        while True:
            sents.append(_build(t[0], words))
            if len(t) == 1:
                break
            t = t[1]
        return sents[0] if len(sents) == 1 else Node("seq", tuple(sents))
    if label == "SENT":
        verb = next(words)
        return Node(verb, tuple(_build(c, words) for c in t[1:]))
    if label == "NP":
        if len(t) == 1:
            return _build(t[0], words)
        obj = _build(t[0], words)
        rel = next(words)
        return Node(rel, (obj, _build(t[2], words)))
    if label == "NB":
        if len(t) == 1:
            return Node(next(words))
        adj = next(words)
        return Node(adj, (_build(t[1], words),))
    if label == "PP":
        prep = next(words)
        return Node(prep, (_build(t[1], words),))
    raise ValueError(label)


_FOLLOW = {  # which classes may follow which, for error messages
    None: {"V", "VD"}, "V": {"N", "C", "Z"}, "VD": {"N", "C", "Z"}, "N": {"R", "P", "V", "VD", None},
    "C": {"N", "C", "Z"}, "Z": {"N", "C", "Z"}, "R": {"N", "C", "Z"}, "P": {"N", "C", "Z"},
}
_CLASS_NAMES = {"V": "a verb", "VD": "a verb", "N": "a noun", "C": "a colour", "Z": "a size",
                "R": "a relation", "P": "towards / away from", None: "the end"}


def _explain(tokens: list[_Token], cands) -> str:
    prev = None
    for tok, cs in zip(tokens, cands):
        allowed = _FOLLOW[prev]
        ok = [c for c in cs if c[0] in allowed]
        if not ok:
            expected = " or ".join(sorted({_CLASS_NAMES[a] for a in allowed}))
            got = " or ".join(sorted({_CLASS_NAMES[c[0]] for c in cs}))
            where = f"after '{tokens[tokens.index(tok) - 1].text}'" if prev is not None else "at the start"
            return f"expected {expected} {where}, got '{tok.text}' ({got})"
        prev = ok[0][0]
    if prev not in ("N",):
        return f"the command ends after '{tokens[-1].text}' ({_CLASS_NAMES[prev]}): a noun is missing"
    return "the words do not form a command of the grammar"


def parse(text: str) -> Parse:
    """Parses a command. Raises ParseError (a ValueError) naming what failed."""
    if not isinstance(text, str):
        raise ParseError("command: expected text")
    tokens = _drop_from(_phrasal(_join(_normalise(text))))
    if not tokens:
        raise ParseError("command: nothing to parse")
    cands = []
    for tok in tokens:
        c = _candidates(tok)
        if not c:
            raise ParseError(f"unknown word '{tok.text.replace('_', ' ')}': no lexicon word is close enough in WordNet")
        cands.append(c)
    best = None
    # Few tokens have more than one candidate class; try each combination.
    for combo in itertools.islice(itertools.product(*cands), 4096):
        classes = tuple(c[0] for c in combo)
        trees = _parse_classes(classes)
        if not trees:
            continue
        cost = sum(c[3] for c in combo)
        if best is None or cost < best[0]:
            best = (cost, trees[0], combo)
    if best is None:
        raise ParseError(f"cannot parse '{text.strip()}': {_explain(tokens, cands)}")
    _, t, combo = best
    tree = _build(t, iter(c[1] for c in combo))
    subs = [c[2] for c in combo if c[2] is not None]
    return Parse(tree, tree.concepts, subs)
