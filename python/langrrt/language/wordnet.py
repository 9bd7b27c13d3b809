"""WordNet from Debian's `wordnet-base` (and `wordnet-sense-index`), read with NLTK's reader.

Debian installs the WordNet 3.0 database in /usr/share/wordnet but not the `lexnames` file NLTK's
reader opens first; its content is the table of the lexnames(5WN) man page the package ships. We
lay out a corpus folder NLTK can read — copies of the Debian files plus `lexnames` generated from
that table — in a cache directory, once, atomically. Nothing is downloaded.
"""

from __future__ import annotations

import functools
import gzip
import os
import re
import shutil
import tempfile
import warnings
from pathlib import Path

WORDNET_DIR = Path(os.environ.get("LANGRRT_WORDNET_DIR", "/usr/share/wordnet"))
LEXNAMES_MAN = Path("/usr/share/man/man5/lexnames.5WN.gz")
_FILES = ["data.adj", "data.adv", "data.noun", "data.verb", "index.adj", "index.adv", "index.noun",
          "index.verb", "index.sense", "adj.exc", "adv.exc", "noun.exc", "verb.exc", "cntlist.rev"]
_CATEGORY = {"adj": 3, "adv": 4, "noun": 1, "verb": 2}

#: The 45 lexicographer files of WordNet 3.0, numbered in order: the table of lexnames(5WN).
#: Kept here because minimal Debian installs drop man pages; a test checks it against the man page.
LEXNAMES = (
    "adj.all",
    "adj.pert",
    "adv.all",
    "noun.Tops",
    "noun.act",
    "noun.animal",
    "noun.artifact",
    "noun.attribute",
    "noun.body",
    "noun.cognition",
    "noun.communication",
    "noun.event",
    "noun.feeling",
    "noun.food",
    "noun.group",
    "noun.location",
    "noun.motive",
    "noun.object",
    "noun.person",
    "noun.phenomenon",
    "noun.plant",
    "noun.possession",
    "noun.process",
    "noun.quantity",
    "noun.relation",
    "noun.shape",
    "noun.state",
    "noun.substance",
    "noun.time",
    "verb.body",
    "verb.change",
    "verb.cognition",
    "verb.communication",
    "verb.competition",
    "verb.consumption",
    "verb.contact",
    "verb.creation",
    "verb.emotion",
    "verb.motion",
    "verb.perception",
    "verb.possession",
    "verb.social",
    "verb.stative",
    "verb.weather",
    "adj.ppl",
)


class WordNetMissing(RuntimeError):
    """Debian's WordNet data is not installed."""


def lexnames_from_man() -> list[str]:
    """The lexicographer file names as the lexnames(5WN) man page lists them."""
    with gzip.open(LEXNAMES_MAN, "rt", encoding="latin-1") as f:
        return [name for _num, name in re.findall(r"^(\d\d)\t(\S+)\s*\t", f.read(), flags=re.M)]


def _lexnames_text() -> str:
    """The lexnames file: `NN<TAB>name<TAB>category` for the 45 lexicographer files."""
    return "".join(f"{i:02d}\t{name}\t{_CATEGORY[name.split('.')[0]]}\n" for i, name in enumerate(LEXNAMES))


def _cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "langrrt" / "nltk_data"


def corpus_dir() -> Path:
    """A folder laid out as NLTK expects (…/corpora/wordnet), built on first use."""
    root = _cache_root()
    wn = root / "corpora" / "wordnet"
    if (wn / "lexnames").exists() and all((wn / f).exists() for f in _FILES):
        return wn
    for f in _FILES:
        if not (WORDNET_DIR / f).exists():
            raise WordNetMissing(f"{WORDNET_DIR / f} is missing: apt-get install wordnet-base wordnet-sense-index")
    wn.mkdir(parents=True, exist_ok=True)
    for f in _FILES:
        dest = wn / f
        if not dest.exists():
            # NLTK refuses symlinks and hard links that lead outside its root: copy (36 MB, once).
            tmp = wn / f".{f}.{os.getpid()}.tmp"
            try:
                shutil.copyfile(WORDNET_DIR / f, tmp)
                os.replace(tmp, dest)
            finally:
                if tmp.exists():
                    tmp.unlink()
    fd, tmp = tempfile.mkstemp(dir=wn, prefix=".lexnames.")
    with os.fdopen(fd, "w") as out:
        out.write(_lexnames_text())
    os.chmod(tmp, 0o644)
    os.replace(tmp, wn / "lexnames")
    return wn


@functools.lru_cache(maxsize=1)
def wordnet():
    """NLTK's WordNet reader over Debian's data."""
    import nltk
    from nltk.corpus.reader.wordnet import WordNetCorpusReader

    wn = corpus_dir()
    root = str(wn.parent.parent)
    if root not in nltk.data.path:  # NLTK reads corpora only from folders on its data path
        nltk.data.path.insert(0, root)
    with warnings.catch_warnings():  # "multilingual functions are not available": we need none
        warnings.simplefilter("ignore", UserWarning)
        return WordNetCorpusReader(str(nltk.data.find("corpora/wordnet")), None)
