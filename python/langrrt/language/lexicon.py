"""The command lexicon (DESIGN §3): 35 entries, each one component network, and their spellings."""

from __future__ import annotations

VERBS = ("push", "grab", "approach", "touch", "open", "leave", "carry")
NOUNS = ("block", "cup", "ball", "triangle", "quadrilateral", "house", "cart")
COLORS = ("red", "green", "blue", "pink", "yellow", "black", "purple", "orange")
SIZES = ("big", "small")
RELATIONS = ("left_of", "right_of", "top_of", "bottom_of", "on_the_left_of", "on_the_right_of",
             "near", "above", "below")
PREPOSITIONS = ("towards", "away_from")

#: Verbs that take a prepositional phrase (a destination) besides their patient.
VERBS_WITH_DESTINATION = ("push", "carry")
#: Which head nouns each verb can take in a sensible command (what the generator samples).
GRASPABLE = ("block", "cup", "ball", "triangle", "quadrilateral")
PUSHABLE = ("block", "cup", "ball", "triangle", "quadrilateral", "cart")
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
