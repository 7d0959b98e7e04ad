"""METEOR between a generated caption and a query (nltk), with WordNet synonyms when available.

WordNet is not on PyPI; Debian's `wordnet-base` + `wordnet-sense-index` install its files
under /usr/share/wordnet, without the `lexnames` table nltk also opens. We copy them (nltk
refuses symlinks and paths outside its data folders) into an nltk data folder under the
user cache and write `lexnames` ourselves (reference/probes.md "WordNet for nltk's METEOR").

    >>> meteor("the green glass", "the green cup")
    0.625
"""

from __future__ import annotations

import logging
import os
import shutil
import tempfile
import threading
import warnings
from functools import lru_cache
from pathlib import Path
from typing import Any

import nltk
from nltk.stem.porter import PorterStemmer
from nltk.translate.meteor_score import meteor_score

log = logging.getLogger(__name__)

# Where Debian's wordnet-base / wordnet-sense-index put WordNet 3.0.
WORDNET_SOURCES = (Path("/usr/share/wordnet"),)

# The files nltk's WordNetCorpusReader opens, besides `lexnames` (nltk 3.10 `_FILES`).
_WORDNET_FILES = (
    "cntlist.rev",
    "index.sense",
    "index.adj",
    "index.adv",
    "index.noun",
    "index.verb",
    "data.adj",
    "data.adv",
    "data.noun",
    "data.verb",
    "adj.exc",
    "adv.exc",
    "noun.exc",
    "verb.exc",
)

# WordNet 3.0 lexicographer files, lexnames(5WN): number, name, part-of-speech number
# (1 noun, 2 verb, 3 adjective, 4 adverb). Not shipped by any Debian package.
LEXNAMES = (
    "adj.all 3",
    "adj.pert 3",
    "adv.all 4",
    "noun.Tops 1",
    "noun.act 1",
    "noun.animal 1",
    "noun.artifact 1",
    "noun.attribute 1",
    "noun.body 1",
    "noun.cognition 1",
    "noun.communication 1",
    "noun.event 1",
    "noun.feeling 1",
    "noun.food 1",
    "noun.group 1",
    "noun.location 1",
    "noun.motive 1",
    "noun.object 1",
    "noun.person 1",
    "noun.phenomenon 1",
    "noun.plant 1",
    "noun.possession 1",
    "noun.process 1",
    "noun.quantity 1",
    "noun.relation 1",
    "noun.shape 1",
    "noun.state 1",
    "noun.substance 1",
    "noun.time 1",
    "verb.body 2",
    "verb.change 2",
    "verb.cognition 2",
    "verb.communication 2",
    "verb.competition 2",
    "verb.consumption 2",
    "verb.contact 2",
    "verb.creation 2",
    "verb.emotion 2",
    "verb.motion 2",
    "verb.perception 2",
    "verb.possession 2",
    "verb.social 2",
    "verb.stative 2",
    "verb.weather 2",
    "adj.ppl 3",
)

_lock = threading.Lock()


def cache_dir() -> Path:
    """refground's per-user cache folder (`$XDG_CACHE_HOME/refground`, else ~/.cache/refground)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "refground"


def lexnames_text() -> str:
    """The 45-line `lexnames` file: `NN<TAB>name<TAB>pos-number` per line."""
    rows = (entry.split() for entry in LEXNAMES)
    return "".join(f"{i:02d}\t{name}\t{pos}\n" for i, (name, pos) in enumerate(rows))


def arrange_nltk_data(root: Path, sources: tuple[Path, ...] = WORDNET_SOURCES) -> Path | None:
    """Make `root/corpora/wordnet/` from the first complete WordNet source; returns `root` or None.

    The files are copied into a temp folder beside the target and renamed into place, so a
    half-copied folder is never seen; an existing complete folder is left as it is.
    """
    target = root / "corpora" / "wordnet"
    if all((target / name).is_file() for name in (*_WORDNET_FILES, "lexnames")):
        return root
    source = next((s for s in sources if all((s / f).is_file() for f in _WORDNET_FILES)), None)
    if source is None:
        return None
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".wordnet-", dir=target.parent))
    try:
        for name in _WORDNET_FILES:
            shutil.copyfile(source / name, tmp / name)
        (tmp / "lexnames").write_text(lexnames_text())
        if target.exists():
            shutil.rmtree(target)
        tmp.rename(target)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        if not target.is_dir():
            raise
    return root


def _open_reader(root: Path) -> Any:
    from nltk.corpus.reader.wordnet import WordNetCorpusReader

    if str(root) not in nltk.data.path:
        nltk.data.path.append(str(root))
    with warnings.catch_warnings():
        # "The multilingual functions are not available": we use English only.
        warnings.simplefilter("ignore", UserWarning)
        return WordNetCorpusReader(str(root / "corpora" / "wordnet"), None)


@lru_cache(maxsize=1)
def wordnet_reader() -> Any | None:
    """nltk's WordNet 3.0 reader (loaded once per process, about 3 s), or None where none exists.

    Looks for an nltk `wordnet` corpus folder on nltk's data path first, then arranges one
    from Debian's files under `cache_dir()/nltk_data`. Says once (a warning log line) when
    there is none, so METEOR runs without its synonym stage.
    """
    with _lock:
        for base in nltk.data.path:
            if (Path(base) / "corpora" / "wordnet" / "lexnames").is_file():
                return _open_reader(Path(base))
        try:
            root = arrange_nltk_data(cache_dir() / "nltk_data")
        except OSError as exc:
            log.warning("could not arrange WordNet for METEOR (%s); no synonym matching.", exc)
            return None
        if root is None:
            log.warning(
                "WordNet not found (install the Debian packages wordnet-base and "
                "wordnet-sense-index); METEOR runs without its synonym stage."
            )
            return None
        return _open_reader(root)


class _NoSynonyms:
    """A WordNet stand-in with no synsets: nltk's METEOR then matches exact words and stems only."""

    def synsets(self, word: str) -> list[Any]:
        return []


class _Lemmatizer:
    """WordNet's base forms as METEOR's "stem" stage ("cups" -> "cup").

    nltk replaces the unmatched words by their stems before the synonym stage, so with the
    Porter stemmer "large" becomes "larg" and never meets its synonym "big"; base forms are
    still WordNet words, so the synonym stage keeps working.
    """

    def __init__(self, wordnet: Any) -> None:
        self._wordnet = wordnet

    def stem(self, word: str) -> str:
        return self._wordnet.morphy(word) or word


@lru_cache(maxsize=1)
def _meteor_resources() -> tuple[Any, Any]:
    """(wordnet, stemmer) for nltk's meteor_score: WordNet and base forms, else none and Porter."""
    wn = wordnet_reader()
    if wn is None:
        return _NoSynonyms(), PorterStemmer()
    return wn, _Lemmatizer(wn)


@lru_cache(maxsize=65536)
def meteor(caption: str, query: str) -> float:
    """METEOR in [0, 1] of `query` (hypothesis) against `caption` (reference), on tokenized text.

    As INGRESS calls it (reference/grounding.md §3): score(hypothesis=query, reference=caption);
    nltk's defaults alpha 0.9, beta 3, gamma 0.5 (reference/grounding.md §4). 0.0 when either
    side has no words.
    """
    # Imported here: grounding.text imports this module for its WordNet OOV mapping.
    from grounding.text import tokenize

    ref, hyp = tokenize(caption), tokenize(query)
    if not ref or not hyp:
        return 0.0
    wordnet, stemmer = _meteor_resources()
    return float(meteor_score([ref], hyp, stemmer=stemmer, wordnet=wordnet))
