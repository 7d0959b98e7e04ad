"""Words the recogniser confuses are judged on the scene (issues 30 and 33): an object word heard
that names nothing on the table is read as the word it sounds like that does.

    judge = SceneJudge(confusable_nouns(pronounce))
    judge("pick up the black ball", scene=(("bowl", "black"), ("cup", "red")))
    # "pick up the black bowl": no ball on the table, and in the Caribbean "bowl" is said [boːl]

Two object words sound alike where an accent's rules (`dialog.speech.accents`, and MERGERS:
sound changes that make two of the grammar's words one) give them one pronunciation. Between
such words the heard one is kept unless the other fits the scene better, each scored as a person
would read "the black ball" on this table:

- 2: an object of that category and the colour heard is on the table, 1: one of that category
  (of another colour, or no colour was heard), 0: none;
- +1 after "in", "into" or "inside": the place something goes into is a container (CONTAINERS).

A tie keeps what was heard, so a word is changed only when the scene says so: where both a ball
and a bowl of the colour heard are on the table, "pick up the black ball" stays as it is.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from dialog.speech.accents import ACCENT_RULES, Phones, Rule, goat_monophthong, variants
from dialog.speech.grammar import COLOURS, HOMOPHONES, NOUNS, plural
from dialog.speech.recognizer import Recognizer, Transcript

# Categories one puts things into (a plate or a block is put on, a ball is not put in).
CONTAINERS = frozenset({"bowl", "cup", "mug", "box"})
# The words before the place something goes into: "put it in the bowl", "drop it into ...".
INTO = frozenset({"in", "into", "inside"})
# Sound changes that make two of the grammar's words one, kept out of the dictionary (the
# decoder could not tell the two words apart) and used here to know which words are confused.
MERGERS: dict[str, tuple[Rule, ...]] = {"Scotland, the Caribbean": (goat_monophthong,)}


def confusable_nouns(
    pronounce: Callable[[str], Sequence[str]],
    rules: Mapping[str, tuple[Rule, ...]] = {**ACCENT_RULES, **MERGERS},
) -> dict[str, frozenset[str]]:
    """For each one-word object name (and its plural), the other names that some accent's rules
    pronounce the same. `pronounce(word)` gives the dictionary's pronunciations ("B OW L")."""
    sounds: dict[str, set[Phones]] = {}
    for names in NOUNS.values():
        for word in (w for name in names for w in (name, plural(name)) if " " not in w):
            have = {tuple(p.split()) for p in pronounce(word)}
            sounds[word] = have | {v for p in have for v in variants(p, rules)}
    return {
        w: frozenset(o for o in sounds if o != w and sounds[o] & mine)
        for w, mine in sounds.items()
        if any(o != w and sounds[o] & mine for o in sounds)
    }


_CATEGORY = {name: cat for cat, names in NOUNS.items() for name in names}
_CATEGORY |= {plural(name): cat for name, cat in list(_CATEGORY.items())}


def _score(category: str, colour: str | None, into: bool, scene: Iterable[tuple[str, str]]) -> int:
    pairs = {(c, HOMOPHONES.get(k, k)) for c, k in scene}
    here = 2 if colour and (category, colour) in pairs else int(category in {c for c, _ in pairs})
    return here + int(into and category in CONTAINERS)


class SceneJudge:
    """Reads each confusable object word of a transcript as the one the scene supports best."""

    def __init__(self, confusable: Mapping[str, frozenset[str]]) -> None:
        self.confusable = dict(confusable)

    def __call__(self, text: str, scene: Sequence[tuple[str, str]]) -> str:
        if not scene or not text:
            return text
        words = text.split()
        for i, word in enumerate(words):
            others = self.confusable.get(word)
            if not others:
                continue
            colour, into = _description(words, i)
            heard = _score(_CATEGORY[word], colour, into, scene)
            best = max(sorted(others), key=lambda o: _score(_CATEGORY[o], colour, into, scene))
            if _score(_CATEGORY[best], colour, into, scene) > heard:
                words[i] = best
        return " ".join(words)


def _description(words: Sequence[str], i: int) -> tuple[str | None, bool]:
    """The colour said before the noun at `i` (back to its "the"), and whether the description
    follows "in"/"into"/"inside"."""
    colour, j = None, i - 1
    while j >= 0 and words[j] != "the":
        w = HOMOPHONES.get(words[j], words[j])
        if colour is None and w in COLOURS:
            colour = w
        j -= 1
    return colour, j >= 1 and words[j - 1] in INTO


def dictionary_pronunciations(words: Iterable[str]) -> dict[str, list[str]]:
    """The pronunciations of `words` in the pocketsphinx wheel's cmudict-en-us ("bowl":
    ["B OW L"]), none where pocketsphinx is not installed."""
    try:
        from pocketsphinx import get_model_path
    except ImportError:
        return {}
    wanted = set(words)
    out: dict[str, list[str]] = {}
    path = Path(get_model_path()) / "en-us" / "cmudict-en-us.dict"
    with path.open(encoding="utf-8") as lines:
        for line in lines:
            head, _, phones = line.strip().partition(" ")
            word = head.split("(")[0]
            if word in wanted:
                out.setdefault(word, []).append(phones.strip())
    return out


class SceneJudged:
    """A recogniser whose transcripts' confusable object words are judged on the scene it was
    last given (`set_scene`); everything else is the wrapped recogniser's."""

    def __init__(self, recognizer: Recognizer, scene: Sequence[tuple[str, str]] = ()) -> None:
        names = {w for ns in NOUNS.values() for n in ns for w in (n, plural(n))}
        known = dictionary_pronunciations(names)
        self._inner = recognizer
        self.engine, self.grammar = recognizer.engine, recognizer.grammar
        self.judge = SceneJudge(confusable_nouns(lambda w: known.get(w, [])))
        self.scene = tuple(scene)

    def set_scene(self, scene: Sequence[tuple[str, str]]) -> None:
        self._inner.set_scene(scene)
        self.scene = tuple(scene)

    def transcribe(self, audio: np.ndarray, reply: bool = False) -> Transcript:
        heard = self._inner.transcribe(audio, reply=reply)
        if self.grammar != "commands":
            return heard
        return replace(heard, text=self.judge(heard.text, self.scene))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)
