"""Words in, token ids out: the tokenizer and the vocabulary both networks share.

Out-of-vocabulary words are mapped to an in-vocabulary WordNet base form, synonym or
hypernym lemma when one exists ("tumbler" -> "glass", "crimson" -> "red"), else UNK, so a
user's wording outside the training templates still reaches the networks.

    python -c "from grounding.text import tokenize; print(tokenize('The 2nd cup, left-most'))"
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from grounding.errors import GroundingError

_TOKEN = re.compile(r"[a-z]+|\d+(?:st|nd|rd|th)?")
ORDINALS = {
    "1st": "first", "2nd": "second", "3rd": "third", "4th": "fourth", "5th": "fifth",
    "6th": "sixth", "7th": "seventh", "8th": "eighth", "9th": "ninth", "10th": "tenth",
}  # fmt: skip
SPECIALS = ("<pad>", "<bos>", "<eos>", "<unk>")
HYPERNYM_SENSES = 2


def tokenize(text: str) -> list[str]:
    """Lower-case word tokens; digits kept, numeric ordinals spelt out ("2nd" -> "second")."""
    return [ORDINALS.get(word, word) for word in _TOKEN.findall(text.lower())]


def wordnet_alternatives(word: str, wordnet: Any, adjectives_only: bool = False) -> list[str]:
    """One-word WordNet stand-ins for `word`, best first: base form, synonyms, then the
    hypernyms / similar adjectives of its `HYPERNYM_SENSES` commonest senses.

    `wordnet` is nltk's WordNetCorpusReader (or anything with `morphy` and `synsets`).
    Rarer senses are skipped for hypernyms: "shoe" (horseshoe, sense 3) is a kind of "plate".
    `adjectives_only` keeps the adjective senses alone: "behind" is also a noun whose
    synonyms include "can".
    """
    synsets = wordnet.synsets(word)
    if adjectives_only:
        synsets = [s for s in synsets if s.pos() in ("a", "s")]
    out: list[str] = []
    base = wordnet.morphy(word, "a") if adjectives_only else wordnet.morphy(word)
    if base:
        out.append(base)
    for synset in synsets:
        out.extend(synset.lemma_names())
    for synset in synsets[:HYPERNYM_SENSES]:
        for broader in synset.hypernyms() + synset.similar_tos():
            out.extend(broader.lemma_names())
    return [w.lower() for w in dict.fromkeys(out) if "_" not in w and w.lower() != word]


def _wordnet_lookup(word: str, adjectives_only: bool) -> list[str]:
    # Imported here: grounding.meteor imports this module, and WordNet loads only when needed.
    from grounding.meteor import wordnet_reader

    wordnet = wordnet_reader()
    return [] if wordnet is None else wordnet_alternatives(word, wordnet, adjectives_only)


def default_lookup(word: str) -> list[str]:
    """WordNet stand-ins via grounding.meteor's shared reader; none when WordNet is missing."""
    return _wordnet_lookup(word, adjectives_only=False)


def adjective_lookup(word: str) -> list[str]:
    """WordNet stand-ins through adjective senses only ("grey" -> "gray", "little" -> "small")."""
    return _wordnet_lookup(word, adjectives_only=True)


class Vocab:
    """Word <-> id table built from training text; ids 0..3 are PAD, BOS, EOS, UNK.

    `lookup(word)` gives stand-in words for an out-of-vocabulary word (default: WordNet);
    the first one in the vocabulary is used, else UNK. Results are cached per word.
    """

    PAD, BOS, EOS, UNK = 0, 1, 2, 3

    def __init__(
        self, words: Sequence[str], lookup: Callable[[str], Iterable[str]] | None = None
    ) -> None:
        if len(set(words)) != len(words) or any(w in SPECIALS for w in words):
            raise GroundingError("vocabulary words must be unique and not special tokens.")
        self.words: list[str] = [*SPECIALS, *words]
        self._ids = {w: i for i, w in enumerate(self.words)}
        self._lookup = lookup or default_lookup
        self._mapped: dict[str, int] = {}

    @classmethod
    def build(
        cls,
        texts: Iterable[str],
        min_count: int = 1,
        lookup: Callable[[str], Iterable[str]] | None = None,
    ) -> Vocab:
        """Vocabulary of every token seen at least `min_count` times, most frequent first."""
        counts = Counter(tok for text in texts for tok in tokenize(text))
        words = sorted(
            (w for w, n in counts.items() if n >= min_count), key=lambda w: (-counts[w], w)
        )
        return cls(words, lookup)

    def __len__(self) -> int:
        return len(self.words)

    def __contains__(self, word: object) -> bool:
        return word in self._ids

    def word_id(self, word: str) -> int:
        """The id of one token, mapped through `lookup` when it is out of vocabulary."""
        if word in self._ids:
            return self._ids[word]
        if word not in self._mapped:
            alt = next((w for w in self._lookup(word) if w in self._ids), None)
            self._mapped[word] = self.UNK if alt is None else self._ids[alt]
        return self._mapped[word]

    def encode(self, text: str) -> list[int]:
        """Token ids of `text` (no BOS/EOS); unknown words become a stand-in's id or UNK."""
        return [self.word_id(tok) for tok in tokenize(text)]

    def decode(self, ids: Iterable[int]) -> str:
        """Words of `ids` up to the first EOS, without PAD/BOS."""
        out = []
        for i in ids:
            i = int(i)
            if i == self.EOS:
                break
            if i not in (self.PAD, self.BOS):
                out.append(self.words[i])
        return " ".join(out)

    def to_dict(self) -> dict[str, list[str]]:
        """{"words": [...]} without the special tokens, for the checkpoint."""
        return {"words": self.words[len(SPECIALS) :]}

    @classmethod
    def from_dict(
        cls, data: dict[str, Any], lookup: Callable[[str], Iterable[str]] | None = None
    ) -> Vocab:
        """Inverse of `to_dict`."""
        try:
            return cls(list(data["words"]), lookup)
        except (KeyError, TypeError) as exc:
            raise GroundingError(f"checkpoint vocabulary is malformed ({exc}).") from exc
