"""`parse(text)`: what a person types → the command tree, its concept count, the substitutions.

Steps: lower-case and drop punctuation; read British spellings as WordNet's ("grey", "colour");
join the lexicon's multi-word entries and their common variants ("to the left of", "next to",
"toward", "take the lid off"); drop filler (articles and demonstratives, "please", "could you",
"then", "and", "that is" of a relative clause, "from" before a relation); join phrasal verbs
(WordNet's pick_up, or a motion verb followed by "to" / "away from"), each join tried both ways
("haul the orb towards the block" is no orbiting); give every token its candidate classes (a
lexicon word its own, any other word the lexicon word WordNet finds closest in each class, from
the index of language/index.py); and chart-parse the class sequence with the NLTK grammar. Among
several parses the one with the fewest and closest substitutions wins. What cannot be parsed
raises ParseError naming the word or position, and for a word refused, the near misses.
"""

from __future__ import annotations

import functools
import itertools
import re
from dataclasses import dataclass, field

from nltk.parse.chart import ChartParser

from .grammar import GRAMMAR_RULES, PRETERMINALS, class_preterminals
from .lexicon import BRITISH, LEXICON, TEXT, VERBS, word_class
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

    def to_json(self) -> dict:
        return {"from": self.source, "to": self.target, "kind": self.kind, "score": self.score, "via": self.via}


@dataclass
class Parse:
    tree: Node
    concepts: int
    substitutions: list[Substitution] = field(default_factory=list)

    def to_json(self) -> dict:
        return {"tree": str(self.tree), "concepts": self.concepts,
                "substitutions": [s.to_json() for s in self.substitutions]}


