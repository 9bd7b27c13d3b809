"""The grammar, the sampler and the parser (NLTK + WordNet from Debian's data)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from langrrt.language import ParseError, command_text, parse, parse_sexpr, sample_command
from langrrt.language.lexicon import LEXICON

DATA = Path(__file__).parent.parent / "data" / "rewordings.tsv"


def rewordings():
    rows = []
    for line in DATA.read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        text, gold = line.split("\t")
        rows.append((text, gold))
    return rows


def test_the_papers_example():
    p = parse("Pick up the orange ball from below black triangle")
    assert str(p.tree) == "(grab (below (orange ball) (black triangle)))"
    assert p.concepts == 6
    assert [(s.source, s.target) for s in p.substitutions] == [("pick up", "grab")]


@pytest.mark.parametrize("text, tree, concepts", [
    ("approach the ball", "(approach ball)", 2),
    ("push the red block towards the big house", "(push (red block) (towards (big house)))", 6),
    ("grab the small yellow triangle", "(grab (small (yellow triangle)))", 4),
    ("grab the orange ball below the black triangle", "(grab (below (orange ball) (black triangle)))", 6),
    ("approach the cup. then leave the cart", "(seq (approach cup) (leave cart))", 4),
])
def test_design_examples(text, tree, concepts):
    p = parse(text)
    assert (str(p.tree), p.concepts, p.substitutions) == (tree, concepts, [])


def test_ten_thousand_sampled_commands_parse_back_to_their_trees():
    rng = np.random.default_rng(12345)
    for _ in range(10_000):
        tree = sample_command(rng, (2, 6), int(rng.integers(1, 4)))
        text = command_text(tree, rng)
        assert str(parse(text).tree) == str(tree), text


@pytest.mark.parametrize("concepts", [2, 3, 4, 5, 6])
def test_sampler_gives_the_requested_concepts(concepts):
    rng = np.random.default_rng(concepts)
    for _ in range(200):
        tree = sample_command(rng, concepts)
        assert tree.concepts == concepts
        assert parse_sexpr(str(tree)) == tree


def test_sampler_is_seeded():
    a = [str(sample_command(np.random.default_rng(7), (2, 6), 2)) for _ in range(3)]
    assert len(set(a)) == 1


def test_rewordings_are_parsed_at_least_98_percent_exactly():
    rows = rewordings()
    assert len(rows) >= 170
    right = 0
    for text, gold in rows:
        try:
            right += str(parse(text).tree) == gold
        except ParseError:
            pass
    assert right / len(rows) >= 0.98, right  # issue 46's target for the project's own set


WORDNET_SUBSTITUTIONS = [
    ("shove", "push"), ("nudge", "push"), ("press", "push"), ("move", "push"), ("seize", "grab"),
    ("grasp", "grab"), ("clutch", "grab"), ("snatch", "grab"), ("take", "grab"), ("hold", "grab"),
    ("transport", "carry"), ("haul", "carry"), ("lug", "carry"), ("tote", "carry"), ("exit", "leave"),
    ("depart", "leave"), ("abandon", "leave"), ("unseal", "open"), ("unlock", "open"), ("hit", "touch"),
]
NOUN_SUBSTITUTIONS = [("sphere", "ball"), ("cube", "block"), ("brick", "block"), ("mug", "cup"),
                      ("beaker", "cup"), ("building", "house"), ("cottage", "house"), ("wagon", "cart"),
                      ("barrow", "cart"), ("parallelogram", "quadrilateral"), ("trapezoid", "quadrilateral"),
                      ("orb", "ball"), ("marble", "ball")]
ADJ_SUBSTITUTIONS = [("crimson", "red"), ("scarlet", "red"), ("azure", "blue"), ("navy", "blue"),
                     ("violet", "purple"), ("emerald", "green"), ("ebony", "black"), ("amber", "yellow"),
                     ("rose", "pink"), ("huge", "big"), ("large", "big"), ("gigantic", "big"),
                     ("tiny", "small"), ("little", "small"), ("miniature", "small")]


@pytest.mark.parametrize("word, target", WORDNET_SUBSTITUTIONS)
def test_wordnet_verb_substitutions(word, target):
    p = parse(f"{word} the ball")
    assert p.tree.word == target
    assert p.substitutions[0].source == word and p.substitutions[0].kind == "wordnet"


@pytest.mark.parametrize("word, target", NOUN_SUBSTITUTIONS)
def test_wordnet_noun_substitutions(word, target):
    assert str(parse(f"approach the {word}").tree) == f"(approach {target})"


@pytest.mark.parametrize("word, target", ADJ_SUBSTITUTIONS)
def test_wordnet_adjective_substitutions(word, target):
    assert str(parse(f"approach the {word} ball").tree) == f"(approach ({target} ball))"


def test_at_least_thirty_wordnet_substitutions_are_tested():
    assert len(WORDNET_SUBSTITUTIONS) + len(NOUN_SUBSTITUTIONS) + len(ADJ_SUBSTITUTIONS) >= 30


def test_raw_wu_palmer_pitfalls_are_avoided():
    assert parse("pick up the ball").tree.word == "grab"  # not leave
    assert str(parse("touch the huge ball").tree) == "(touch (big ball))"  # not yellow


@pytest.mark.parametrize("text, message", [
    ("approach the dog", "unknown word 'dog'"),
    ("eat the ball", "unknown word 'eat'"),
    ("touch the grey ball", "unknown word 'grey'"),  # a sibling colour is not black
    ("grab the ball the cup", "after 'ball', got 'cup'"),
    ("grab the", "a noun is missing"),
    ("the red ball", "expected a verb at the start"),
    ("", "nothing to parse"),
    ("please", "nothing to parse"),
])
def test_errors_name_the_word_or_position(text, message):
    with pytest.raises(ParseError, match=message):
        parse(text)


def test_lexicon_has_35_entries():
    assert len(LEXICON) == 35


def test_lexnames_table_matches_debians_man_page():
    from langrrt.language.wordnet import LEXNAMES, LEXNAMES_MAN, lexnames_from_man

    if not LEXNAMES_MAN.exists():
        pytest.skip("man pages are not installed on this machine")
    assert lexnames_from_man() == list(LEXNAMES)


def run(*args):
    return subprocess.run([sys.executable, "-m", "langrrt", *args], capture_output=True, text=True)


def test_cli_parse_json():
    r = run("parse", "Pick up the orange ball from below black triangle", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["tree"] == "(grab (below (orange ball) (black triangle)))"
    assert out["concepts"] == 6
    assert out["substitutions"][0]["from"] == "pick up" and out["substitutions"][0]["to"] == "grab"


def test_cli_parse_error_exits_2():
    r = run("parse", "approach the dog")
    assert r.returncode == 2 and "unknown word 'dog'" in r.stderr and r.stderr.count("\n") == 1
