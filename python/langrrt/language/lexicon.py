"""The command lexicon (DESIGN §3): 35 entries, each one component network, and their spellings.

The words are the C++ core's (cpp/language/command.cpp, whose nouns, colours and sizes are the
world's shapes, colours and sizes): the grammar the core checks trees against and the one the
parser and generator write are one list."""

from __future__ import annotations

from .. import _core
from ..shapes import SHAPE_TABLE

_WORDS: dict[str, tuple[str, ...]] = _core.vocabulary()
VERBS = _WORDS["verb"]
NOUNS = _WORDS["noun"]
COLORS = _WORDS["color"]
SIZES = _WORDS["size"]
RELATIONS = _WORDS["relation"]
PREPOSITIONS = _WORDS["preposition"]

#: Verbs that take a prepositional phrase (a destination) besides their patient.
VERBS_WITH_DESTINATION = ("push", "carry")
#: Which head nouns each verb can take in a sensible command (what the generator samples): what
#: the world lets the robot grasp or push.
GRASPABLE = tuple(n for n in NOUNS if SHAPE_TABLE[n]["graspable"])
PUSHABLE = tuple(n for n in NOUNS if SHAPE_TABLE[n]["pushable"])
VERB_PATIENTS = {"push": PUSHABLE, "grab": GRASPABLE, "carry": GRASPABLE, "open": ("cup",),
                 "approach": NOUNS, "touch": NOUNS, "leave": NOUNS}

#: How a relation or preposition is written in generated text.
TEXT = {"left_of": "left of", "right_of": "right of", "top_of": "on top of", "bottom_of": "at the bottom of",
        "on_the_left_of": "on the left of", "on_the_right_of": "on the right of", "near": "near",
        "above": "above", "below": "below", "towards": "towards", "away_from": "away from"}

#: British words and spellings, read as the American ones WordNet (3.0, American) lists: "grey" is
#: WordNet's gray, a British trolley its handcart (WordNet's trolley is a streetcar).
BRITISH = {"colour": "color", "colours": "colors", "coloured": "colored", "grey": "gray", "greyish": "grayish",
           "trolley": "handcart", "trolleys": "handcarts"}

#: The word classes, in the order ties between WordNet matches are broken.
CLASSES = {"verb": VERBS, "noun": NOUNS, "color": COLORS, "size": SIZES, "relation": RELATIONS,
           "preposition": PREPOSITIONS}
LEXICON = frozenset(w for words in CLASSES.values() for w in words)
assert len(LEXICON) == 35


def word_class(word: str) -> str:
    for name, words in CLASSES.items():
        if word in words:
            return name
    raise KeyError(word)
