"""Words in, token ids out: the tokenizer and the vocabulary both networks share.

Out-of-vocabulary words are mapped to an in-vocabulary word of the same meaning when WordNet
has one (their base form, or a lemma of one of their common senses: "cups" -> "cup",
"crimson" -> "red"), else UNK, which the networks skip: an unknown modifier adds nothing, and
never turns into another colour, category or size.

    python -c "from grounding.text import tokenize; print(tokenize('The 2nd cup, left-most'))"
"""

from __future__ import annotations

import re
import unicodedata
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from grounding.errors import GroundingError

_TOKEN = re.compile(r"[a-z]+|\d+(?:st|nd|rd|th)?")
# Punctuation between clauses: "the red block, can you get it?" is read clause by clause.
CLAUSE_BREAK = re.compile(r"[,.;:!?]")
ORDINALS = {
    "1st": "first", "2nd": "second", "3rd": "third", "4th": "fourth", "5th": "fifth",
    "6th": "sixth", "7th": "seventh", "8th": "eighth", "9th": "ninth", "10th": "tenth",
}  # fmt: skip
SPECIALS = ("<pad>", "<bos>", "<eos>", "<unk>")
SENSES = 2
# WordNet's size clusters: their satellites ("tiny", "huge", "miniature") mean that size. Other
# clusters are not followed: "colored" is a satellite of "black" (of people).
SIZE_HEADS = frozenset(("small.a.01", "large.a.01"))


# Terminal escape sequences: CSI ("\x1b[31m", also as the one byte \x9b), OSC ("\x1b]0;title\x07"),
# and the two-character ones ("\x1bc"), per ECMA-48.
_ESCAPES = re.compile(
    r"(?:\x1b\[|\x9b)[0-?]*[ -/]*[@-~]|(?:\x1b\]|\x9d)[^\x07\x1b]*(?:\x07|\x1b\\)?|\x1b[ -~]?"
)
MAX_QUERY_WORDS = 200
# A query or dialogue turn over this many characters is refused too, so that one endless
# "word" is never echoed back whole (200 words of 10 letters).
MAX_QUERY_CHARS = 2000


def clean_text(text: str) -> str:
    """`text` as every text input is read (query, batch line, dialogue turn, the app's field):
    terminal escape sequences and control and format characters removed, tabs and line breaks
    as spaces, so that nothing raw reaches a terminal and "the red cup \x1b[31mX" is the red cup."""
    text = _ESCAPES.sub("", text)
    return "".join(
        " " if ch.isspace() else ch
        for ch in text
        if ch.isspace() or unicodedata.category(ch) not in ("Cc", "Cf")
    )


def check_length(text: str, what: str) -> None:
    """GroundingError when `text` (`what` it is, for the sentence) is over MAX_QUERY_WORDS
    words or MAX_QUERY_CHARS characters."""
    words = len(text.split())
    if words > MAX_QUERY_WORDS:
        raise GroundingError(f"{what} has {words} words; at most {MAX_QUERY_WORDS} are accepted.")
    if len(text) > MAX_QUERY_CHARS:
        raise GroundingError(
            f"{what} has {len(text)} characters; at most {MAX_QUERY_CHARS} are accepted."
        )


def check_query(text: str) -> str:
    """The query cleaned (`clean_text`) and stripped; GroundingError when it is empty,
    wordless or too long (`check_length`)."""
    if not isinstance(text, str) or not clean_text(text).strip():
        raise GroundingError("the query is empty; say what to look for, e.g. 'the red cup'.")
    text = clean_text(text).strip()
    check_length(text, "the query")
    if not words_of(text):
        raise GroundingError(f"the query {text!r} has no words (letters or digits).")
    return text


# "can" is the verb, not the thing, after a pronoun ("you can see") or before one where a
# sentence, clause or request starts ("can you find the cup", "please can i have ...", "the
# red block, can you get it") or after a noun that ends a phrase ("the red block can you get
# it", as speech recognition writes it): a noun "can" follows a determiner or modifier ("the
# can you see", "the red can").
PRONOUNS = frozenset(("i", "you", "we", "they", "u", "he", "she"))
# Nouns that describe the noun after them, so that a "can" there is the thing: "the tin can
# you see", "the black color can you see" (the training wording's "{colour} color {noun}").
NAMES_BEFORE_NOUN = frozenset(("tin", "color", "colour", "shade", "size", "shape"))
REQUEST_STARTS = frozenset(("please", "so", "hey", "okay", "ok", "and", "now", "oh", "um", "uh",
                            "well", "robot", "then", "but"))  # fmt: skip


