"""Rewording commands the way people reword them (the paper's user study, Table IV).

The procedure, separate from the generator's templates (grammar.command_text): each command tree
is written out again by its own realiser, every choice drawn from one seeded generator:

- **verbs** as people say them, mostly outside the lexicon: multi-word verbs ("pick up", "go to",
  "move away from"), synonyms ("seize", "shove", "bring"), the lexicon word now and then;
- **nouns, colours, sizes** through synonyms outside the lexicon ("sphere", "mug", "wagon",
  "crimson", "large", "tiny"), the lexicon word about half the time;
- **relations** in other words ("to the left of", "under", "next to") and, a third of the time, as
  a relative clause ("the ball that is left of the cart", "the cup which is near the house");
- **articles** dropped a fifth of the time ("grab red ball");
- **politeness and filler** before or after ("please", "could you", "now", ", thanks");
- **sentences** joined in several ways (", then", " and after that", ". next,").

Nothing here reads the parser: the words are what a person might write, and whether the parser
gets them back is what the experiment measures (`langrrt eval --experiment paraphrases` reports
the parse accuracy beside the success rates).
"""

from __future__ import annotations

import numpy as np

from .lexicon import RELATIONS
from .tree import Node

VERB_WORDS = {
    "approach": ["go to", "move to", "head to", "go over to", "drive to", "approach", "get close to"],
    "touch": ["touch", "bump", "make contact with", "touch", "reach out and touch", "poke"],
    "leave": ["move away from", "go away from", "back away from", "leave", "get far from", "depart from"],
    "push": ["push", "shove", "nudge", "push", "slide", "press"],
    "carry": ["carry", "bring", "transport", "haul", "carry", "lug"],
    "grab": ["pick up", "grab", "seize", "grasp", "take", "lift", "grip"],
    "open": ["open", "uncover", "open up", "open", "take the lid off"],
}
NOUN_WORDS = {
    "ball": ["ball", "sphere", "orb", "globe"], "block": ["block", "cube", "brick", "box"],
    "cup": ["cup", "mug", "beaker"], "house": ["house", "hut", "building", "home"],
    "cart": ["cart", "wagon", "trolley"], "triangle": ["triangle"],
    "quadrilateral": ["quadrilateral", "quadrangle"],
}
COLOR_WORDS = {
    "red": ["red", "crimson", "scarlet"], "green": ["green", "emerald"], "blue": ["blue", "azure", "navy"],
    "pink": ["pink", "rose"], "yellow": ["yellow", "golden"], "black": ["black", "dark"],
    "purple": ["purple", "violet", "lavender"], "orange": ["orange", "tangerine"],
}
SIZE_WORDS = {"big": ["big", "large", "huge", "giant"], "small": ["small", "little", "tiny", "miniature"]}
RELATION_WORDS = {
    "left_of": ["left of", "to the left of"], "on_the_left_of": ["on the left of", "to the left of"],
    "right_of": ["right of", "to the right of"], "on_the_right_of": ["on the right of", "to the right of"],
    "above": ["above", "over"], "below": ["below", "under", "beneath", "underneath"],
    "top_of": ["on top of", "at the top of"], "bottom_of": ["at the bottom of"],
    "near": ["near", "next to", "close to", "by", "beside"],
}
PREPOSITION_WORDS = {"towards": ["towards", "toward", "in the direction of"], "away_from": ["away from"]}
PREFIXES = ["", "", "", "please ", "could you ", "can you ", "now ", "i want you to ", "go ahead and "]
SUFFIXES = ["", "", "", "", " please", ", please", " now", ", thanks"]
JOINS = [", then ", " and then ", ". then ", ", and after that ", ". next, ", " and "]


def _pick(rng: np.random.Generator, options: list[str]) -> str:
    return options[int(rng.integers(len(options)))]


def _np(rng: np.random.Generator, node: Node, article: bool) -> str:
    if node.word in RELATIONS:
        obj, landmark = node.children
        rel = _pick(rng, RELATION_WORDS[node.word])
        head = _np(rng, obj, article)
        if rng.random() < 1 / 3:
            rel = _pick(rng, ["that is ", "which is ", "that's "]) + rel
        return f"{head} {rel} {_np(rng, landmark, article)}"
    words = []
    while node.children:
        table = COLOR_WORDS if node.word in COLOR_WORDS else SIZE_WORDS
        words.append(_pick(rng, table[node.word]) if rng.random() < 0.5 else node.word)
        node = node.children[0]
    words.append(_pick(rng, NOUN_WORDS[node.word]) if rng.random() < 0.5 else node.word)
    return ("the " if article else "") + " ".join(words)


def _sentence(rng: np.random.Generator, clause: Node, article: bool) -> str:
    parts = [_pick(rng, VERB_WORDS[clause.word]), _np(rng, clause.children[0], article)]
    if len(clause.children) > 1:
        pp = clause.children[1]
        parts += [_pick(rng, PREPOSITION_WORDS[pp.word]), _np(rng, pp.children[0], article)]
    return " ".join(parts)


def paraphrase(tree: Node, rng: np.random.Generator) -> str:
    """One rewording of the command `tree`, as a person might type it."""
    article = rng.random() >= 0.2
    sentences = [_sentence(rng, c, article) for c in tree.clauses]
    text = sentences[0]
    for s in sentences[1:]:
        text += _pick(rng, JOINS) + s
    return _pick(rng, PREFIXES) + text + _pick(rng, SUFFIXES)


__all__ = ["paraphrase"]