# Multi-word entries, as written in generated text (no substitution), longest first.
_CANONICAL = {tuple(TEXT[w].split()): w for w in TEXT} | {tuple(w.split("_")): w for w in LEXICON if "_" in w}
# Spelling variants and function-word synonyms (reported as substitutions).
_VARIANTS = {
    ("to", "the", "left", "of"): "left_of", ("to", "the", "right", "of"): "right_of",
    ("at", "the", "left", "of"): "left_of", ("at", "the", "right", "of"): "right_of",
    ("top", "of"): "top_of", ("at", "the", "top", "of"): "top_of", ("on", "the", "top", "of"): "top_of",
    ("bottom", "of"): "bottom_of", ("on", "the", "bottom", "of"): "bottom_of",
    ("next", "to"): "near", ("close", "to"): "near", ("near", "to"): "near", ("beside",): "near",
    ("by",): "near", ("nearby",): "near", ("close", "by"): "near", ("adjacent", "to"): "near",
    ("alongside",): "near", ("beside", "of"): "near",
    # The world's objects have no front: in front of one can only say that it is close.
    ("in", "front", "of"): "near",
    ("on", "the", "left", "side", "of"): "on_the_left_of", ("on", "the", "right", "side", "of"): "on_the_right_of",
    ("to", "the", "left", "side", "of"): "left_of", ("to", "the", "right", "side", "of"): "right_of",
    ("on", "top"): "top_of", ("on", "to"): "towards", ("onto",): "towards", ("into",): "towards",
    ("under",): "below", ("beneath",): "below", ("underneath",): "below", ("over",): "above",
    ("toward",): "towards", ("to",): "towards", ("in", "the", "direction", "of"): "towards",
    ("away", "of"): "away_from",
    # Multi-word verbs people use that WordNet does not list as one verb.
    ("get", "close", "to"): "approach", ("go", "over", "to"): "approach", ("come", "close", "to"): "approach",
    ("make", "contact", "with"): "touch", ("get", "far", "from"): "leave", ("get", "away", "from"): "leave",
    ("take", "the", "lid", "off"): "open", ("take", "the", "lid", "off", "of"): "open", ("take", "off", "the", "lid", "of"): "open",
    ("remove", "the", "lid", "from"): "open", ("remove", "the", "lid", "of"): "open", ("lift", "the", "lid", "of"): "open",
    ("lift", "the", "lid", "off"): "open",
}
# Filler, dropped wherever it stands (longest first).
_FILLER = [
    ("i", "would", "like", "you", "to"), ("i", "want", "you", "to"), ("i", "need", "you", "to"),
    ("go", "ahead", "and"), ("could", "you"), ("can", "you"), ("would", "you"), ("will", "you"),
    ("i'd", "like", "you", "to"), ("would", "you", "please"), ("would", "you", "mind"), ("you", "should"),
    ("you", "need", "to"), ("i", "need", "you", "to"), ("make", "sure", "to"), ("let's",),
    ("try", "to"), ("after", "that"), ("once", "that's", "done"), ("when", "you're", "done"),
    # Serial verbs: "reach out and touch", "go and grab" are the second verb.
    ("reach", "out", "and"), ("go", "and"), ("come", "and"), ("try", "and"),
    # Relative clauses: "the ball that is red", "the cup which is left of the house".
    ("that", "is"), ("which", "is"), ("that's",), ("which's",), ("that", "are"), ("which", "are"),
    ("that", "lies"), ("which", "lies"), ("that", "sits"), ("which", "sits"), ("that", "stands"),
    ("which", "stands"), ("located",), ("situated",), ("placed",), ("sitting",), ("lying",), ("standing",),
    # Colour said as such: "the red coloured ball", "the ball whose colour is red".
    ("whose", "color", "is"), ("of", "color"), ("colored",), ("color",),
    ("the",), ("a",), ("an",), ("this",), ("that",), ("these",), ("those",),
    ("please",), ("kindly",), ("now",), ("then",), ("and",), ("next",), ("ok",), ("okay",), ("hey",),
    ("first",), ("finally",), ("afterwards",), ("robot",), ("just",), ("one",), ("object",),
    ("gently",), ("carefully",), ("slowly",), ("quickly",),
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


def _join(typed_tokens: list[str]) -> list[_Token]:
    """Joins multi-word entries; drops filler."""
    tokens = [BRITISH.get(t, t) for t in typed_tokens]  # matched as WordNet spells them, kept as typed
    out: list[_Token] = []
    i = 0
    while i < len(tokens):
        for phrase, word in _PHRASES:
            n = len(phrase)
            if tuple(tokens[i:i + n]) == phrase:
                typed = " ".join(typed_tokens[i:i + n])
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
                out.append(_Token(typed_tokens[i], tokens[i] if tokens[i] in LEXICON else None))
                i += 1
    return out


def _joins(tokens: list[_Token]) -> list[tuple[int, _Token]]:
    """(position, joined token) of each pair that may be one phrasal verb: WordNet's own (pick up),
    a motion verb + towards / away from (go to, move away from), a lexicon verb with a particle
    (open up). Whether it is one is the parse's to say: "haul the orb towards the block" has
    "orb towards", which WordNet's orb.v.01 "move in an orbit" would take for a motion."""
    from .index import index

    ix = index()
    out = []
    for i, (t, nxt) in enumerate(zip(tokens, tokens[1:])):
        if t.word is None:
            if nxt.word in ("towards", "away_from") and ix.is_motion_verb(_lookup(t.text)):
                target = "approach" if nxt.word == "towards" else "leave"
                typed = f"{t.text} {nxt.text}"
                out.append((i, _Token(typed, target, Substitution(typed, target, "wordnet", 1.0, "travel.v.01"))))
            elif nxt.word is None and ix.is_phrasal_verb((_lookup(t.text), _lookup(nxt.text))):
                out.append((i, _Token(f"{t.text}_{nxt.text}")))
        elif nxt.word is None and t.word in VERBS and ix.is_phrasal_verb((t.text, nxt.text)):
            out.append((i, _Token(f"{t.text}_{nxt.text}")))
    return out


#: At most this many optional joins are tried both ways (2^n readings); beyond, all are joined.
_MAX_OPTIONAL_JOINS = 6
#: The cost of reading a possible phrasal verb as two words: the joined reading wins a tie.
_SPLIT_COST = 0.05


def _readings(tokens: list[_Token]) -> list[tuple[float, list[_Token]]]:
    """(cost, tokens) for each way of taking the optional joins, all joined first."""
    joins = _joins(tokens)
    out = []
    for choice in itertools.product((True, False), repeat=min(len(joins), _MAX_OPTIONAL_JOINS)):
        choice = choice + (True,) * (len(joins) - len(choice))
        toks, i, taken = [], 0, set()
        for (pos, _), take in zip(joins, choice):
            if take and pos - 1 not in taken:  # two joins may not share a word
                taken.add(pos)
        while i < len(tokens):
            if i in taken:
                toks.append(next(j for p, j in joins if p == i))
                i += 2
            else:
                toks.append(tokens[i])
                i += 1
        split = len(joins) - len(taken)
        if all(toks != other for _, other in out):
            out.append((split * _SPLIT_COST, toks))
    return out


def _lookup(text: str) -> str:
    """The word as WordNet spells it."""
    return "_".join(BRITISH.get(w, w) for w in text.replace(" ", "_").split("_"))


def _drop_from(tokens: list[_Token]) -> list[_Token]:
    """A "from" left after "away from" is joined is filler: "grab the ball from below the
    triangle" means the ball below the triangle, "depart from the house" departs the house."""
    return [t for t in tokens if t.text != "from"]


#: The extra cost of a word's k-th other synonym in the lexicon over its match, so that it is taken
#: only where the match does not parse (its own score is lower already, but not by much).
_SYNONYM_COST = 1.0


def _candidates(tok: _Token) -> list[tuple[str, str, Substitution | None, float]]:
    """(preterminal, lexicon word, substitution, cost) for one token."""
    if tok.word is not None:
        cost = 0.0 if tok.sub is None else 0.1
        return [(p, tok.word, tok.sub, cost) for p in class_preterminals(word_class(tok.word), tok.word)]
    from .index import index

    out = []
    for cls in ("verb", "noun", "color", "size"):
        # The match, then its other synonyms in the lexicon, dearer: where the match does not fit
        # ("take the ball to the house": grab has no destination), the grammar takes the next.
        for k, m in enumerate(index().matches(_lookup(tok.text), cls)):
            sub = Substitution(tok.text.replace("_", " "), m.word, "wordnet", m.score, m.via)
            cost = 1.0 - m.score + 0.1 + k * _SYNONYM_COST
            out += [(p, m.word, sub, cost) for p in class_preterminals(cls, m.word)]
    return out


_CLASS_WORDS = {"verb": "a verb", "noun": "a noun", "color": "a colour", "size": "a size"}


def _unknown(tok: _Token) -> str:
    """The refusal of a word no lexicon word is close to, with the near misses it was refused."""
    from .index import index

    text = tok.text.replace("_", " ")
    near = index().near_misses(_lookup(tok.text))
    if not near:
        return f"unknown word '{text}': no lexicon word is close enough in WordNet"
    said = ", ".join(f"{lex.replace('_', ' ')} as {_CLASS_WORDS[cls]} ({score:.2f})" for cls, lex, score in near[:3])
    return f"unknown word '{text}': no lexicon word is close enough in WordNet (nearest considered: {said})"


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
            return _build(t[0], words)
        adj = next(words)
        return Node(adj, (_build(t[1], words),))
    if label == "NH":
        if len(t) == 1:
            return Node(next(words))
        noun = _build(t[0], words)  # the noun and the adjectives before this one, as typed
        return Node(next(words), (noun,))
    if label == "PP":
        prep = next(words)
        return Node(prep, (_build(t[1], words),))
    raise ValueError(label)


_FOLLOW = {  # which classes may follow which, for error messages
    None: {"V", "VD"}, "V": {"N", "C", "Z"}, "VD": {"N", "C", "Z"}, "N": {"R", "P", "V", "VD", "C", "Z", None},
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
    tokens = _join(_normalise(text))
    if not _drop_from(tokens):
        raise ParseError("command: nothing to parse")
    best = None
    failure = None  # the first reading's (all joins taken) reason, if no reading parses
    for extra, toks in _readings(tokens):
        toks = _drop_from(toks)
        cands = []
        for tok in toks:
            c = _candidates(tok)
            if not c:
                failure = failure or _unknown(tok)
                break
            cands.append(c)
        else:
            # Few tokens have more than one candidate class; try each combination.
            found = False
            for combo in itertools.islice(itertools.product(*cands), 4096):
                classes = tuple(c[0] for c in combo)
                trees = _parse_classes(classes)
                if not trees:
                    continue
                found = True
                cost = extra + sum(c[3] for c in combo)
                if best is None or cost < best[0]:
                    best = (cost, trees[0], combo)
            if not found:
                failure = failure or f"cannot parse '{text.strip()}': {_explain(toks, cands)}"
    if best is None:
        raise ParseError(failure)
    _, t, combo = best
    tree = _build(t, iter(c[1] for c in combo))
    subs = [c[2] for c in combo if c[2] is not None]
    return Parse(tree, tree.concepts, subs)