def _modal(words: list[str], i: int) -> bool:
    before = words[i - 1] if i else None
    after = words[i + 1] if i + 1 < len(words) else None
    if before in PRONOUNS:
        return True
    ends_phrase = before is not None and any(
        before.removesuffix(end) in PHRASE_END_NOUNS for end in ("", "s", "es")
    )
    return after in PRONOUNS and (before is None or before in REQUEST_STARTS or ends_phrase)


# "little" says how far, not how big, before these: "a little to the left", "a little bit".
DEGREE_NEXT = frozenset((
    "to", "bit", "further", "farther", "more", "closer", "nearer", "left", "right", "behind",
    "in", "off", "away", "back", "forward", "up", "down", "above", "below", "over", "past",
))  # fmt: skip


def _sense(words: list[str], i: int) -> str:
    """Word i of `words`, as what it means there when it has another common use."""
    word = words[i]
    if word == "can" and _modal(words, i):
        return "could"
    if word == "little" and i + 1 < len(words) and words[i + 1] in DEGREE_NEXT:
        return "slightly"
    return word


# A clause that ends in "would be great" or "that'd be so kind" gives thanks: it says nothing of
# the thing, and its adjective must not be read as a size ("great" -> "large" in WordNet).
COURTESY_WORDS = frozenset(
    ("please", "thanks", "thank", "you", "a", "lot", "much", "so", "very", "really", "too")
)


def _without_courtesy(words: list[str]) -> list[str]:
    """`words` less a closing "would be" with one word besides COURTESY_WORDS after it."""
    for i in range(len(words) - 2):
        if words[i] not in ("would", "d") or words[i + 1] != "be":
            continue
        if sum(w not in COURTESY_WORDS for w in words[i + 2 :]) == 1:
            return words[:i]
    return words


def tokenize(text: str) -> list[str]:
    """Lower-case word tokens; digits kept, numeric ordinals spelt out ("2nd" -> "second"),
    the modal verb "can" read as its synonym "could" (`_modal`), never as the thing,
    "little" of a distance ("a little to the left") as "slightly", never as a size, and a
    closing "would be great" left out (`_without_courtesy`). Each clause (between
    punctuation marks) is read on its own."""
    out = []
    for clause in CLAUSE_BREAK.split(text.lower()):
        words = _without_courtesy([ORDINALS.get(word, word) for word in _TOKEN.findall(clause)])
        out += [_sense(words, i) for i in range(len(words))]
    return out


def wordnet_alternatives(word: str, wordnet: Any, adjectives_only: bool = False) -> list[str]:
    """One-word WordNet stand-ins of the same meaning for `word`, best first: its base form,
    then the other lemmas of its `SENSES` commonest senses, each kept only where that sense is
    also one of the stand-in's own commonest senses.

    Never a hypernym or a "similar to", which cross into another colour, category or size
    ("colored" is similar to "black"), but for the satellites of the size clusters
    (SIZE_HEADS). Rare senses are skipped both ways: "behind" is also a
    noun whose synonyms include "can", but that is no common sense of either word.
    `wordnet` is nltk's WordNetCorpusReader (or anything with `morphy` and `synsets`);
    `adjectives_only` keeps the adjective senses alone.
    """
    pos = ("a", "s") if adjectives_only else None

    def senses(w: str) -> list[Any]:
        found = wordnet.synsets(w)
        return [s for s in found if pos is None or s.pos() in pos][:SENSES]

    out: list[str] = []
    base = wordnet.morphy(word, "a") if adjectives_only else wordnet.morphy(word)
    if base:
        out.append(base)
    for synset in senses(word):
        for lemma in synset.lemma_names():
            if synset in senses(lemma):
                out.append(lemma)
    for synset in senses(word):
        # A satellite of a size cluster is said of that size ("tiny" -> "small").
        if synset.pos() == "s":
            for head in synset.similar_tos():
                if head.name() in SIZE_HEADS:
                    out.extend(head.lemma_names())
    return [w.lower() for w in dict.fromkeys(out) if "_" not in w and w.lower() != word]


def _wordnet_lookup(word: str, adjectives_only: bool) -> list[str]:
    # Imported here: grounding.meteor imports this module, and WordNet loads only when needed.
    from grounding.meteor import wordnet_reader

    wordnet = wordnet_reader()
    return [] if wordnet is None else wordnet_alternatives(word, wordnet, adjectives_only)


def default_lookup(word: str) -> list[str]:
    """WordNet stand-ins via grounding.meteor's shared reader, then those through adjective
    senses ("scarlet" -> "red"); none when WordNet is missing."""
    both = _wordnet_lookup(word, adjectives_only=False) + _wordnet_lookup(word, True)
    return list(dict.fromkeys(both))


