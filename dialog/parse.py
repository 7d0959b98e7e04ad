"""What a person said, as the dialogue needs it: the action and the words for the grounder.

    parse("can you pick up the red cup please")  # Utterance(PICK, target="the red cup")
    parse("grab the cup and put it in the bowl") # PICK_PLACE, "the cup", place "the bowl", "in"
    parse("no, the one on the left")             # CORRECTION, target "the one on the left"

The paper's robot took two actions, 'pick up' and 'put it', stated at the start of the sentence,
and fed the rest to the grounder (reference/seed-paper.tex, "Manipulator Experiments"). Here the
usual ways of saying them are recognised too, in typed or transcribed text (lower case, no
punctuation, "please", fillers). Which object the words mean is the grounder's job: this module
only splits the action from the description and recognises the answers.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import Enum

from dialog import forms


class Intent(Enum):
    """What an utterance asks for."""

    PICK = "pick"  # pick up `target`
    PLACE = "place"  # put the held object in / on `place`
    PICK_PLACE = "pick_place"  # pick up `target`, then put it in / on `place`
    YES = "yes"
    NO = "no"
    CORRECTION = "correction"  # a refined description (`target`) in place of yes / no
    CANCEL = "cancel"  # cancel, stop, start over
    BYE = "bye"  # the person is done
    NAME = "name"  # teach `name` for `target` (None: the object shown or held)
    UNNAME = "unname"  # take `name` back
    PUT_BACK = "put_back"  # put the last object moved (`target`, "it") back where it was
    WHAT_SEE = "what_see"  # "what do you see?"
    WHAT_HOLDING = "what_holding"  # "what are you holding?"
    HOW_MANY = "how_many"  # "how many cups are there?" (`target`: "the cup")
    WHERE_IS = "where_is"  # "where is the green ball?" (`target`)
    IS_THERE = "is_there"  # "is there a red cup?" (`target`; `many`: "are there any cups")
    EMPTY = "empty"  # nothing was said
    OTHER = "other"  # words that are none of the above (`target`: the cleaned text)

    @property
    def question(self) -> bool:
        """A question about the table, answered without moving the arm."""
        return self in (
            Intent.WHAT_SEE, Intent.WHAT_HOLDING, Intent.HOW_MANY, Intent.WHERE_IS,
            Intent.IS_THERE,
        )  # fmt: skip


@dataclass(frozen=True)
class Utterance:
    """A parsed utterance. target: the description of what to pick (or the correction, or the
    cleaned text for OTHER); place: the description of where to put it; relation: the
    preposition said before `place` ("in" or "on"), None when none was said. A set ("all the
    red blocks"): `many`, `target` said of one of them ("the red block", `forms.plural`) and
    the number said (`count`, None when none). name: the name taught or taken back ("my mug",
    `forms.name_form`)."""

    intent: Intent
    target: str | None = None
    place: str | None = None
    relation: str | None = None
    many: bool = False
    count: int | None = None
    name: str | None = None


# Words people put around a command that say nothing about it (the grounder tolerates them too,
# but the action must be found at the start). Multi-word ones first.
_LEADING = (
    "hey robot", "ok robot", "okay robot", "robot", "um", "uh", "uhm", "umm", "er", "erm", "hmm",
    "ok", "okay", "so", "well", "now", "then", "and", "alright", "all right", "please", "kindly",
    "just", "could you", "can you", "would you", "will you", "could you please",
    "can you please", "would you please", "i want you to", "i would like you to", "i'd like you to",
    "id like you to", "i need you to", "go ahead and", "try to", "lets", "let's",
)  # fmt: skip
_TRAILING = (
    "please", "for me", "thanks", "thank you", "now", "right now", "if you can", "ok", "okay",
    "would you", "will you", "could you",
)  # fmt: skip
# Pick verbs: "VERB X"; the particle forms ("pick X up") are handled apart.
_PICK_VERBS = (
    "pick up", "picks up", "pick", "grab", "take", "get me", "get", "fetch me", "fetch",
    "hand me", "give me", "bring me", "bring", "lift up", "lift", "grasp", "pass me",
    "find me", "find",
)  # fmt: skip
_PLACE_VERBS = (
    "put down", "put", "place", "drop", "set down", "set", "move", "lay", "stick", "leave",
    "place down", "drop off", "dump",
)  # fmt: skip
_PRONOUNS = ("it", "that", "this", "them", "the object", "the thing", "that one", "this one")
# Prepositions that say where: the word for the grounder's target and the relation it means.
_PREPOSITIONS = {
    "on top of": "on", "into": "in", "inside of": "in", "inside": "in", "in to": "in",
    "in": "in", "onto": "on", "on to": "on", "on": "on", "over": "on", "upon": "on",
}  # fmt: skip
# A preposition followed by these words is part of a spatial description ("the cup in front of
# the bowl", "the one on the left"), not where to put the object.
_SPATIAL_AFTER = re.compile(
    r"^(front|back|the (left|right|middle|centre|center|far|back|front)|your|the (left|right) "
    r"(of|side|hand)|the top of)\b"
)
_YES = {
    "yes", "yeah", "yep", "yup", "yes it is", "yes that one", "yes please", "yeah that one",
    "correct", "that is correct", "thats correct", "that's correct", "that one", "this one",
    "right", "thats right", "that's right", "that is right", "exactly", "sure", "of course",
    "affirmative", "uh huh", "mhm", "that's it", "thats it", "that is it", "it is", "yes sir",
    "go ahead", "do it", "ok", "okay", "yes exactly", "yes correct", "yes right", "indeed",
    "that's the one", "thats the one", "that is the one", "perfect", "good",
}  # fmt: skip
_NO_PREFIXES = (
    "no no", "no", "nope", "nah", "negative", "wrong", "incorrect", "not that one",
    "not this one", "not that", "not this", "not it", "no thats wrong", "no that's wrong",
    "thats wrong", "that's wrong", "that is wrong", "no that's not it", "no thats not it",
    "that's not it", "thats not it", "that is not it", "not quite", "no it isn't", "no it is not",
    "no it's not", "no its not", "it isn't", "it is not", "wrong one", "that's not the one",
    "thats not the one", "not the right one", "no not that one", "no not this one",
)  # fmt: skip
_CANCEL = {
    "cancel", "stop", "start over", "start again", "never mind", "nevermind", "forget it",
    "abort", "reset", "cancel that", "stop it", "forget that", "restart", "halt",
}  # fmt: skip
_BYE = {"bye", "goodbye", "good bye", "quit", "exit", "that's all", "thats all", "we're done",
        "were done", "i'm done", "im done", "the end", "see you"}  # fmt: skip
# A correction says which one instead: it starts like a description or leans on the previous
# one ("the other one", "the bigger one", "the red one").
_DESCRIPTION_START = re.compile(
    r"^(the|a|an|that|this|those|these|one|other|it's|its|it is|left|right|on the|in the|"
    r"in front|at the|to the|behind|next to|near|closer|nearer|farther|further|bigger|smaller|"
    r"larger|taller|shorter)\b"
)
_ANAPHORA = re.compile(r"\b(one|ones|other)\b")


def normalise(text: str) -> str:
    """Lower case, punctuation to spaces (apostrophes kept), single spaces."""
    text = text.lower().replace("\u2019", "'")
    text = re.sub(r"[^a-z0-9' ]+", " ", text)
    return " ".join(w.strip("'") for w in text.split() if w.strip("'"))


def _strip(text: str) -> str:
    """Drop leading and trailing fillers and politeness, repeatedly."""
    changed = True
    while changed and text:
        changed = False
        for lead in sorted(_LEADING, key=len, reverse=True):
            if text == lead or text.startswith(lead + " "):
                text = text[len(lead) :].strip()
                changed = True
                break
        for tail in sorted(_TRAILING, key=len, reverse=True):
            if text == tail or text.endswith(" " + tail):
                text = text[: len(text) - len(tail)].strip()
                changed = True
                break
    return text


def _starts(text: str, phrase: str) -> bool:
    return text == phrase or text.startswith(phrase + " ")


def split_place(rest: str, pronoun_first: bool) -> tuple[str, str, str] | None:
    """(object words, relation "in"/"on", place words) of "X in Y": the split at the last
    preposition that is not part of a spatial description; with `pronoun_first` the object is a
    pronoun and the split is at the first preposition after it. None when there is none."""
    words = rest.split()
    splits: list[tuple[int, int, str]] = []
    for i in range(len(words)):
        for prep, relation in _PREPOSITIONS.items():
            n = len(prep.split())
            if " ".join(words[i : i + n]) != prep:
                continue
            after = " ".join(words[i + n :])
            if not after or _SPATIAL_AFTER.match(after):
                continue
            # "on top of" / "in to" / "inside of" win over their first word at the same place.
            if splits and splits[-1][0] == i:
                continue
            splits.append((i, n, relation))
    if not splits:
        return None
    i, n, relation = splits[0] if pronoun_first else splits[-1]
    return " ".join(words[:i]), relation, " ".join(words[i + n :])


def _pick(text: str) -> str | None:
    """The object of a pick command, or None when `text` is not one."""
    particle = re.match(r"^(pick|lift|take|grab|get)( me)? (.+) up$", text)
    if particle and particle.group(3) not in ("it",):
        return particle.group(3)
    for verb in sorted(_PICK_VERBS, key=len, reverse=True):
        if _starts(text, verb):
            rest = text[len(verb) :].strip()
            return rest or ""
    return None


def _place(text: str) -> tuple[str, str | None, str] | None:
    """(object words, relation, place words) of a place command ("put it in X" gives object
    "it"), or None when `text` is not one."""
    for verb in sorted(_PLACE_VERBS, key=len, reverse=True):
        if not _starts(text, verb):
            continue
        rest = text[len(verb) :].strip()
        rest = re.sub(r"^(it|that|this|them) (down|back) ", r"\1 ", rest)
        pronoun = next((p for p in _PRONOUNS if _starts(rest, p)), None)
        if pronoun is not None:
            after = rest[len(pronoun) :].strip()
            if not after:
                return pronoun, None, ""
            found = split_place(after, pronoun_first=True)
            if found is None:
                return pronoun, None, after
            return pronoun, found[1], found[2]
        found = split_place(rest, pronoun_first=False)
        if found is None:
            return rest, None, ""  # "move the cup": pick it, then ask where
        return found
    # "in the blue bowl": the answer to "where should I put it?"
    for prep, relation in sorted(_PREPOSITIONS.items(), key=lambda kv: -len(kv[0])):
        after = text[len(prep) :].strip()
        if _starts(text, prep) and after and not _SPATIAL_AFTER.match(after):
            return "it", relation, after
    return None


def _answer(text: str) -> Utterance | None:
    """YES, NO, CORRECTION ("no, the one on the left"), CANCEL or BYE, or None."""
    if text in _YES:
        return Utterance(Intent.YES)
    if text in _CANCEL:
        return Utterance(Intent.CANCEL)
    if text in _BYE:
        return Utterance(Intent.BYE)
    for no in sorted(_NO_PREFIXES, key=len, reverse=True):
        if _starts(text, no):
            rest = _strip(text[len(no) :].strip())
            rest = re.sub(r"^(i meant|i mean|i said|i want|i wanted|try|it's|its|it is) ", "", rest)
            if not rest or rest in _YES or _strip(rest) in ("no", "not", "sorry"):
                return Utterance(Intent.NO)
            return Utterance(Intent.CORRECTION, target=rest)
    if re.match(r"^(not|except|but not|without|only|just) ", text):  # narrowing a set
        return Utterance(Intent.CORRECTION, target=text)
    if _DESCRIPTION_START.match(text) or _ANAPHORA.search(text):
        rest = re.sub(r"^(i meant|i mean|it's|its|it is) ", "", text)
        return Utterance(Intent.CORRECTION, target=rest)
    return None


def _as_set(
    intent: Intent, target: str | None, place: str | None = None, relation: str | None = None
) -> Utterance:
    """A pick (or pick and place) of `target`, read as a set when it says several."""
    if target:
        many = forms.plural(target)
        if many.many:
            return Utterance(intent, many.text, place, relation, True, many.count)
    return Utterance(intent, target, place, relation)


def _beyond(clean: str) -> Utterance | None:
    """A name taught or taken back, "put it back", or a question about the table; None when
    `clean` is none of them."""
    named = forms.name_form(clean)
    if named is not None:
        intent = Intent.UNNAME if named.taken_back else Intent.NAME
        return Utterance(intent, target=named.about, name=named.key)
    back = forms.put_back(clean)
    if back is not None:
        return Utterance(Intent.PUT_BACK, target=back)
    asked = forms.question(clean)
    if asked is not None:
        intent, about = asked
        if about and intent in (Intent.HOW_MANY, Intent.IS_THERE, Intent.WHERE_IS):
            many = forms.plural(about)
            return Utterance(intent, many.text, many=many.many, count=many.count)
        return Utterance(intent, target=about)
    return None


def parse(text: str) -> Utterance:
    """The intent of one utterance and its descriptions (see `Utterance`); never raises."""
    if not isinstance(text, str):
        return Utterance(Intent.EMPTY)
    plain = normalise(text)
    if plain in _YES or plain in _CANCEL or plain in _BYE:
        return _answer(plain) or Utterance(Intent.OTHER, target=plain)
    clean = _strip(plain)
    if not clean:
        # "please" alone is said, but asks nothing.
        if not plain and text.strip():  # words in letters we do not know ("你好")
            return Utterance(Intent.OTHER, target=text.strip())
        return Utterance(Intent.EMPTY if not plain else Intent.OTHER, target="")
    beyond = _beyond(clean)
    if beyond is not None:
        return beyond
    clean = forms.ONE_BY_ONE.sub("", clean).strip()  # how a set is done, not which
    placed = _place(clean)
    if placed is not None:
        obj, relation, where = placed
        if obj in _PRONOUNS or not obj:
            return Utterance(Intent.PLACE, place=where or None, relation=relation)
        return _as_set(Intent.PICK_PLACE, obj, where or None, relation)
    picked = _pick(clean)
    if picked is not None:
        then = re.split(r" (?:and then|and|then) (?=(?:" + "|".join(_PLACE_VERBS) + r")\b)", picked)
        if len(then) == 2:
            placed = _place(then[1])
            if placed is not None:
                _, relation, where = placed
                return _as_set(Intent.PICK_PLACE, then[0] or None, where or None, relation)
        return _as_set(Intent.PICK, picked or None)
    answer = _answer(clean)
    if answer is not None:
        return answer
    return Utterance(Intent.OTHER, target=clean)
