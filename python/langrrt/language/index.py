"""The lexicon's WordNet neighbours, computed once and kept on disk, so that a parse with words
outside the lexicon does not load WordNet (about 4 s) at every call.

What the parser asks WordNet is a few questions about one word at a time: the closest lexicon
word of a class (similarity.scores), whether a verb is a motion verb, whether two words are one
phrasal verb. Every word whose answer can be a match is enumerable in advance: a match needs a
path similarity of at least a class's threshold to an anchor sense, which no sense further than
two links from an anchor reaches (1 / (1 + 3) is under every threshold), and the other routes
(colour kinds, adjective clusters, phrasal glosses, synsets shared with a lexicon word) have
their own small closures. So the index scores, with similarity.scores itself, every lemma of every
synset within two links of an anchor (through a virtual root for verbs, as NLTK's path similarity
has it), every colour and size neighbour, every phrasal verb whose gloss the gloss rule reads, and
every lemma of a synset that holds a lexicon word; a word outside it has no match. The near misses
among them are kept too, for the refusal's message, and a match's other synonyms in the lexicon
(similarity.synonyms), for the grammar to take where the match does not fit.

The file is keyed by a digest of the WordNet files and of the modules that define the answers
(the lexicon, the anchors and thresholds, this builder), so a change of either builds a new one.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

from ..io import write_atomic
from . import lexicon, similarity, wordnet as wordnet_module

#: Bump when the file's layout changes (the digest also covers this module's source).
FORMAT = 2
#: The classes a word outside the lexicon may take (relations and prepositions are fixed phrases).
CLASSES = ("verb", "noun", "color", "size")
_POS = {"verb": "v", "noun": "n", "color": "n", "size": "a"}
#: A near miss worth naming in a refusal: the best score of a word that did not match.
NEAR_MISS = 0.2


def _sources() -> list[Path]:
    return [Path(m.__file__) for m in (lexicon, similarity)] + [Path(__file__)]


def digest() -> str:
    """sha256 of the WordNet data files and the sources that decide the answers."""
    h = hashlib.sha256(f"format {FORMAT}\n".encode())
    for path in [wordnet_module.WORDNET_DIR / f for f in wordnet_module._FILES] + _sources():
        h.update(path.name.encode() + b"\0")
        try:
            h.update(path.read_bytes())
        except OSError:
            h.update(b"missing")  # the build says what is missing, with its remedy
        h.update(b"\0")
    return h.hexdigest()


def cache_dir() -> Path:
    return wordnet_module._cache_root().parent


STALE_DAYS = 30  #: an index of another WordNet or lexicon not read this long is deleted


def index_path(key: str) -> Path:
    return cache_dir() / f"wordnet-index-{key[:16]}.json"


def _within_two_links(wn, names: list[str], pos: str) -> set:
    """Synsets at most two hypernym/hyponym links from the anchors; verbs' roots hang from one
    virtual root, as NLTK's path similarity simulates it (a superset of what can reach 1/3)."""
    root = "ROOT"
    roots = None
    seen = {wn.synset(n) for n in names}
    front = set(seen)
    for _ in range(2):
        nxt = set()
        for s in front:
            if s == root:
                if roots is None:
                    roots = [r for r in wn.all_synsets(pos) if not r.hypernyms() and not r.instance_hypernyms()]
                near = roots
            else:
                near = s.hypernyms() + s.instance_hypernyms() + s.hyponyms() + s.instance_hyponyms()
                if pos == "v" and not s.hypernyms():
                    near = near + [root]
            for x in near:
                if x not in seen:
                    seen.add(x)
                    nxt.add(x)
        front = nxt
    return {s for s in seen if s != root}


def _candidates(wn) -> dict[str, set[str]]:
    """The words whose answer the index records, per class."""
    anchors = similarity.ANCHORS
    out = {}
    for cls in ("verb", "noun"):
        names = [n for ns in anchors[cls].values() for n in ns]
        out[cls] = {lemma for s in _within_two_links(wn, names, _POS[cls]) for lemma in s.lemma_names()}
    heads = {h for verbs in similarity.GLOSS_VERBS.values() for h in verbs}
    for lemma in wn.all_lemma_names("v"):
        if "_" in lemma and any(similarity._gloss_head(s.definition()) in heads for s in wn.synsets(lemma, "v")[:3]):
            out["verb"].add(lemma)
    colours = wn.synset("color.n.01").closure(lambda x: x.hyponyms())
    out["color"] = {lemma for s in colours for lemma in s.lemma_names()}
    for lemma in list(out["color"]):  # adjectives sharing a synset with a colour noun (golden, gold)
        for s in wn.synsets(lemma, "a") + wn.synsets(lemma, "s"):
            out["color"].update(s.lemma_names())
    for lemma in [n for s in colours for n in s.lemma_names()]:  # colour clusters' heads (dark: black.s.06)
        for s in wn.synsets(lemma, "s"):
            for head in s.similar_tos():
                out["color"].update(head.lemma_names())
    # Words that share a synset with a lexicon word (similarity.shared_senses decides what counts).
    for cls, pos in (("verb", ("v",)), ("noun", ("n",)), ("color", ("n", "a", "s")), ("size", ("a", "s"))):
        for lex in lexicon.CLASSES[cls]:
            for p in pos:
                out.setdefault(cls, set()).update(lemma for s in wn.synsets(lex, p) for lemma in s.lemma_names())
    sizes = out["size"]
    for names in anchors["size"].values():
        for n in names:
            a = wn.synset(n)
            for s in [a] + a.similar_tos():
                sizes.update(s.lemma_names())
    out["size"] = sizes
    return out