def is_graded(word: str) -> bool:
    """Whether `word` is a comparative or superlative of an adjective ("bigger", "tiniest",
    "larger"), by English spelling rules and WordNet; False without WordNet."""
    from grounding.meteor import wordnet_reader

    wordnet = wordnet_reader()
    if wordnet is None:
        return False
    for suffix in ("est", "er"):
        if not word.endswith(suffix) or len(word) <= len(suffix) + 2:
            continue
        stem = word[: -len(suffix)]
        bases = [stem, stem + "e"]  # "small-er", "larg-er"
        if stem[-1] == stem[-2]:
            bases.append(stem[:-1])  # "bigg-er"
        if stem[-1] == "i":
            bases.append(stem[:-1] + "y")  # "tini-est"
        return any(wordnet.synsets(b, pos="a") for b in bases)
    return False


def caption_lookup(word: str) -> list[str]:
    """Stand-ins for a word as stage 1 scores it: `default_lookup`'s, none for a graded
    adjective, which is relative ("the bigger cup" may be a small cup; "large" is said of a
    region by its own size)."""
    return [] if is_graded(word) else default_lookup(word)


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


# Words that name nothing: a query made of these alone ("please, thanks") asks for nothing.
FUNCTION_WORDS = frozenset((
    "a", "an", "the", "this", "that", "these", "those", "it", "its", "please", "thanks",
    "thank", "you", "me", "my", "i", "we", "us", "could", "would", "will", "your",
    "find", "get", "show", "give", "pick", "up", "grab", "take", "hand", "put", "place", "is",
    "are", "be", "there", "here", "just", "um", "uh", "so", "now", "and", "of", "to", "on",
    "in", "at", "for", "with", "or", "oh", "hey", "okay", "ok", "yes", "no", "slightly",
))  # fmt: skip
# WordNet lexicographer files of things one could find on a table (an unknown noun of these is
# evidence that the thing is not there): artifacts, objects, food, plants, animals, bodies and
# substances ("sponge", "soap" are first substances). A noun right after "with", or after "of"
# that follows MATERIAL_BEFORE or a thing of ours, says what a thing is made of or holds ("the
# cup with water in it", "made of plastic", "a glass of milk"): no thing.
THING_LEXNAMES = frozenset((
    "noun.artifact", "noun.object", "noun.food", "noun.plant", "noun.animal", "noun.body",
    "noun.substance",
))  # fmt: skip
MATERIAL_BEFORE = frozenset(("made", "full", "out"))  # "made of", "full of", "made out of"


# What people call each object category of sim/objects.py, the plain name first: the names the
# speech grammar offers (dialog/speech/grammar.py) and the nouns of a query. grounding knows
# nothing of sim/ (DESIGN.md); sim/dataset/expressions.py says them in its own training words.
CATEGORY_NAMES: dict[str, tuple[str, ...]] = {
    "cup": ("cup", "glass", "tumbler"),
    "mug": ("mug", "coffee mug"),
    "bottle": ("bottle",),
    "can": ("can", "tin", "soda can"),
    "bowl": ("bowl",),
    "box": ("box", "package", "carton"),
    "plate": ("plate", "dish"),
    "block": ("block", "cube"),
    "ball": ("ball",),
}
# Their head nouns, which WordNet may know first as verbs ("can", "box").
NOUN_WORDS = frozenset(name.split()[-1] for names in CATEGORY_NAMES.values() for name in names)
# The first word of a two-word name and its head ("coffee" -> "mug"): within the name it
# says no more than the head does, so the scene's support of it is the head's.
COMPOUND_MODIFIERS = {
    name.split()[0]: name.split()[1]
    for names in CATEGORY_NAMES.values()
    for name in names
    if len(name.split()) == 2
}
# Nouns of the scene's layout, not things on the table ("the middle of the row").
SCENE_WORDS = frozenset((
    "row", "line", "group", "pile", "stack", "set", "middle", "centre", "center", "side",
    "corner", "edge", "end", "front", "back", "top", "bottom", "table", "desk", "surface",
    "area", "place", "spot", "position", "left", "right", "view", "camera", "robot", "arm",
    "image", "picture", "photo", "photograph", "frame", "scene", "screen",
    "hand", "colour", "color", "shade", "size", "shape",
))  # fmt: skip
# Nouns that can end a noun phrase before a modal "can" ("the red block can you get it"); not
# those that describe the noun after them ("the tin can you see").
PHRASE_END_NOUNS = (NOUN_WORDS | SCENE_WORDS) - NAMES_BEFORE_NOUN
NUMBER_WORDS = frozenset((
    "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    "eleven", "twelve", "dozen", "pair", "couple", "both",
))  # fmt: skip
# A word is a thing when one of its first senses is ("toaster": first a person who toasts).
THING_SENSES = 3


