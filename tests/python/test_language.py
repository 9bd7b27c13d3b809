"""The language issue's test set (tests/language/rewordings.jsonl), the WordNet index and its cache,
and the refusals that name their near misses."""

import importlib.util
import json
import os
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest

from langrrt.language import ParseError, parse
from langrrt.language import index as index_module

SET = Path(__file__).parent.parent / "language" / "rewordings.jsonl"


def _generator():
    spec = importlib.util.spec_from_file_location("make_rewordings", SET.with_name("make_rewordings.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _rows():
    return [json.loads(line) for line in SET.read_text().splitlines()]


def test_the_set_is_what_its_generator_writes():
    assert _generator().text(_generator().rows()) == SET.read_text()


def test_at_least_95_percent_of_the_set_parse_to_their_gold_tree():
    rows = _rows()
    assert len(rows) >= 300 and Counter(r["source"] for r in rows)["hand"] >= 50
    right = 0
    for r in rows:
        try:
            right += str(parse(r["text"]).tree) == r["tree"]
        except ParseError:
            pass
    assert right / len(rows) >= 0.95, right


@pytest.mark.parametrize("text, tree", [
    ("grab the ball that is red", "(grab (red ball))"),
    ("touch the small ball which is blue", "(touch (small (blue ball)))"),
    ("touch the cup which is left of the house", "(touch (left_of cup house))"),
    ("could you please grab that ball now", "(grab ball)"),
    ("grab the ball and then touch the cup", "(seq (grab ball) (touch cup))"),
    ("grab the balls", "(grab ball)"),
    ("grab the ball whose colour is red", "(grab (red ball))"),
    ("push the trolley", "(push cart)"),
    ("reach out and touch the ball", "(touch ball)"),
    ("take the lid off the cup", "(open cup)"),
    # "orb towards" could be a motion verb (orb.v.01 "move in an orbit"); only the split reading parses.
    ("haul the orb towards the block", "(carry ball (towards block))"),
    # slide's senses without an object come first in WordNet; a command's verb has one.
    ("slide the block", "(push block)"),
    ("go to the golden hut", "(approach (yellow house))"),  # golden shares aureate.s.02 with gold
    ("approach the tangerine cup", "(approach (orange cup))"),  # a reddish orange is an orange
])
def test_the_issues_categories(text, tree):
    assert str(parse(text).tree) == tree


def test_a_refused_near_miss_is_named():
    with pytest.raises(ParseError, match=r"unknown word 'grey'.*nearest considered: black as a colour \(0\.33\)"):
        parse("touch the grey ball")
    with pytest.raises(ParseError, match=r"^unknown word 'dog': no lexicon word is close enough in WordNet$"):
        parse("approach the dog")


def test_cli_refusal_is_one_line_with_the_near_miss():
    r = subprocess.run([sys.executable, "-m", "langrrt", "parse", "touch the grey ball"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "nearest considered: black" in r.stderr


WORDS = {"verb": ["shove", "seize", "pick_up", "depart", "slide", "poke", "eat", "pushes", "hit", "uncover",
                  "contact", "take", "hold", "convey", "crowd"],
         "noun": ["sphere", "balls", "cubes", "hut", "dog", "building", "home", "trolley", "mice", "boxes", "stop"],
         "color": ["crimson", "golden", "grey", "navy", "dark", "tangerine", "lilac", "reddish", "white"],
         "size": ["huge", "tiny", "large", "little", "giant", "red"]}


def test_the_index_answers_as_wordnet_does():
    from langrrt.language.similarity import best_match

    ix = index_module.index()
    for cls, words in WORDS.items():
        for w in words:
            assert ix.match(w, cls) == best_match(w, cls), (w, cls)


def _shared_lemmas():
    """(word, class) for every WordNet lemma of a synset that holds a lexicon word, as the class
    reads the lexicon word (a verb's verb senses, a colour's noun and adjective senses, ...)."""
    from langrrt.language.lexicon import CLASSES, LEXICON
    from langrrt.language.wordnet import wordnet

    pos = {"verb": "v", "noun": "n", "color": "nas", "size": "as"}
    out = set()
    for cls, tags in pos.items():
        for lex in CLASSES[cls]:
            for tag in tags:
                out |= {(lemma, cls) for s in wordnet().synsets(lex, tag) for lemma in s.lemma_names()
                        if lemma.lower() == lemma and lemma not in LEXICON}
    return sorted(out)


def test_a_lexicon_word_that_shares_a_synset_with_a_word_wins_over_a_similarity_score():
    """Issue 46: WordNet lists the word as the lexicon word's synonym in that sense. Every such word
    is a match; where the shared sense is the word's first, no neighbour can beat it; every synonym
    is among what the grammar may take (the index knows them all)."""
    from langrrt.language.similarity import scores, shared_senses

    ix = index_module.index()
    checked = first = 0
    for word, cls in _shared_lemmas():
        shared = shared_senses(word, cls)
        if not shared:
            continue  # outside the class's domains (hold.v.11 "have within", a verb.stative, holds carry)
        checked += 1
        taken = [m.word for m in ix.matches(word, cls)]
        assert taken and set(shared) <= set(taken), (word, cls, shared, taken)
        assert taken[0] == scores(word, cls)[0][2], (word, cls)
        if min(rank for rank, _ in shared.values()) == 0:
            first += 1
            assert shared.get(taken[0], (None,))[0] == 0, (word, cls, shared, taken)
    assert checked >= 90 and first >= 50, (checked, first)  # 94 and 57 with WordNet 3.0


@pytest.mark.parametrize("text, tree", [
    ("contact the ball", "(touch ball)"),  # touch.v.05 holds contact; by similarity it was grab
    ("meet the cup", "(touch cup)"),  # the same synset, meet's eighth sense, still above grab's 0.33
    ("take the ball to the house", "(carry ball (towards house))"),  # carry.v.02 holds take: where grab cannot be
    ("take the ball", "(grab ball)"),  # take.v.04, grab's own sense, comes first
    ("hold the ball", "(grab ball)"),  # hold.v.02 "have in one's hands" before hold.v.14, which holds carry
    ("convey the cup to the hut", "(carry cup (towards house))"),  # impart.v.03 holds carry (refused before)
])
def test_synonyms_in_wordnet_parse_to_their_lexicon_word(text, tree):
    assert str(parse(text).tree) == tree


def test_a_parse_with_unknown_words_does_not_load_wordnet():
    index_module.index()  # the cache is there (built by this process if it was not)
    code = ("from langrrt.language import parse, wordnet; "
            "print(parse('shove the crimson cube near the huge building').tree); "
            "print(wordnet.wordnet.cache_info().currsize)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split("\n")[:2] == ["(push (near (red block) (big house)))", "0"]


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache folder and a builder that counts its builds (a real one reads WordNet)."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    builds = []

    def build():
        builds.append(1)
        return {"format": index_module.FORMAT, "table": {"noun": {"orb": ["ball", 0.5, "orb.n.01", True]}},
                "motion_verbs": [], "phrasal_verbs": [], "exceptions": {}}

    monkeypatch.setattr(index_module, "build", build)
    index_module.index.cache_clear()
    yield tmp_path, builds
    index_module.index.cache_clear()


def test_the_index_is_built_once_and_read_after(cache, monkeypatch):
    tmp_path, builds = cache
    monkeypatch.setattr(index_module, "digest", lambda: "a" * 64)
    assert index_module.index().match("orb", "noun").word == "ball"
    path = index_module.index_path("a" * 64)
    assert path.parent == tmp_path / "langrrt" and path.exists()
    index_module.index.cache_clear()
    index_module.index()
    assert len(builds) == 1  # read back, not built again


def test_the_index_is_rebuilt_for_another_digest_or_a_damaged_file(cache, monkeypatch):
    _, builds = cache
    monkeypatch.setattr(index_module, "digest", lambda: "a" * 64)
    index_module.index()
    monkeypatch.setattr(index_module, "digest", lambda: "b" * 64)
    index_module.index.cache_clear()
    index_module.index()
    assert len(builds) == 2 and index_module.index_path("a" * 64).exists()  # another checkout's: kept while in use
    old = time.time() - (index_module.STALE_DAYS + 1) * 86400
    os.utime(index_module.index_path("a" * 64), (old, old))
    monkeypatch.setattr(index_module, "digest", lambda: "c" * 64)
    index_module.index.cache_clear()
    index_module.index()
    assert len(builds) == 3 and not index_module.index_path("a" * 64).exists()  # unread for STALE_DAYS: removed
    monkeypatch.setattr(index_module, "digest", lambda: "b" * 64)
    index_module.index_path("b" * 64).write_text("{not json")
    index_module.index.cache_clear()
    assert index_module.index().match("orb", "noun").word == "ball" and len(builds) == 4


def test_the_digest_follows_wordnet_and_the_lexicon(tmp_path, monkeypatch):
    from langrrt.language import wordnet

    wn = tmp_path / "wordnet"
    wn.mkdir()
    for f in wordnet._FILES:
        (wn / f).write_text(f)
    lexicon = tmp_path / "lexicon.py"
    lexicon.write_text("VERBS = ('push',)\n")
    monkeypatch.setattr(wordnet, "WORDNET_DIR", wn)
    monkeypatch.setattr(index_module, "_sources", lambda: [lexicon])
    first = index_module.digest()
    assert index_module.digest() == first
    (wn / "data.noun").write_text("changed")
    second = index_module.digest()
    lexicon.write_text("VERBS = ('push', 'pull')\n")
    assert len({first, second, index_module.digest()}) == 3


def test_bench_reports_both_parse_timings():
    from langrrt.evaluation.bench import bench_parse

    r = bench_parse(quick=True)
    assert r["parse_unknown_s"] > 0 and r["parse_lexicon_s"] > 0
    assert r["parse_ratio"] == round(r["parse_unknown_s"] / r["parse_lexicon_s"], 2)
