"""Typos read as the words they were meant to be, judged on the scene (issue 30).

    speller = scene_speller(models, NothingFits())
    reading = speller.read("the bkue block", scene_judge(models.captioner, scene.next_words))
    reading.text, reading.read_as                  # "the blue block", {"bkue": "blue"}

A query word the networks do not know (out of the vocabulary, with no WordNet stand-in) that is
within a small keyboard-aware edit distance of vocabulary words (`keyboard_distance`: a
neighbouring key, a doubled letter or two letters swapped cost half an edit, a letter dropped
three quarters) is read as the nearest of them that the scene supports: a caption word (colour,
category, size) whose evidence on the loaded scene passes the "nothing fits" floors
(`Captioner.word_evidence`, the same judgement `fit` makes). Where two readings about equally
near are both supported and are borne best by different objects, the reading is ambiguous
(`Reading.ambiguous`): the nearer (then better supported) one is used, `fit.score` is shared
between them, and the dialogue asks. A word WordNet knows ("hall", "reed", "cpu") is read as
another only one cheap typo away, beside a colour, category or size word ("the purple hall", not
"a bit to the left": no "big") and where the scene supports the reading; a proper word that is
no typo of ours ("elephant", "kettle", "fork") stays as it is, and names nothing as before.
A word no reading of which the scene supports is still read as its nearest word ("purpel" ->
"purple"), so that `fit.unsupported` says what is missing ("I don't see a purple box").
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import torch

from grounding.text import FUNCTION_WORDS, NOUN_WORDS, NUMBER_WORDS, SCENE_WORDS, Vocab, tokenize

if TYPE_CHECKING:
    from grounding.build import Models
    from grounding.captioner import Captioner
    from grounding.fit import NothingFits

# QWERTY rows; each row sits this far right of the one above (in key widths).
_ROWS = ("qwertyuiop", "asdfghjkl", "zxcvbnm")
_OFFSETS = (0.0, 0.25, 0.75)
_WHERE = {ch: (r, c + _OFFSETS[r]) for r, row in enumerate(_ROWS) for c, ch in enumerate(row)}

NEIGHBOUR = 0.5  # a key beside the meant one
SUBSTITUTE = 1.0
DOUBLED = 0.5  # a letter typed twice
INSERT = 1.0
DROPPED = 0.75  # a letter left out
SWAPPED = 0.5  # two letters in turn swapped
# The most a reading may cost: a word of up to 4 letters, a longer word, a word WordNet knows.
LIMIT_SHORT, LIMIT_LONG, LIMIT_PROPER = 1.0, 1.5, 0.75
# Readings within this of the nearest are "about equally near".
TIE = 0.25
MIN_LENGTH = 3  # shorter words are not read as others ("rd" could be anything)
# Words the vocabulary may lack that are words all the same, and that WordNet (nouns, verbs,
# adjectives, adverbs) does not know: English's closed classes, negation's words among them.
KNOWN = frozenset((
    "nor", "neither", "non", "except", "excluding", "any", "other", "than", "else", "instead",
    "isn", "aren", "isnt", "arent", "don", "doesn", "didn", "won", "wasn", "weren", "hasn",
    "haven", "couldn", "wouldn", "shouldn", "besides", "apart", "another", "rather", "whichever",
    "anything",
    "something", "nothing", "everything", "every", "all", "only", "where", "whose", "who", "whom",
    "what", "when", "why", "how", "whatever", "wherever", "whoever", "whenever", "am", "was",
    "were", "has", "had", "have", "does", "did", "been", "being", "shall", "should", "may",
    "might", "must", "can", "yours", "mine", "ours", "theirs", "hers", "his", "him", "her",
    "them", "their", "our", "they", "she", "he", "its", "itself", "myself", "yourself", "upon",
    "onto", "into", "from", "toward", "towards", "among", "amongst", "within", "without",
    "across", "along", "around", "through", "under", "underneath", "beneath", "beyond", "about",
    "above", "below", "after", "since", "until", "while", "whilst", "though", "although",
    "unless", "whether", "because", "either", "each", "both", "some", "many", "much", "few",
    "several", "such", "these", "those", "there", "here", "then", "thus", "also", "too", "yet",
))  # fmt: skip


def adjacent(a: str, b: str) -> bool:
    """Whether keys `a` and `b` are neighbours on a QWERTY keyboard."""
    if a not in _WHERE or b not in _WHERE or a == b:
        return False
    (ra, xa), (rb, xb) = _WHERE[a], _WHERE[b]
    return abs(ra - rb) <= 1 and abs(xa - xb) < 1.3


def keyboard_distance(typed: str, meant: str) -> float:
    """The cost of typing `meant` as `typed`: an optimal-string-alignment edit distance where a
    neighbouring key (NEIGHBOUR), a letter doubled (DOUBLED), a letter dropped (DROPPED) and two
    letters swapped (SWAPPED) cost less than another substitution or insertion."""
    n, m = len(typed), len(meant)
    d = [[0.0] * (m + 1) for _ in range(n + 1)]
    for i in range(1, n + 1):
        d[i][0] = d[i - 1][0] + (DOUBLED if i > 1 and typed[i - 1] == typed[i - 2] else INSERT)
    for j in range(1, m + 1):
        d[0][j] = d[0][j - 1] + DROPPED
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            t, w = typed[i - 1], meant[j - 1]
            sub = 0.0 if t == w else NEIGHBOUR if adjacent(t, w) else SUBSTITUTE
            # An extra letter: cheap when it repeats the letter before it or the meant one.
            doubled = (i > 1 and t == typed[i - 2]) or t == w
            best = min(
                d[i - 1][j - 1] + sub,
                d[i - 1][j] + (DOUBLED if doubled else INSERT),
                d[i][j - 1] + DROPPED,
            )
            if i > 1 and j > 1 and t == meant[j - 2] and typed[i - 2] == w and t != w:
                best = min(best, d[i - 2][j - 2] + SWAPPED)
            d[i][j] = best
    return d[n][m]


@dataclass(frozen=True)
class Reading:
    """A query as read: `text` with each typo replaced, `read_as` {typed: read} (CONTRACT.md),
    `ambiguous` {typed: (the readings about equally near that different objects bear, the one
    used first)}."""

    text: str
    read_as: dict[str, str] = field(default_factory=dict)
    ambiguous: dict[str, tuple[str, ...]] = field(default_factory=dict)


# (caption word ids) -> (evidence per word (W,), the region that bears each best (W,)), or None
# when the scene has no regions to judge on.
Evidence = Callable[[Sequence[int]], "tuple[list[float], list[int]] | None"]


class Speller:
    """Reads a query's unknown words as the vocabulary words they were typed for (module doc).
    `floor(word)` is the evidence a caption word needs to count as borne by the scene
    (NothingFits' floors); `proper(word)` whether it is a word of its own (WordNet knows it)."""

    def __init__(
        self,
        vocab: Vocab,
        caption_map: Sequence[int],
        floor: Callable[[str], float],
        proper: Callable[[str], bool],
    ) -> None:
        self.vocab = vocab
        self.caption_map = [int(c) for c in caption_map]
        self.floor = floor
        self.proper = proper
        self.words = [w for w in vocab.words[4:] if w.isalpha() and len(w) >= 2 and w not in ("s",)]
        self._near: dict[str, list[tuple[float, str]]] = {}

    def unknown(self, word: str) -> bool:
        """Whether `word` is one the networks cannot read as it stands."""
        if len(word) < MIN_LENGTH or not word.isalpha() or word in self.vocab:
            return False
        if word in KNOWN or word in FUNCTION_WORDS or word in SCENE_WORDS or word in NUMBER_WORDS:
            return False
        return self.vocab.word_id(word) == Vocab.UNK

    def near(self, word: str) -> list[tuple[float, str]]:
        """(cost, vocabulary word) within the limit for `word`, nearest first (cached)."""
        if word not in self._near:
            limit = LIMIT_SHORT if len(word) <= 4 else LIMIT_LONG
            if self.proper(word):
                limit = LIMIT_PROPER
            found = []
            for w in self.words:
                if abs(len(w) - len(word)) > 2:
                    continue
                cost = keyboard_distance(word, w)
                if cost <= limit:
                    found.append((cost, w))
            self._near[word] = sorted(found)
        return self._near[word]

    def caption_id(self, word: str) -> int:
        return self.caption_map[self.vocab.word_id(word)]

    def read(self, text: str, evidence: Evidence) -> Reading:
        """`text` as read (module doc), judged by `evidence` on the loaded scene."""
        read_as: dict[str, str] = {}
        ambiguous: dict[str, tuple[str, ...]] = {}
        words = tokenize(text)
        for k, word in enumerate(words):
            if word in read_as or not self.unknown(word) or not self.near(word):
                continue
            if self.proper(word) and not self._describes(words, k):
                continue  # "a bit to the left" is no "big"
            choice = self._choose(word, evidence)
            if choice is None:
                continue
            read_as[word] = choice[0]
            if len(choice) > 1:
                ambiguous[word] = choice
        if not read_as:
            return Reading(text)
        for typed, meant in read_as.items():
            text = re.sub(rf"(?i)(?<![^\W\d_]){re.escape(typed)}(?![^\W\d_])", meant, text)
        return Reading(text, read_as, ambiguous)

    def _describes(self, words: list[str], k: int) -> bool:
        """Whether words[k] stands beside a caption word, where a description's words stand
        ("the purple hall", "teh red cpu", "a reed can"): a word of its own is read as another
        only there."""
        beside = words[max(k - 1, 0) : k] + words[k + 1 : k + 2]
        return any(self.caption_id(w) >= 0 for w in beside)

    def _choose(self, word: str, evidence: Evidence) -> tuple[str, ...] | None:
        """The reading of one unknown word (then the others about equally near that other
        objects bear), or None to leave it as it stands."""
        near = self.near(word)
        caption = [(c, w) for c, w in near if self.caption_id(w) >= 0]
        judged = evidence([self.caption_id(w) for _, w in caption]) if caption else None
        supported: list[tuple[float, float, str, int]] = []
        if judged is not None:
            values, regions = judged
            for (cost, w), v, r in zip(caption, values, regions, strict=True):
                if v >= self.floor(w):
                    supported.append((cost, -v, w, r))
        supported.sort()
        others = [(c, w) for c, w in near if self.caption_id(w) < 0]
        if supported:
            best = supported[0][0]
            if others and others[0][0] < best - TIE and not self.proper(word):
                return (others[0][1],)
            tied = [s for s in supported if s[0] <= best + TIE]
            # Kin readings ("grey", "gray") and readings one object bears best are one reading.
            bearers = {supported[0][3]}
            out = [supported[0][2]]
            for _, _, w, r in tied[1:]:
                if r not in bearers:
                    bearers.add(r)
                    out.append(w)
            return tuple(out)
        if self.proper(word):
            return None
        return (near[0][1],)


def region_evidence(next_words: torch.Tensor, word_prior: torch.Tensor) -> torch.Tensor:
    """(A, V) each region's evidence for every word: its best log p after a start of the
    region's own caption (`Captioner.next_word_logprobs`, (A, T, V)) less the word prior; the
    best over the regions is `Captioner.word_evidence`."""
    return next_words.amax(dim=1) - word_prior


def scene_speller(models: Models, floors: NothingFits) -> Speller:
    """A Speller over the models' vocabulary, its floors those of "nothing fits" (a noun's the
    higher of its own and the word floor), WordNet saying which words are words of their own."""
    from grounding.meteor import wordnet_reader

    wordnet = wordnet_reader()

    def floor(word: str) -> float:
        if word in NOUN_WORDS:
            return max(floors.min_evidence, floors.min_noun)
        return floors.min_evidence

    def proper(word: str) -> bool:
        return wordnet is not None and bool(wordnet.synsets(word))

    return Speller(models.vocab, models.captioner.caption_map.tolist(), floor, proper)


def scene_judge(captioner: Captioner, next_words: torch.Tensor) -> Evidence:
    """The Evidence of a scene's regions (their `next_words`): per caption word its best
    evidence over them (its kin's best, as `Captioner.word_evidence`) and the region that bears
    it best; None without regions."""

    def judge(words: Sequence[int]) -> tuple[list[float], list[int]] | None:
        if len(next_words) == 0:
            return None
        with torch.no_grad():
            ev = region_evidence(next_words, captioner.word_prior)
            kin = captioner.word_kin
            best = [ev[:, kin == kin[i]].amax(dim=1) for i in words]
        return [float(b.max()) for b in best], [int(b.argmax()) for b in best]

    return judge