def words_of(text: str) -> list[str]:
    """Every word of `text` as the user wrote it, lower case, in any script (for reports)."""
    return re.findall(r"[^\W_]+", text.lower())


def unknown_things(text: str, vocab: Vocab) -> list[str]:
    """Words of `text` that name a thing we have no word for: out of the vocabulary, with no
    stand-in (UNK), and a noun of a physical thing in WordNet's commonest sense ("toaster",
    "kettle": its commonest sense a noun, one of its first THING_SENSES a thing); words in
    another script count too. Unknown modifiers ("shiny", and nouns before a noun: "toy
    block") are not listed: they add nothing. Read clause by clause, so that "can" after a
    comma makes no head ("a green vase, can you help?": "vase" is listed; without the comma
    "vase" could modify "can", as "drink" does in "the drink can you have"). Without WordNet
    only other-script words are."""
    from grounding.meteor import wordnet_reader

    wordnet = wordnet_reader()
    out: list[str] = []
    for clause in CLAUSE_BREAK.split(text.lower()):
        out += _unknown_things_in(words_of(clause), vocab, wordnet)
    return list(dict.fromkeys(out))


def _unknown_things_in(words: list[str], vocab: Vocab, wordnet: Any) -> list[str]:
    """unknown_things of one clause's words."""
    out = []
    skip = -1
    for i, word in enumerate(words):
        if i == skip:
            continue
        if not _TOKEN.fullmatch(word):
            if not word.isdigit():
                out.append(word)
            continue
        if vocab.word_id(ORDINALS.get(word, word)) != Vocab.UNK or wordnet is None:
            continue
        # Nor are the pieces of a contraction ("you'd", "it's": "d" is vitamin D to WordNet).
        if word in SCENE_WORDS or word in NUMBER_WORDS or word in FUNCTION_WORDS or len(word) < 3:
            continue
        if _is_inflected_verb(word, wordnet):
            continue
        if _material(words, i, wordnet):
            continue
        after = words[i + 1] if i + 1 < len(words) else ""
        # A two-word name WordNet knows, of an unknown head: "tennis racket", "paper towel".
        if after and vocab.word_id(after) == Vocab.UNK and _is_thing(f"{word}_{after}", wordnet):
            out.append(f"{word} {after}")
            skip = i + 1
            continue
        # A noun before a noun modifies it ("toy block", "water bottle"): only heads count.
        # Words of the layout and participles are no heads ("kettle right here", "candle
        # painted green"), though WordNet knows "right" as a noun (the right hand).
        head = bool(after) and after not in SCENE_WORDS and _is_noun(after, wordnet)
        participle = after.endswith(("ed", "ing")) and _is_inflected_verb(after, wordnet)
        if _is_thing(word, wordnet) and not (head and not participle):
            out.append(word)
    return out


def _is_inflected_verb(word: str, wordnet: Any) -> bool:
    """'stands', 'sits', 'rests': a verb's inflection, not an unknown thing."""
    base = wordnet.morphy(word, "v")
    return base is not None and base != word


def _senses(word: str, wordnet: Any) -> list[Any]:
    return list(wordnet.synsets(wordnet.morphy(word) or word)[:THING_SENSES])


def _is_thing(word: str, wordnet: Any) -> bool:
    senses = _senses(word, wordnet)
    return (
        bool(senses)
        and senses[0].pos() == "n"
        and any(s.pos() == "n" and s.lexname() in THING_LEXNAMES for s in senses)
    )


def _material(words: list[str], i: int, wordnet: Any) -> bool:
    """Whether words[i] says what a thing is made of or holds (THING_LEXNAMES' note)."""
    before = words[i - 1] if i else ""
    if before == "with":
        return True
    if before != "of" or i < 2:
        return False
    holder = words[i - 2]
    return holder in MATERIAL_BEFORE or (wordnet.morphy(holder, "n") or holder) in NOUN_WORDS


def _is_noun(word: str, wordnet: Any) -> bool:
    """Whether `word` is a noun: one of our things ("block") or a noun to WordNet first."""
    if word in NOUN_WORDS:
        return True
    senses = _senses(word, wordnet)
    return bool(senses) and senses[0].pos() == "n" and word not in FUNCTION_WORDS


def content_words(text: str, vocab: Vocab) -> list[str]:
    """The words of `text` the networks know that say something (not FUNCTION_WORDS)."""
    return [
        w
        for w in tokenize(text)
        if w not in FUNCTION_WORDS and vocab.word_id(w) != Vocab.UNK and not w.isdigit()
    ]
