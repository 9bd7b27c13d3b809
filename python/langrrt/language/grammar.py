"""The command language as an NLTK grammar, and a seeded sampler of commands with their trees.

The grammar is over word classes; the parser adds, per sentence, one lexical rule per token and
candidate class, so a word outside the lexicon gets the class the grammar expects where it stands.
Relations attach to the nearest noun phrase on their left and nest to the right ("the ball below
the triangle near the cup" is the ball below (the triangle near the cup)), so every command has
exactly one tree. An adjective after its noun ("the ball that is red", once the parser has dropped
"that is") takes the noun before the adjectives in front of it: "the small ball that is red" is
(small (red ball)), the order the generator writes.
"""

from __future__ import annotations

import numpy as np
from nltk import CFG

from .lexicon import COLORS, NOUNS, RELATIONS, SIZES, TEXT, VERB_PATIENTS, VERBS, VERBS_WITH_DESTINATION
from .tree import Node

#: Preterminals: V a verb without destination, VD a verb that may take one (push, carry), N noun,
#: C colour, Z size, R relation, P preposition.
GRAMMAR_RULES = """
S -> SENT | SENT S
SENT -> V NP | VD NP | VD NP PP
NP -> NB | NB R NP
NB -> NH | A NB
NH -> N | NH A
A -> C | Z
PP -> P NP
"""

PRETERMINALS = ("V", "VD", "N", "C", "Z", "R", "P")


def class_preterminals(word_class: str, word: str) -> tuple[str, ...]:
    if word_class == "verb":
        return ("VD",) if word in VERBS_WITH_DESTINATION else ("V",)
    return {"noun": ("N",), "color": ("C",), "size": ("Z",), "relation": ("R",), "preposition": ("P",)}[word_class]


def grammar_with(lexical_rules: list[str]) -> CFG:
    """The grammar plus `PRETERMINAL -> 'token'` rules for one sentence."""
    return CFG.fromstring(GRAMMAR_RULES + "\n".join(lexical_rules))


# ---------------------------------------------------------------------------------------------
# Sampling


def _sample_nb(rng: np.random.Generator, budget: int, heads) -> Node:
    """A noun with budget - 1 adjectives (at most a size and a colour): (small (yellow triangle))."""
    node = Node(str(rng.choice(heads)))
    if budget == 2:
        if rng.random() < 2 / 3:
            return Node(str(rng.choice(COLORS)), (node,))
        return Node(str(rng.choice(SIZES)), (node,))
    if budget == 3:
        return Node(str(rng.choice(SIZES)), (Node(str(rng.choice(COLORS)), (node,)),))
    return node


def _sample_np(rng: np.random.Generator, budget: int, heads=NOUNS) -> Node:
    """A noun phrase with exactly `budget` concepts whose head noun is one of `heads`. Relations
    nest only in the landmark, as the grammar has it."""
    if budget <= 2 or (budget == 3 and rng.random() < 0.5):
        return _sample_nb(rng, budget, heads)
    obj = int(rng.integers(1, min(3, budget - 2) + 1))
    return Node(str(rng.choice(RELATIONS)), (_sample_nb(rng, obj, heads), _sample_np(rng, budget - 1 - obj)))


def sample_sentence(rng: np.random.Generator, concepts: int, verb: str | None = None) -> Node:
    """One sentence with exactly `concepts` concepts (2 or more); its verb drawn uniformly
    unless given."""
    if concepts < 2:
        raise ValueError("concepts: a sentence has at least 2 (a verb and a noun)")
    if verb is not None and verb not in VERBS:
        raise ValueError(f"verb: {verb!r} is not a verb of the lexicon")
    fixed = verb
    for _ in range(100):
        verb = fixed or str(rng.choice(VERBS))
        heads = VERB_PATIENTS[verb]
        rest = concepts - 1
        if verb in VERBS_WITH_DESTINATION and rest >= 3 and rng.random() < 0.6:
            patient = int(rng.integers(1, rest - 2 + 1))
            tree = Node(verb, (_sample_np(rng, patient, heads),
                               Node(str(rng.choice(("towards", "away_from"))), (_sample_np(rng, rest - 1 - patient),))))
        else:
            tree = Node(verb, (_sample_np(rng, rest, heads),))
        if tree.concepts == concepts:
            return tree
    raise RuntimeError(f"could not sample a sentence of {concepts} concepts")


def sample_command(rng: np.random.Generator, concepts: int | tuple[int, int] = (2, 4), sentences: int = 1,
                   verbs: tuple[str, ...] | None = None) -> Node:
    """A command tree: `sentences` sentences, each with `concepts` concepts (a number, or a
    range); the sentences' verbs drawn uniformly, or given (one per sentence)."""
    lo, hi = (concepts, concepts) if isinstance(concepts, int) else concepts
    if verbs is not None and len(verbs) != sentences:
        raise ValueError(f"verbs: expected {sentences}, got {len(verbs)}")
    sents = tuple(sample_sentence(rng, int(rng.integers(lo, hi + 1)), verbs[k] if verbs else None)
                  for k in range(sentences))
    return sents[0] if len(sents) == 1 else Node("seq", sents)


# ---------------------------------------------------------------------------------------------
# Text


def np_text(node: Node) -> str:
    if node.word in RELATIONS:
        obj, landmark = node.children
        return np_text(obj) + " " + TEXT[node.word] + " " + np_text(landmark)
    words: list[str] = []
    while node.children:
        words.append(node.word)
        node = node.children[0]
    return "the " + " ".join(words + [node.word])


def sentence_text(node: Node) -> str:
    parts = [node.word, np_text(node.children[0])]
    if len(node.children) > 1:
        pp = node.children[1]
        parts += [TEXT[pp.word], np_text(pp.children[0])]
    return " ".join(parts)


def command_text(tree: Node, rng: np.random.Generator | None = None) -> str:
    """The command in words; sentences joined by ". then ", " and then " or ". "."""
    sents = [sentence_text(s) for s in tree.clauses]
    if len(sents) == 1:
        return sents[0]
    joins = [". then ", " and then ", ". "]
    out = sents[0]
    for s in sents[1:]:
        out += joins[int(rng.integers(len(joins)))] if rng is not None else ". then "
        out += s
    return out
