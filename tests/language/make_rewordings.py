"""Writes tests/language/rewordings.jsonl: rewordings of commands with their gold trees, kept
apart from the paraphrase experiment's realiser (python/langrrt/language/paraphrase.py), whose
word lists this file neither reads nor copies, so neither can be tuned to the other.

Two parts: by rule, trees sampled from the grammar and written out by the realisers below, one
per category of the language issue (relative clauses, relation phrasings, articles and
demonstratives, politeness and filler, sentence joins, plurals, British spellings, synonyms); and
by hand, commands as people type them. Each line: text, gold tree, source (rule / hand), category.

Run from the repository root: .venv/bin/python tests/language/make_rewordings.py
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from langrrt.io import write_atomic
from langrrt.language.grammar import sample_command
from langrrt.language.lexicon import RELATIONS

OUT = Path(__file__).with_name("rewordings.jsonl")
PER_CATEGORY = 32

# The words of this test set (chosen here, by hand; not the paraphrase realiser's).
VERBS = {"push": ["push", "shove", "nudge", "push"], "grab": ["grab", "pick up", "seize", "grasp", "snatch"],
         "approach": ["approach", "go to", "move to", "walk to", "head towards"],
         "touch": ["touch", "touch", "hit"], "open": ["open", "open up", "take the lid off", "unseal"],
         "leave": ["leave", "move away from", "go away from", "walk away from", "depart from", "exit"],
         "carry": ["carry", "transport", "bring", "tote"]}
NOUNS = {"block": ["block", "cube", "brick"], "cup": ["cup", "mug"], "ball": ["ball", "sphere", "marble"],
         "triangle": ["triangle"], "quadrilateral": ["quadrilateral", "parallelogram"],
         "house": ["house", "building", "cottage", "hut"], "cart": ["cart", "wagon", "barrow"]}
COLORS = {"red": ["red", "scarlet", "ruby"], "green": ["green", "emerald"], "blue": ["blue", "azure", "navy"],
          "pink": ["pink", "rose"], "yellow": ["yellow", "amber", "gold"], "black": ["black", "ebony"],
          "purple": ["purple", "violet", "lilac"], "orange": ["orange"]}
SIZES = {"big": ["big", "large", "huge", "enormous"], "small": ["small", "little", "tiny", "miniature"]}
RELATIONS_AS = {"left_of": ["left of", "to the left of"], "right_of": ["right of", "to the right of"],
                "on_the_left_of": ["on the left of", "on the left side of"],
                "on_the_right_of": ["on the right of", "on the right side of"],
                "top_of": ["on top of", "at the top of"], "bottom_of": ["at the bottom of"],
                "near": ["near", "next to", "beside", "close to", "by"], "above": ["above", "over"],
                "below": ["below", "under", "beneath", "underneath"]}
PREPS = {"towards": ["towards", "toward", "to"], "away_from": ["away from"]}


def pick(rng, options):
    return options[int(rng.integers(len(options)))]


class Realiser:
    """Writes a tree in words; each category overrides one choice."""

    def __init__(self, rng):
        self.rng = rng

    def verb(self, w):
        return w

    def noun(self, w):
        return w

    def adjective(self, w):
        return w

    def relation(self, w):
        return {"left_of": "left of", "right_of": "right of", "top_of": "on top of",
                "bottom_of": "at the bottom of", "on_the_left_of": "on the left of",
                "on_the_right_of": "on the right of"}.get(w, w)

    def article(self):
        return "the "

    def nb(self, node):
        words = []
        while node.children:
            words.append(self.adjective(node.word))
            node = node.children[0]
        return self.article() + " ".join(words + [self.noun(node.word)])

    def np(self, node):
        if node.word in RELATIONS:
            obj, landmark = node.children
            return f"{self.np(obj)} {self.relation(node.word)} {self.np(landmark)}"
        return self.nb(node)

    def sentence(self, s):
        text = f"{self.verb(s.word)} {self.np(s.children[0])}"
        if len(s.children) > 1:
            pp = s.children[1]
            text += f" {pick(self.rng, PREPS[pp.word])} {self.np(pp.children[0])}"
        return text

    def join(self):
        return ". then "

    def command(self, tree):
        parts = [self.sentence(s) for s in tree.clauses]
        text = parts[0]
        for p in parts[1:]:
            text += self.join() + p
        return text


class Synonyms(Realiser):
    def verb(self, w):
        return pick(self.rng, VERBS[w])

    def noun(self, w):
        return pick(self.rng, NOUNS[w])

    def adjective(self, w):
        return pick(self.rng, COLORS.get(w) or SIZES[w])


class Relations(Realiser):
    def relation(self, w):
        return pick(self.rng, RELATIONS_AS[w])


class RelativeClauses(Relations):
    def np(self, node):
        if node.word in RELATIONS:
            obj, landmark = node.children
            rel = pick(self.rng, ["that is", "which is", "that's", "which is located", "that sits"])
            return f"{self.np(obj)} {rel} {self.relation(node.word)} {self.np(landmark)}"
        return self.nb(node)

    def nb(self, node):
        # An adjective said after the noun: "the ball that is red".
        if node.children and not node.children[0].children and self.rng.random() < 0.5:
            return f"the {node.children[0].word} {pick(self.rng, ['that is', 'which is'])} {node.word}"
        return super().nb(node)


class Articles(Realiser):
    def article(self):
        return pick(self.rng, ["the ", "a ", "that ", "this ", "", "the "])


class Politeness(Synonyms):
    def command(self, tree):
        before = pick(self.rng, ["could you please ", "please ", "now ", "would you ", "can you please ",
                                 "i'd like you to ", "kindly ", "robot, ", "ok, now ", "go ahead and "])
        after = pick(self.rng, ["", " please", ", thank you", " now", ", thanks"])
        return before + super().command(tree) + after


class Joins(Synonyms):
    def join(self):
        return pick(self.rng, [" and then ", ", then ", ". then ", ", and after that ", " and ", ". afterwards, ",
                               ". next, ", ", and then "])


class Plurals(Realiser):
    def noun(self, w):
        return {"block": "blocks", "cup": "cups", "ball": "balls", "triangle": "triangles",
                "quadrilateral": "quadrilaterals", "house": "houses", "cart": "carts"}[w]


class British(Realiser):
    def noun(self, w):
        return "trolley" if w == "cart" else w

    def nb(self, node):
        if node.children and node.word in COLORS and not node.children[0].children:
            form = pick(self.rng, ["{c} coloured {n}", "{c}-coloured {n}", "{n} whose colour is {c}"])
            return "the " + form.format(c=node.word, n=self.noun(node.children[0].word))
        return super().nb(node)


CATEGORIES = {"synonyms": (Synonyms, 1), "relations": (Relations, 1), "relative clauses": (RelativeClauses, 1),
              "articles and demonstratives": (Articles, 1), "politeness and filler": (Politeness, 1),
              "sentence joins": (Joins, 2), "plurals": (Plurals, 1), "british": (British, 1)}

# By hand: (text, gold tree, category).
BY_HAND = [
    ("could you please pick up the red ball", "(grab (red ball))", "politeness and filler"),
    ("Please, grab the small blue cube.", "(grab (small (blue block)))", "politeness and filler"),
    ("now push the box towards the house", "(push block (towards house))", "politeness and filler"),
    ("go ahead and touch the green triangle", "(touch (green triangle))", "politeness and filler"),
    ("I'd like you to open the yellow cup", "(open (yellow cup))", "politeness and filler"),
    ("would you kindly approach the cart", "(approach cart)", "politeness and filler"),
    ("robot, leave the big house now", "(leave (big house))", "politeness and filler"),
    ("ok, grab the ball", "(grab ball)", "politeness and filler"),
    ("just touch the triangle please", "(touch triangle)", "politeness and filler"),
    ("can you please carry the cup towards the cart", "(carry cup (towards cart))", "politeness and filler"),
    ("grab the ball that is red", "(grab (red ball))", "relative clauses"),
    ("touch the cup which is left of the house", "(touch (left_of cup house))", "relative clauses"),
    ("approach the block that's near the cart", "(approach (near block cart))", "relative clauses"),
    ("push the triangle which is big", "(push (big triangle))", "relative clauses"),
    ("pick up the small ball that is blue", "(grab (small (blue ball)))", "relative clauses"),
    ("leave the house which is to the right of the cart", "(leave (right_of house cart))", "relative clauses"),
    ("grab the cup that is sitting on top of the block", "(grab (top_of cup block))", "relative clauses"),
    ("open the cup which lies next to the ball", "(open (near cup ball))", "relative clauses"),
    ("touch the ball located under the triangle", "(touch (below ball triangle))", "relative clauses"),
    ("approach the cart that is black", "(approach (black cart))", "relative clauses"),
    ("grab the ball to the left of the cup", "(grab (left_of ball cup))", "relations"),
    ("touch the block on the left of the house", "(touch (on_the_left_of block house))", "relations"),
    ("approach the cup next to the triangle", "(approach (near cup triangle))", "relations"),
    ("grab the ball in front of the house", "(grab (near ball house))", "relations"),
    ("push the cart to the right of the ball", "(push (right_of cart ball))", "relations"),
    ("touch the triangle on the right side of the cart", "(touch (on_the_right_of triangle cart))", "relations"),
    ("leave the block close to the cup", "(leave (near block cup))", "relations"),
    ("grab the cup beneath the ball", "(grab (below cup ball))", "relations"),
    ("approach the house over the block", "(approach (above house block))", "relations"),
    ("grab the ball beside the red cart", "(grab (near ball (red cart)))", "relations"),
    ("grab a ball", "(grab ball)", "articles and demonstratives"),
    ("touch that triangle", "(touch triangle)", "articles and demonstratives"),
    ("push this block towards that house", "(push block (towards house))", "articles and demonstratives"),
    ("approach an orange cup", "(approach (orange cup))", "articles and demonstratives"),
    ("grab red ball", "(grab (red ball))", "articles and demonstratives"),
    ("leave that big cart", "(leave (big cart))", "articles and demonstratives"),
    ("approach the cup and then leave the cart", "(seq (approach cup) (leave cart))", "sentence joins"),
    ("grab the ball, then touch the house", "(seq (grab ball) (touch house))", "sentence joins"),
    ("touch the block. then approach the triangle", "(seq (touch block) (approach triangle))", "sentence joins"),
    ("first grab the cup and then push the cart", "(seq (grab cup) (push cart))", "sentence joins"),
    ("open the cup, and after that leave the house", "(seq (open cup) (leave house))", "sentence joins"),
    ("go to the ball and then go away from the ball", "(seq (approach ball) (leave ball))", "sentence joins"),
    ("grab the block. next, touch the cart. finally, leave the house",
     "(seq (grab block) (touch cart) (leave house))", "sentence joins"),
    ("push the cube, then grab the sphere", "(seq (push block) (grab ball))", "sentence joins"),
    ("grab the balls", "(grab ball)", "plurals"),
    ("touch the red blocks", "(touch (red block))", "plurals"),
    ("approach the houses near the cart", "(approach (near house cart))", "plurals"),
    ("push the cubes towards the house", "(push block (towards house))", "plurals"),
    ("grab the ball near the cups", "(grab (near ball cup))", "plurals"),
    ("touch the red coloured ball", "(touch (red ball))", "british"),
    ("grab the ball whose colour is blue", "(grab (blue ball))", "british"),
    ("push the trolley towards the house", "(push cart (towards house))", "british"),
    ("approach the green-coloured cup", "(approach (green cup))", "british"),
    ("grab the red-colored block", "(grab (red block))", "british"),
    ("shove the crimson cube near the huge building", "(push (near (red block) (big house)))", "synonyms"),
    ("seize the tiny azure sphere", "(grab (small (blue ball)))", "synonyms"),
    ("grasp the mug", "(grab cup)", "synonyms"),
    ("lug the brick toward the cottage", "(carry block (towards house))", "synonyms"),
    ("go to the large wagon", "(approach (big cart))", "synonyms"),
    ("move away from the enormous hut", "(leave (big house))", "synonyms"),
    ("haul the sphere towards the cube", "(carry ball (towards block))", "synonyms"),
    ("touch the scarlet parallelogram", "(touch (red quadrilateral))", "synonyms"),
    ("unseal the violet cup", "(open (purple cup))", "synonyms"),
    ("reach out and touch the ball", "(touch ball)", "synonyms"),
    ("walk to the golden block", "(approach (yellow block))", "synonyms"),
    ("transport the marble away from the barrow", "(carry ball (away_from cart))", "synonyms"),
    ("slide the block towards the house", "(push block (towards house))", "synonyms"),
    ("take the lid off the cup", "(open cup)", "synonyms"),
    ("uncover the pink cup", "(open (pink cup))", "synonyms"),
    ("head towards the little tangerine ball", "(approach (small (orange ball)))", "synonyms"),
    # Written after the rest had been scored, without trying them first.
    ("poke the ball", "(touch ball)", "synonyms"),
    ("approach the dark cup", "(approach (black cup))", "synonyms"),
    ("tap the little box", "(touch (small block))", "synonyms"),
    ("drive up to the cart", "(approach cart)", "synonyms"),
    ("get away from the mug", "(leave cup)", "synonyms"),
    ("pick the ball up", "(grab ball)", "word order"),
    ("the red ball, grab it", "(grab (red ball))", "word order"),
    ("grab the cup and push it towards the house", "(seq (grab cup) (push cup (towards house)))", "pronouns"),
    ("could you bring the block over to the house", "(carry block (towards house))", "synonyms"),
    ("go near the triangle", "(approach triangle)", "synonyms"),
    ("take hold of the blue ball", "(grab (blue ball))", "synonyms"),
    ("roll the ball towards the cart", "(push ball (towards cart))", "synonyms"),
]


def rows() -> list[dict]:
    out = []
    for k, (name, (cls, sentences)) in enumerate(CATEGORIES.items()):
        rng = np.random.default_rng([33, k])
        seen = set()
        while sum(r["category"] == name for r in out) < PER_CATEGORY:
            tree = sample_command(rng, (2, 6), sentences)
            text = cls(rng).command(tree)
            if text in seen:
                continue
            seen.add(text)
            out.append({"text": text, "tree": str(tree), "source": "rule", "category": name})
    return out + [{"text": t, "tree": g, "source": "hand", "category": c} for t, g, c in BY_HAND]


def text(rows_: list[dict]) -> str:
    return "".join(json.dumps(r) + "\n" for r in rows_)


def main() -> None:
    data = rows()
    write_atomic(OUT, text(data).encode())
    print(f"{len(data)} rewordings ({sum(r['source'] == 'hand' for r in data)} by hand) -> {OUT}")


if __name__ == "__main__":
    main()
