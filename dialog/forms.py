"""The forms beyond a single pick or place: sets, taught names, "put it back" and questions.

    plural("all the red blocks")        # Plural("the red block", many=True, count=None)
    plural("both cups")                 # Plural("the cup", many=True, count=2)
    name_form("this is my mug")         # NameForm(key="my mug", about=None, taken_back=False)
    name_form("the red cup is mine")    # NameForm(key="my", about="the red cup", ...)
    question("how many cups are there") # (Intent.HOW_MANY, "the cup")

`dialog.parse` calls these before it looks for a pick or a place: which objects the words mean
is still the grounder's (a set: `DialogGrounder.members` of the singular description). A name is
an owner ("my", "anna's") and what they call it ("mug"); "my" before a word of the layout ("my
left", "my side") stays spatial.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

from grounding import CATEGORY_NAMES
from grounding.text import NUMBER_WORDS, SCENE_WORDS

if TYPE_CHECKING:
    from dialog.parse import Intent

NUMBERS = {
    "one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7, "eight": 8,
    "nine": 9, "ten": 10, "eleven": 11, "twelve": 12, "both": 2, "pair of": 2, "couple of": 2,
}  # fmt: skip
NUMBER_NAMES = {n: w for w, n in NUMBERS.items() if w.isalpha() and w != "both"}
# Words that say "every one of them" before a description ("all the", "each of the").
_QUANTIFIER = re.compile(
    r"^(?:(?:all|each|every|any|both)(?: of)?(?: the| these| those)?"
    r"(?: (?P<all_n>two|three|four|five|six|seven|eight|nine|ten|eleven|twelve))?"
    r"|(?:the|these|those) (?P<the_n>two|three|four|five|six|seven|eight|nine|ten|eleven|twelve)"
    r"|(?P<n>two|three|four|five|six|seven|eight|nine|ten|eleven|twelve|a pair of|a couple of))"
    r"(?: |$)"
)
ONE_BY_ONE = re.compile(r"\s*\b(one by one|one at a time|one after (the )?other)\b")
# Every category name and its plural ("glasses", "boxes", "coffee mugs"), to the singular.
_HEADS = sorted({n.split()[-1] for names in CATEGORY_NAMES.values() for n in names} | {"one"})


def plural_of(noun: str) -> str:
    """The plural of a noun ("box" -> "boxes", "cup" -> "cups")."""
    return noun + ("es" if re.search(r"(s|x|z|sh|ch)$", noun) else "s")


_SINGULAR = {plural_of(h): h for h in _HEADS}


@dataclass(frozen=True)
class Plural:
    """A description read for a set: `text` said of one of them ("the red block"), whether it
    means several (`many`: a quantifier or a plural noun), and the number said (None if none)."""

    text: str
    many: bool
    count: int | None = None


def plural(description: str) -> Plural:
    """`description` ("all the red blocks", "both cups", "the cans one by one") as a set: its
    first category noun in the singular; `many` when it is plural or quantified."""
    text = ONE_BY_ONE.sub("", description).strip()
    count: int | None = None
    quantified = False
    found = _QUANTIFIER.match(text)
    if found and found.group(0).strip():
        said = found.group(0).strip().split()
        if said[0] == "both":
            count = 2
        number = found.group("all_n") or found.group("the_n") or found.group("n")
        if number:
            count = NUMBERS[number.removeprefix("a ")]
        quantified = said[0] != "any" or len(said) > 1
        text = text[found.end() :].strip()
    words = text.split()
    many = quantified
    for i, word in enumerate(words):
        if word in _HEADS:
            break
        if word in _SINGULAR:
            words[i] = _SINGULAR[word]
            many = True
            break
    many = many or (quantified and count != 1)
    if not many:
        return Plural(description.strip(), False, count)
    rest = " ".join(words) or "one"
    if not re.match(r"^(the|a|an|this|that|my|your|our|[a-z]+'s)\b", rest):
        rest = "the " + rest
    return Plural(rest, True, count)


# --- names ------------------------------------------------------------------------------------

_OWNER = r"(?:my|mine|your|yours|our|ours|[a-z]+'s)"
_NAME = rf"(?P<owner>{_OWNER})(?: (?P<noun>[a-z' ]+?))?"
_THIS = r"(?:this|that|it)(?: one| thing| object)?"
_IS = r"(?:'s| is)(?: called| named)?"
_IS_NOT = r"(?:'s not| is not| isn't| s not| is no longer|'s no longer)"
_NAME_PATTERNS = (
    (re.compile(rf"^{_THIS}{_IS} {_NAME}$"), False, False),
    (re.compile(rf"^(?:call|name) {_THIS} {_NAME}$"), False, False),
    (re.compile(rf"^{_THIS}{_IS_NOT} {_NAME}(?: any more| anymore)?$"), True, False),
    (re.compile(rf"^forget {_NAME}$"), True, False),
    (re.compile(rf"^(?:call|name) (?P<about>(?:the|that|this) .+?) {_NAME}$"), False, True),
    (re.compile(rf"^(?P<about>the .+?) is (?:called |named )?{_NAME}$"), False, True),
    (re.compile(rf"^(?P<about>the .+?){_IS_NOT} {_NAME}(?: any more| anymore)?$"), True, True),
)
_OWN = {"mine": "my", "yours": "your", "ours": "our"}


@dataclass(frozen=True)
class NameForm:
    """A name taught or taken back: `key` as the dialogue keeps it ("my mug", "anna's cup"; the
    owner alone, "my", when they said "mine" and the object's own noun completes it), the
    description of the object (`about`; None: the one shown or held), `taken_back`."""

    key: str
    about: str | None
    taken_back: bool


def name_form(text: str) -> NameForm | None:
    """The name `text` teaches or takes back ("this is my mug", "the red cup is mine", "that is
    not anna's cup"), or None when it is no such sentence."""
    for pattern, taken_back, described in _NAME_PATTERNS:
        found = pattern.match(text)
        if not found:
            continue
        owner = found.group("owner")
        noun = (found.group("noun") or "").strip()
        if noun and noun.split()[-1] in SCENE_WORDS:
            return None  # "that is my left": the layout, not a name
        if owner in _OWN:
            owner = _OWN[owner]
            if noun:
                return None  # "this is mine cup" is no sentence we know
        about = found.group("about") if described else None
        if about is not None and not re.search(r"[a-z]", about.removeprefix("the ")):
            return None
        return NameForm(f"{owner} {noun}".strip(), about, taken_back)
    return None


# Words ending in 's that are no owner's ("it's my turn").
_NOT_OWNERS = frozenset((
    "it's", "that's", "what's", "let's", "here's", "there's", "where's", "who's", "he's",
    "she's",
))  # fmt: skip


def name_uses(text: str) -> list[tuple[str, str]]:
    """(owner, noun) of every name-like phrase in `text` ("pick up my mug": ("my", "mug")),
    the owner's word then the words up to a thing's noun; "my left" is the layout, not a name."""
    found: list[tuple[str, str]] = []
    words = text.split()
    for i, word in enumerate(words[:-1]):
        if not re.fullmatch(r"my|your|our|[a-z]+'s", word) or word in _NOT_OWNERS:
            continue
        rest = words[i + 1 : i + 4]
        for j, w in enumerate(rest):
            if w in SCENE_WORDS or w in ("own",):
                break
            head = _SINGULAR.get(w, w)
            if head in _HEADS and head != "one" or w in ("one", "thing"):
                found.append((word, " ".join([*rest[:j], head])))
                break
    return found


# --- put it back ------------------------------------------------------------------------------

_PUT_BACK = re.compile(
    r"^(?:(?:no|oh|oops|sorry|wait|actually)\b[, ]*)*"
    r"(?:(?:put|place|move|set|bring) (?P<what>.+?) back(?: where (?:it|they) (?:was|were)| "
    r"(?:to )?where (?:it|they) (?:was|were|came from)| in (?:its|their) place| again)?"
    r"|undo(?: that| it| the last (?:one|move|thing))?|take that back|put it where it was"
    r"|return (?P<what2>.+?)(?: to where it was| back)?)$"
)


def put_back(text: str) -> str | None:
    """The object words of "put it back" / "undo that" ("it" when none), None when not one."""
    found = _PUT_BACK.match(text)
    if not found:
        return None
    what = found.group("what") or found.group("what2") or "it"
    if re.search(r"\b(the|its|their|at|to|in)$", what):
        return None  # "... at the back": a place there, not "back where it was"
    return what


# --- questions about the table ----------------------------------------------------------------

_WHAT_SEE = (
    r"^(?:what|which (?:objects|things)) (?:do|can) you see(?: on the table| there| now)?",
    r"^what(?:'s| is| are| objects are| things are) (?:there|on the table|in front of you)",
    r"^(?:tell me |say )?what you see",
    r"^describe (?:the|what you see|the table|the scene).*",
    r"^what have we got",
    r"^list (?:the|all the) objects",
)
_WHAT_HOLDING = (
    r"^what (?:are|do) you (?:holding|have|carrying|got)(?: in your (?:hand|gripper))?",
    r"^what(?:'s| is) in your (?:hand|gripper)",
    r"^what did you pick up",
    r"^are you holding (?:anything|something)",
)
_HOW_MANY = (
    r"^how many (?P<x>.+?)(?: are there| do you see| can you see| are on the table| are here"
    r"| is there| there are| you see)?(?: on the table)?$",
    r"^count (?P<x2>.+)$",
)
_WHERE_IS = (r"^(?:where(?:'s| is| are)|show me|point (?:at|to) |which (?:one )?is) ?(?P<x>.+)$",)
_IS_THERE = (
    r"^(?:is there|are there|do you see|can you see|see|have you got|is there any) "
    r"(?P<x>.+?)(?: on the table| here| there)?$",
)
_QUESTIONS = (
    ("what_see", _WHAT_SEE), ("what_holding", _WHAT_HOLDING), ("how_many", _HOW_MANY),
    ("where_is", _WHERE_IS), ("is_there", _IS_THERE),
)  # fmt: skip
_COMPILED = tuple((kind, re.compile("|".join(forms))) for kind, forms in _QUESTIONS)


def question(text: str) -> tuple[Intent, str | None] | None:
    """(intent, description) of a question about the table ("where is the green ball":
    WHERE_IS, "the green ball"), None when `text` is none."""
    from dialog.parse import Intent

    for kind, pattern in _COMPILED:
        found = pattern.match(text)
        if not found:
            continue
        x = next((found.group(g) for g in ("x", "x2") if g in pattern.groupindex
                  and found.group(g)), None)  # fmt: skip
        return Intent(kind), x.strip() if x else None
    return None


__all__ = ["NUMBER_NAMES", "NUMBER_WORDS", "NameForm", "Plural", "name_form", "name_uses",
           "plural", "plural_of", "put_back", "question"]  # fmt: skip