def _exceptions(wn, words: set[str]) -> dict[str, dict[str, list[str]]]:
    """Irregular forms (mice → mouse) whose base is an indexed word, per part of speech."""
    out = {}
    for pos in ("n", "v", "a"):
        out[pos] = {form: [b for b in bases if b in words]
                    for form, bases in wn._exception_map[pos].items() if any(b in words for b in bases)}
    return out


def build() -> dict:
    """Reads WordNet and answers every question the parser can ask (seconds; done once)."""
    wn = wordnet_module.wordnet()
    table: dict[str, dict[str, list]] = {}
    cands = _candidates(wn)
    for cls in CLASSES:
        rows = {}
        for word in sorted(cands[cls]):
            ranked = similarity.scores(word, cls)
            if not ranked:
                continue
            score, via, lex, ok = ranked[0]
            if ok or score >= NEAR_MISS:
                also = [[other, s, v] for s, v, other in similarity.synonyms(word, cls) if other != lex]
                rows[word] = [lex, score, via, ok] + ([also] if ok and also else [])
        table[cls] = rows
    travel = wn.synset("travel.v.01")
    moving = set(travel.closure(lambda x: x.hyponyms())) | {travel}
    verbs = list(wn.all_lemma_names("v"))
    motion = sorted(v for v in verbs if any(s in moving for s in wn.synsets(v, "v")[:3]))
    phrasal = sorted(v for v in verbs if "_" in v)
    words = set().union(*table.values()) | set(motion)
    return {"format": FORMAT, "table": table, "motion_verbs": motion, "phrasal_verbs": phrasal,
            "exceptions": _exceptions(wn, words)}


@dataclass(frozen=True)
class Entry:
    word: str  #: the lexicon word
    score: float
    via: str  #: the WordNet sense
    accepted: bool  #: a match (else a near miss)
    also: tuple = ()  #: (lexicon word, score, sense) of the match's other synonyms in the lexicon, in order


class Index:
    def __init__(self, data: dict):
        self._table = data["table"]
        self._motion = frozenset(data["motion_verbs"])
        self._phrasal = frozenset(data["phrasal_verbs"])
        self._exc = data["exceptions"]

    def _forms(self, word: str, pos: str):
        """The word, then its base forms by WordNet's own rules (morphy): "balls" → "ball"."""
        from nltk.corpus.reader.wordnet import WordNetCorpusReader

        yield word
        yield from self._exc.get(pos, {}).get(word, [])
        forms = [word]
        for _ in range(2):  # morphy applies the detachment rules until a known form appears
            forms = [f[:-len(old)] + new for f in forms
                     for old, new in WordNetCorpusReader.MORPHOLOGICAL_SUBSTITUTIONS[{"s": "a"}.get(pos, pos)]
                     if f.endswith(old)]
            yield from forms

    def entry(self, word: str, word_class: str) -> Entry | None:
        """The closest lexicon word of the class, matched or not (None: nothing near)."""
        rows = self._table.get(word_class, {})
        for form in self._forms(word, _POS[word_class]):
            if form in rows:
                lex, score, via, ok, *rest = rows[form]
                return Entry(lex, score, via, ok, tuple(tuple(x) for x in rest[0]) if rest else ())
        return None

    def match(self, word: str, word_class: str) -> similarity.Match | None:
        """What similarity.best_match(word, word_class) answers, without WordNet."""
        e = self.entry(word, word_class)
        return similarity.Match(e.word, e.score, e.via) if e is not None and e.accepted else None

    def matches(self, word: str, word_class: str) -> list[similarity.Match]:
        """The match, then the lexicon words it is also a synonym of, for the grammar to choose
        from where the match does not fit ([] where there is no match)."""
        e = self.entry(word, word_class)
        if e is None or not e.accepted:
            return []
        return [similarity.Match(e.word, e.score, e.via)] + [similarity.Match(w, s, v) for w, s, v in e.also]

    def near_misses(self, word: str) -> list[tuple[str, str, float]]:
        """(class, lexicon word, score) of the word's refused neighbours, the closest first."""
        out = []
        for cls in CLASSES:
            e = self.entry(word, cls)
            if e is not None and not e.accepted:
                out.append((cls, e.word, e.score))
        return sorted(out, key=lambda t: -t[2])

    def is_motion_verb(self, word: str) -> bool:
        return any(f in self._motion for f in self._forms(word, "v"))

    def is_phrasal_verb(self, words: tuple[str, ...]) -> bool:
        return "_".join(words) in self._phrasal


def _read(path: Path) -> dict | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("format") == FORMAT else None


@functools.lru_cache(maxsize=1)
def index() -> Index:
    """The index of this WordNet and lexicon: read from the cache, or built and written there
    (atomically: a parse running beside the build reads a whole file or none)."""
    key = digest()
    path = index_path(key)
    data = _read(path)
    if data is not None:
        try:
            os.utime(path)  # read now: kept while in use (see the clean-up below)
        except OSError:
            pass
    if data is None:
        data = build()
        write_atomic(path, json.dumps(data, separators=(",", ":"), sort_keys=True).encode())
        # Indexes of another WordNet or lexicon go once unused for STALE_DAYS: two checkouts at
        # different commits (a clone under test beside the working tree) keep one each, instead
        # of deleting each other's at every build.
        for old in path.parent.glob("wordnet-index-*.json"):
            try:
                if old != path and time.time() - old.stat().st_mtime > STALE_DAYS * 86400:
                    old.unlink()
            except OSError:
                pass
    return Index(data)


__all__ = ["Entry", "Index", "build", "digest", "index", "index_path"]
