"""Mapping words outside the lexicon to lexicon words of a class, by WordNet.

Raw Wu-Palmer similarity over a word's first sense goes wrong in both directions ("pick up" lands
on leave, "huge" on yellow), so the method is more careful:

- each lexicon word has *anchor* senses: the WordNet senses it has in this world (grab is
  seize.v.01 / catch.v.04 / take.v.04 ..., not grab.v.04 "obtain illegally");
- a word is compared only within the class the grammar expects where it stands, and only through
  its senses of the right part of speech: verbs and nouns by path similarity in the hypernym graph;
  colours through the word's noun senses that are colours, accepted only as kinds of the anchor
  (crimson.n.01 is a kind of red.n.01, grey a sibling of black), or an adjective's synonyms' (golden: gold);
  sizes through the adjective clusters (huge.s.01 is similar to large.a.01, which is big);
- a verb is read through its senses that take an object (WordNet's verb frames), as a command's verb
  does; senses are weighted by their rank (WordNet lists frequent senses first), so a rare sense cannot
  outvote the common one;
- a phrasal verb, whose place in the verb hierarchy is often shallow, counts as close to an anchor
  when its gloss starts with the anchor's own verb ("pick up: take and lift upward"), since the
  gloss is WordNet's own paraphrase;
- a word that shares a synset with a lexicon word is that word's synonym in that sense, as WordNet
  itself says: the shared sense counts as one of the lexicon word's anchors (similarity 1 at its
  rank), and always as a match, so it wins over every neighbour's similarity from the same or a
  later sense ("contact" shares touch.v.05 "be in direct physical contact with" with touch; by
  path similarity it was grab). A neighbour through an earlier sense can still be closer after
  the rank weights: hold.v.02 "have in one's hands" (grab, one link) comes well before hold.v.14
  "support in a certain manner", which holds carry. See shared_senses;
- a best score under the class's threshold is no match: the caller reports the word, it never guesses.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass

from .lexicon import COLORS, NOUNS, SIZES, VERBS
from .wordnet import wordnet

#: Lowest score accepted as a match, per class (path similarity: 1 the same sense, 0.5 one link
#: apart, 0.33 two). A colour must also be a kind of the anchor (see _score_colour).
THRESHOLDS = {"verb": 0.3, "noun": 0.33, "color": 0.2, "size": 0.5}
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
        # Opening a cup here is taking its lid off, which uncovers it (uncover.v.01 "make visible").
        "open": ["open.v.01", "uncover.v.01"],
        "leave": ["leave.v.01", "exit.v.01"],
        "carry": ["transport.v.02", "carry.v.02"],
    },
    "noun": {
        "block": ["block.n.01", "cube.n.05", "box.n.01", "brick.n.01"],
        "cup": ["cup.n.01", "mug.n.04"],
        "ball": ["ball.n.01", "sphere.n.05"],
        "triangle": ["triangle.n.01"],
        "quadrilateral": ["quadrilateral.n.01"],
        # A house here is a small building that shelters: hut, hovel and tent are kinds of shelter.n.01.
        "house": ["house.n.01", "building.n.01", "shelter.n.01"],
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

#: WordNet's domains (its lexicographer files) in which a synset a word shares with a lexicon word
#: makes them synonyms here: the lexicon's verbs are motions and contacts, its nouns things and
#: shapes. Outside them a shared sense is another meaning of the word: carry shares hold.v.11
#: "contain or hold; have within" (verb.stative) with hold, and "hold the block" is no carrying.
SHARED_DOMAINS = {"verb": ("verb.motion", "verb.contact"), "noun": ("noun.artifact", "noun.shape")}


@dataclass(frozen=True)
class Match:
    word: str  #: the lexicon word
    score: float  #: in (0, 1]
    via: str  #: the WordNet sense that made the match, for the report


#: WordNet's verb frames with a thing as object ("Somebody ----s something", "... something PP").
TRANSITIVE_FRAMES = frozenset({8, 11, 14, 15, 16, 21, 31})


def _senses(word: str, pos: str):
    """The word's senses in rank order; a verb's, only those that take an object where it has
    any: a command's verb has one, and "slide" is skid.v.04 and slither.v.01 (no object) before
    slide.v.03 "move smoothly along a surface" (slide something), a kind of move.v.02 like push."""
    senses = wordnet().synsets(word, pos)
    if pos != "v":
        return senses
    def frames(s):
        own = [lemma.frame_ids() for lemma in s.lemmas() if lemma.name().lower() == word.lower()]
        return set(own[0] if own else s.frame_ids())
    transitive = [s for s in senses if frames(s) & TRANSITIVE_FRAMES]
    return transitive or senses


@functools.lru_cache(maxsize=None)
def _anchor(name: str):
    return wordnet().synset(name)


def _colour_nouns(word: str):
    wn = wordnet()
    colour = wn.synset("color.n.01")
    return [s for s in wn.synsets(word, "n") if colour in s.closure(lambda x: x.hypernyms())]


def _colour_senses(word: str):
    """(sense, rank) of the word's noun senses that are colours; for a word with none, the colour
    senses of the synonyms in its adjective senses about colour (golden is in aureate.s.02 "the
    color of gold" with gold, whose gold.n.03 is a yellow), ranked by the adjective sense they came
    through. Only senses whose gloss speaks of colour: "dark" is in black.s.03, but that is "evil".
    A word that is a colour adjective (a sense whose gloss speaks of colour: dark.a.02 "(used of
    color) having a dark hue") is also read through its adjective clusters, as sizes are: the
    satellites of its head senses (dark.a.01 holds black.s.06 "extremely dark")."""
    wn = wordnet()
    own = _colour_nouns(word)
    if own:
        return [(s, rank) for rank, s in enumerate(own)]
    out, seen = [], set()
    adjectives = wn.synsets(word, "a") + wn.synsets(word, "s")
    colour_word = any(_speaks_of_colour(adj) for adj in adjectives)
    for rank, adj in enumerate(adjectives):
        names = list(adj.lemma_names()) if _speaks_of_colour(adj) else []
        if colour_word and adj.pos() == "a":
            names += [n for sat in adj.similar_tos() for n in sat.lemma_names()]
        for lemma in names:
            if lemma == word:
                continue
            for s in _colour_nouns(lemma):
                if s not in seen:
                    seen.add(s)
                    out.append((s, rank))
    return out


def _score_colour(word: str, anchors) -> tuple[float, str, bool]:
    """A colour matches only its own kinds (crimson.n.01 is a red, tangerine.n.03 a reddish
    orange, so an orange): a sibling or a parent is a different colour (grey is not black), scored
    for the refusal's report but never accepted."""
    best, via, ok = 0.0, "", False
    for s, rank in _colour_senses(word):
        weight = 1.0 / (1.0 + RANK_DECAY * rank)
        up = set(s.closure(lambda x: x.hypernyms())) | {s}
        for a in anchors:
            sim = path_similarity(s, a) * weight
            kind = a in up
            if (kind, sim) > (ok, best):
                best, via, ok = sim, s.name(), kind
    return best, via, ok


def _gloss_head(definition: str) -> str:
    m = re.match(r"\s*(?:to\s+)?([a-z]+)", definition)
    return m.group(1) if m else ""


@functools.lru_cache(maxsize=None)
def _ancestors(s, simulate_root: bool) -> dict:
    """NLTK's own distances from a sense to its hypernyms, kept: the index scores thousands of
    words against the same anchors, and NLTK recomputes both sides at every comparison."""
    return s._shortest_hypernym_paths(simulate_root)


def path_similarity(s, a) -> float:
    """Synset.path_similarity (NLTK's, with its simulated root for verbs), from kept distances."""
    if s == a:
        return 1.0
    # Synset._needs_root: every part of speech but WordNet 3.0's nouns (it rereads the data file's
    # header at every call to learn the version, which is most of a path similarity's time).
    simulate = s.pos() != "n" or a.pos() != "n"
    ds, da = _ancestors(s, simulate), _ancestors(a, simulate)
    d = min((d1 + da[x] for x, d1 in ds.items() if x in da), default=None)
    return 0.0 if d is None or d < 0 else 1.0 / (d + 1)


def _speaks_of_colour(s) -> bool:
    """A colour sense: a noun that is a kind of colour, or an adjective whose gloss says colour
    (black.s.03, which holds dark, is "evil": no colour)."""
    if s.pos() == "n":
        return _anchor("color.n.01") in s.closure(lambda x: x.hypernyms())
    return bool(re.search(r"\bcolou?r", s.definition()))


def _is_size(s) -> bool:
    """A size sense: an anchor of big or small, or in one's adjective cluster (big.s.04 "conspicuous
    in importance" holds big and prominent: no size)."""
    anchors = [_anchor(n) for names in ANCHORS["size"].values() for n in names]
    return any(a in [s] + s.similar_tos() for a in anchors)


def _class_senses(word: str, word_class: str) -> list:
    """The word's senses as the class reads them, in rank order: a verb's that take an object, a
    noun's, a colour's noun and adjective senses that are colours, a size's adjective senses."""
    wn = wordnet()
    if word_class in _POS:
        return _senses(word, _POS[word_class])
    adjectives = wn.synsets(word, "a") + wn.synsets(word, "s")
    if word_class == "color":
        return [s for s in wn.synsets(word, "n") + adjectives if _speaks_of_colour(s)]
    return [s for s in adjectives if _is_size(s)]


def shared_senses(word: str, word_class: str) -> dict[str, tuple[int, str]]:
    """{lexicon word: (rank, sense)} for each lexicon word of the class that `word` is a synonym of
    in WordNet: its earliest sense (as the class reads it) that holds the lexicon word itself, in the
    class's domains (SHARED_DOMAINS), or is one of its anchors (the senses it has in this world)."""
    out: dict[str, tuple[int, str]] = {}
    for rank, s in enumerate(_class_senses(word, word_class)):
        lemmas = {name.lower() for name in s.lemma_names()}
        in_domain = word_class not in SHARED_DOMAINS or s.lexname() in SHARED_DOMAINS[word_class]
        for lex, names in ANCHORS[word_class].items():
            if lex not in out and (s.name() in names or (in_domain and lex in lemmas)):
                out[lex] = (rank, s.name())
    return out


def _score_graph(senses, anchors) -> tuple[float, str]:
    best, via = 0.0, ""
    for rank, s in enumerate(senses):
        weight = 1.0 / (1.0 + RANK_DECAY * rank)
        for a in anchors:
            sim = path_similarity(s, a)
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


def scores(word: str, word_class: str) -> list[tuple[float, str, str, bool]]:
    """(score, WordNet sense, lexicon word, accepted) for every lexicon word of `word_class`, the
    closest first (ties in lexicon order). `word` uses underscores for multi-word expressions.
    A lexicon word `word` shares a synset with (shared_senses) is accepted, scored as a sense equal
    to an anchor is (1, weighted by the shared sense's rank) where that is above its similarity."""
    if word_class not in ANCHORS:
        return []
    shared = shared_senses(word, word_class)
    out = []
    for lex, names in ANCHORS[word_class].items():
        anchors = [_anchor(n) for n in names]
        if word_class == "size":
            score, via = _score_size(word, anchors)
            ok = score >= THRESHOLDS["size"]
        elif word_class == "color":
            score, via, kind = _score_colour(word, anchors)
            ok = kind and score >= THRESHOLDS["color"]
        else:
            senses = _senses(word, _POS[word_class])
            score, via = _score_graph(senses, anchors)
            if word_class == "verb" and "_" in word and score < GLOSS_SCORE:
                for rank, s in enumerate(senses[:3]):
                    if _gloss_head(s.definition()) in GLOSS_VERBS[lex]:
                        score, via = GLOSS_SCORE / (1.0 + RANK_DECAY * rank), s.name()
                        break
            ok = score >= THRESHOLDS[word_class]
        if lex in shared:
            rank, sense = shared[lex]
            same = 1.0 / (1.0 + RANK_DECAY * rank)
            if same >= score:
                score, via = same, sense
            ok = True
        out.append((round(score, 3), via, lex, ok))
    order = {w: i for i, w in enumerate(ANCHORS[word_class])}
    out.sort(key=lambda t: (-t[3], -t[0], order[t[2]]))
    return out


def synonyms(word: str, word_class: str) -> list[tuple[float, str, str]]:
    """(score, sense, lexicon word) of every lexicon word of the class `word` shares a synset with,
    in the order scores ranks them: the first is the match, the others what the grammar may take
    where the first does not fit ("take the ball to the house": grab, whose take.v.04 comes first,
    has no destination; carry shares carry.v.02 with take)."""
    shared = shared_senses(word, word_class)
    return [(score, via, lex) for score, via, lex, _ in scores(word, word_class) if lex in shared]


@functools.lru_cache(maxsize=4096)
def best_match(word: str, word_class: str) -> Match | None:
    """The lexicon word of `word_class` closest to `word` by WordNet, or None if none is close
    enough. Reads WordNet: the parser asks the index (language/index.py) built from it instead."""
    ranked = scores(word, word_class)
    if not ranked or not ranked[0][3]:
        return None
    score, via, lex, _ = ranked[0]
    return Match(lex, score, via)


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


__all__ = ["Match", "best_match", "is_motion_verb", "is_phrasal_verb", "scores", "shared_senses", "synonyms",
           "SHARED_DOMAINS", "THRESHOLDS", "VERBS", "NOUNS", "SIZES"]
