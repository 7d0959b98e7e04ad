"""Questions about the table, answered without moving the arm (rows of dialog.manager.TABLE).

    "what do you see?"           "I see two yellow bottles, a red cup and a purple box."
    "how many cups are there?"   "I see three cups."            (the set: `members`)
    "where is the green ball?"   "It is the green ball left of the white box." (highlighted)
    "where is the black mug?"    "I don't see a black mug. The closest I see is the black cup."
    "what are you holding?"      "I am holding the red cup."
    "is there a red cup?"        "Yes, I see the red cup left of the bowl." / "No, I don't ..."

Every answer is the models' own: the objects are stage 1's captions in plain names, a count is
the set the words fit, a place is the description the models generate and check
(`DialogGrounder.ask`), and "is there" is the query's `fit`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from dialog import wording
from dialog.names import Track, locate, spoken
from dialog.parse import Intent, Utterance, normalise
from dialog.turns import Highlight, Reply
from grounding import CATEGORY_NAMES, Candidate, GroundingResult
from grounding.text import COMPOUND_MODIFIERS, NOUN_WORDS

if TYPE_CHECKING:
    from dialog.manager import DialogManager

_SIZES = {"small", "little", "tiny", "medium", "large", "big", "tall", "short", "wide"}
_HEADS = {n.split()[-1]: c for c, names in CATEGORY_NAMES.items() for n in names}


def plain(caption: str) -> tuple[str | None, str]:
    """(colour or None, category's plain name) of a caption ("large yellow cube" -> ("yellow",
    "block")); sizes are left out, as a person listing things would."""
    words = caption.split()
    head = next((i for i, w in enumerate(words) if w in _HEADS), None)
    if head is None:
        return None, "object"
    before = [w for w in words[:head]
              if w not in _SIZES and w not in _HEADS and w not in COMPOUND_MODIFIERS]  # fmt: skip
    return (" ".join(before) or None), _HEADS[words[head]]


def _all(found: list[Candidate]) -> tuple[Highlight, ...]:
    return tuple(Highlight.of(c) for c in found)


def what_see(m: DialogManager, u: Utterance) -> Reply:
    result = m.grounder.query("the object")
    things = [plain(c.caption) for c in result.candidates]
    return Reply(wording.i_see(things), highlights=_all(result.candidates))


def how_many(m: DialogManager, u: Utterance) -> Reply:
    text = u.target or "the object"
    found = m.grounder.members(text)
    return Reply(wording.count(len(found), text), highlights=_all(found))


def _named(m: DialogManager, key: str, track: Track) -> Reply:
    """Where a named object is: highlighted and described, or in the hand, or not seen."""
    if m.holding is not None and m.holding == track.id:
        return Reply(wording.in_hand(spoken(key)))
    candidate = locate(track, m.grounder.query(track.caption or "the object").candidates)
    if candidate is None:
        return Reply(wording.not_seen_any_more(spoken(key)))
    return Reply(wording.here_is(spoken(key)), Highlight.of(candidate))


def _in_hand(m: DialogManager, text: str) -> bool:
    """Whether `text` describes what the robot holds (every word of its name said)."""
    if m.holding is None or not m.held_caption:
        return False
    return set(m.held_caption.split()) <= set(normalise(text).split())


def where_is(m: DialogManager, u: Utterance) -> Reply:
    text = u.target or "it"
    if text in ("it", "that", "this", "them", "they"):
        if m.holding is not None:
            return Reply(wording.in_hand(m.held()))
        text = m.moved.caption if m.moved is not None and m.moved.caption else "the object"
    named = m.names.use(text)
    if named is not None:
        return _named(m, *named)
    if _in_hand(m, text):
        return Reply(wording.in_hand(m.held()))
    unknown = m.names.unknown(text)
    if unknown is not None:
        return Reply(wording.unknown_name(spoken(unknown), unknown))
    if u.many:
        found = m.grounder.members(text)
        return Reply(wording.count(len(found), text), highlights=_all(found))
    result = m.grounder.query(text)
    if result.target is None:
        return _closest(m, text, result)
    description = wording.in_their_words(m.grounder.ask(result.target.index).description, text)
    return Reply(wording.it_is(description), Highlight.of(result.target), grounding=result)


_KINDS = NOUN_WORDS | set(COMPOUND_MODIFIERS)  # the words of the kinds of thing it knows


def _closest(m: DialogManager, text: str, result: GroundingResult) -> Reply:
    """ "Where is" something nothing fits: that it is not seen, and, where only the kind of
    thing said is what nothing bears (every word the scene does not support names a kind), the
    closest candidate the words made relevant, shown and named in the models' words ("I don't
    see a black mug. The closest I see is the black cup.": the captioner calls some mugs cups
    or glasses, bench --beyond seeds 2484 and 2495). Where a colour or a word it does not know
    is off ("the green mug", "the green elephant"), only that it is not seen."""
    said = wording.not_seen(text, result)
    near = next((c for c in result.candidates if c.relevant), None)
    if near is None or not set(result.fit.unsupported) <= _KINDS:
        return Reply(said, grounding=result)
    description = wording.in_their_words(m.grounder.ask(near.index).description, text)
    return Reply(f"{said} {wording.closest(description)}", Highlight.of(near), grounding=result)


def what_holding(m: DialogManager, u: Utterance) -> Reply:
    if m.holding is None:
        return Reply(wording.HOLDING_NOTHING)
    return Reply(wording.in_hand(m.held()))


def is_there(m: DialogManager, u: Utterance) -> Reply:
    text = u.target or "the object"
    if u.many:
        found = m.grounder.members(text)
        if not found:
            return Reply(wording.no_(wording.none_of(text)))
        return Reply(wording.yes_(wording.count(len(found), text)), highlights=_all(found))
    if _in_hand(m, text):
        return Reply(wording.yes_(wording.in_hand(m.held())))
    result = m.grounder.query(text)
    if result.target is None:
        return Reply(wording.no_(wording.not_seen(text, result)), grounding=result)
    description = wording.in_their_words(m.grounder.ask(result.target.index).description, text)
    say = wording.yes_(wording.i_see_one(description))
    return Reply(say, Highlight.of(result.target), grounding=result)


ANSWERS: dict[Intent, Callable[[DialogManager, Utterance], Reply]] = {
    Intent.WHAT_SEE: what_see,
    Intent.HOW_MANY: how_many,
    Intent.WHERE_IS: where_is,
    Intent.WHAT_HOLDING: what_holding,
    Intent.IS_THERE: is_there,
}
