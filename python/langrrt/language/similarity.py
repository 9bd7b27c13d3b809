"""Mapping words outside the lexicon to lexicon words of a class, by WordNet.

Raw Wu-Palmer similarity over a word's first sense goes wrong in both directions ("pick up" lands
on leave, "huge" on yellow), so the method is more careful:

- each lexicon word has *anchor* senses: the WordNet senses it has in this world (grab is
  seize.v.01 / catch.v.04 / take.v.04 ..., not grab.v.04 "obtain illegally");
- a word is compared only within the class the grammar expects where it stands, and only through
  its senses of the right part of speech: verbs and nouns by path similarity in the hypernym graph;
  colours through the word's noun senses that are colours (crimson.n.01 is a kind of red.n.01);
  sizes through the adjective clusters (huge.s.01 is similar to large.a.01, which is big);
- senses are weighted by their rank (WordNet lists frequent senses first), so a rare sense cannot
  outvote the common one;
- a phrasal verb, whose place in the verb hierarchy is often shallow, counts as close to an anchor
  when its gloss starts with the anchor's own verb ("pick up: take and lift upward"), since the
  gloss is WordNet's own paraphrase;
- a best score under the class's threshold is no match: the caller reports the word, it never guesses.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass

from .lexicon import COLORS, NOUNS, SIZES, VERBS
from .wordnet import wordnet

#: Lowest score accepted as a match, per class (path similarity: 1 the same sense, 0.5 one link
#: apart, 0.33 two). Colours need a direct link: two links reach a sibling (grey is not black).
THRESHOLDS = {"verb": 0.3, "noun": 0.33, "color": 0.4, "size": 0.5}
#: Weight of the k-th sense (0-based) of a word: 1 / (1 + RANK_DECAY * k).
RANK_DECAY = 0.15
#: Score of a phrasal verb's sense whose gloss begins with one of the anchor's verbs.
GLOSS_SCORE = 0.6

ANCHORS = {
    "verb": {
        "push": ["push.v.01", "press.v.01"],
        "grab": ["seize.v.01", "catch.v.04", "grab.v.03", "grasp.v.01", "take.v.04", "pick_up.v.01"],
        "approach": ["approach.v.01"],
        "touch": ["touch.v.01"],
        "open": ["open.v.01"],
        "leave": ["leave.v.01", "exit.v.01"],
        "carry": ["transport.v.02", "carry.v.02"],
    },
    "noun": {
        "block": ["block.n.01", "cube.n.05", "box.n.01", "brick.n.01"],
        "cup": ["cup.n.01", "mug.n.04"],
        "ball": ["ball.n.01", "sphere.n.05"],
        "triangle": ["triangle.n.01"],
        "quadrilateral": ["quadrilateral.n.01"],
        "house": ["house.n.01", "building.n.01"],
        "cart": ["cart.n.01", "handcart.n.01", "wagon.n.01"],
    },
    "color": {c: [f"{c}.n.01"] for c in COLORS if c != "orange"} | {"orange": ["orange.n.02"]},
    "size": {"big": ["large.a.01", "big.a.01"], "small": ["small.a.01", "little.a.01"]},
}

#: Verbs whose appearance at the start of a gloss ties it to an anchor.
GLOSS_VERBS = {
    "push": ("push", "shove", "press", "thrust"),
    "grab": ("take", "seize", "grasp", "grab", "catch", "grip", "clutch"),
    "approach": ("approach", "near"),
    "touch": ("touch", "contact"),
    "open": ("open", "uncover", "unseal"),
    "leave": ("leave", "depart", "exit"),
    "carry": ("carry", "transport", "bring", "convey"),
}

_POS = {"verb": "v", "noun": "n"}


@dataclass(frozen=True)
class Match:
    word: str  #: the lexicon word
    score: float  #: in (0, 1]
    via: str  #: the WordNet sense that made the match, for the report


def _senses(word: str, pos: str):
    return wordnet().synsets(word, pos)


@functools.lru_cache(maxsize=None)
def _anchor(name: str):
    return wordnet().synset(name)


def _colour_senses(word: str):
    """The word's noun senses that are colours, in rank order."""
    wn = wordnet()
    colour = wn.synset("color.n.01")
    out = []
    for s in wn.synsets(word, "n"):
        if colour in s.closure(lambda x: x.hypernyms()):
            out.append(s)
    return out


def _gloss_head(definition: str) -> str:
    m = re.match(r"\s*(?:to\s+)?([a-z]+)", definition)
    return m.group(1) if m else ""


def _score_graph(senses, anchors) -> tuple[float, str]:
    best, via = 0.0, ""
    for rank, s in enumerate(senses):
        weight = 1.0 / (1.0 + RANK_DECAY * rank)
        for a in anchors:
            sim = 1.0 if s == a else (s.path_similarity(a) or 0.0)
            if sim * weight > best:
                best, via = sim * weight, s.name()
    return best, via


def _score_size(word: str, anchors) -> tuple[float, str]:
    wn = wordnet()
    best, via = 0.0, ""
    senses = wn.synsets(word, "a") + wn.synsets(word, "s")
    for rank, s in enumerate(senses):
        weight = 1.0 / (1.0 + RANK_DECAY * rank)
        heads = [s] + s.similar_tos()
        for a in anchors:
            if a in heads:
                sim = 1.0 if a == s else 0.9
                if sim * weight > best:
                    best, via = sim * weight, s.name()
    return best, via


@functools.lru_cache(maxsize=4096)
def best_match(word: str, word_class: str) -> Match | None:
    """The lexicon word of `word_class` closest to `word` by WordNet, or None if none is close
    enough. `word` uses underscores for multi-word expressions (pick_up)."""
    if word_class not in ANCHORS:
        return None
    scores = []
    for lex, names in ANCHORS[word_class].items():
        anchors = [_anchor(n) for n in names]
        if word_class == "size":
            score, via = _score_size(word, anchors)
        elif word_class == "color":
            score, via = _score_graph(_colour_senses(word), anchors)
        else:
            senses = _senses(word, _POS[word_class])
            score, via = _score_graph(senses, anchors)
            if word_class == "verb" and "_" in word and score < GLOSS_SCORE:
                for rank, s in enumerate(senses[:3]):
                    if _gloss_head(s.definition()) in GLOSS_VERBS[lex]:
                        score, via = GLOSS_SCORE / (1.0 + RANK_DECAY * rank), s.name()
                        break
        scores.append((score, via, lex))
    order = {w: i for i, w in enumerate(list(ANCHORS[word_class]))}
    scores.sort(key=lambda t: (-t[0], order[t[2]]))
    score, via, lex = scores[0]
    if score < THRESHOLDS[word_class]:
        return None
    return Match(lex, round(score, 3), via)


def is_motion_verb(word: str) -> bool:
    """Whether one of the word's first verb senses is a change of location (travel.v.01)."""
    wn = wordnet()
    travel = wn.synset("travel.v.01")
    for s in wn.synsets(word, "v")[:3]:
        if s == travel or travel in s.closure(lambda x: x.hypernyms()):
            return True
    return False


def is_phrasal_verb(words: tuple[str, ...]) -> bool:
    """Whether WordNet knows the words joined by underscores as a verb (pick_up, take_hold_of)."""
    return bool(wordnet().synsets("_".join(words), "v"))


__all__ = ["Match", "best_match", "is_motion_verb", "is_phrasal_verb", "THRESHOLDS", "VERBS", "NOUNS", "SIZES"]
