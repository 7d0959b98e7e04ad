"""What the robot says: every sentence of the dialogue, and the phrases they are made of.

    prompt(None)                       # "What should I pick up?"
    not_seen("the yellow cup", result) # "I don't see a yellow cup."
    in_their_words("Do you mean the yellow cube?", "pick up the yellow block")

The manager (dialog.manager) decides; this module only words. `held` is how the robot names
what it holds ("the red cup", or "what I am holding" before it knows).
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Sequence

from dialog.forms import NUMBER_NAMES, plural_of
from dialog.parse import normalise
from dialog.protocols import ActionResult
from grounding import CATEGORY_NAMES, GroundingResult, tokenize

EXAMPLES = "for example 'pick up the red cup' or 'put it in the bowl'"
# Words that end a noun phrase when naming what is missing ("the cup left of the bowl").
_PHRASE_BREAK = {
    "the", "a", "an", "of", "to", "left", "right", "next", "near", "behind", "in", "on", "front",
    "back", "which", "that", "is", "with", "by", "beside", "close", "from", "far", "side", "your",
    "me", "and", "or", "it", "one", "at", "top", "under", "over", "than", "most", "very",
}  # fmt: skip
_NUMBERS = {"two", "three", "four", "five", "both", "all"}


def missing(text: str, unsupported: Sequence[str]) -> str:
    """What to say is not there: the noun phrases of `text` around its unsupported words ("a
    yellow cup"), or the whole description when no word is named."""
    words = normalise(text).split()
    phrases: list[str] = []
    for word in unsupported:
        w = normalise(word)
        if w not in words:
            continue
        i = words.index(w)
        start, end = i, i + 1
        while start > 0 and w not in _NUMBERS and words[start - 1] not in _PHRASE_BREAK:
            start -= 1
        while end < len(words) and words[end] not in _PHRASE_BREAK:
            end += 1
        # "two bowls" takes no article; "the red cup" does.
        phrase = " ".join(words[start:end]) if w in _NUMBERS else an(" ".join(words[start:end]))
        if phrase not in phrases:
            phrases.append(phrase)
    if not phrases:
        rest = re.sub(r"^(the|a|an|that|this) ", "", " ".join(words))
        phrases = [an(rest) if rest else "anything like that"]
    return " or ".join(phrases)


def not_seen(text: str, result: GroundingResult) -> str:
    """The sentence for a `text` nothing fits: what is `missing`, or, with nothing on the
    table at all (no proposal), that."""
    if not result.candidates:
        return "I don't see anything on the table."
    return f"I don't see {missing(text, result.fit.unsupported)}."


def in_their_words(question: str, said: str) -> str:
    """`question` with each category's names replaced by the one the person used for it, else
    by its plain name ("the yellow cube" -> "the yellow block" after "pick up the yellow
    block"; "the purple package" -> "the purple box"): the captioner picks among synonyms as
    its training drew them, and people expect to hear their own word back."""
    said = " ".join(tokenize(said))  # the modal "can" read as "could"
    for names in CATEGORY_NAMES.values():
        longest_first = sorted(names, key=len, reverse=True)
        said_as = (n for n in longest_first if re.search(rf"\b{n}(e?s)?\b", said))
        theirs = next(said_as, names[0])
        for name in longest_first:
            if name not in theirs:
                question = re.sub(rf"\b{name}\b", theirs, question)
    return question


def an(phrase: str) -> str:
    """The phrase with its indefinite article."""
    return f"{'an' if phrase[0] in 'aeiou' else 'a'} {phrase}"


def reason(result: ActionResult) -> str:
    """A skill's reason as a clause to go after a colon."""
    return (result.reason or "I don't know why").rstrip(".")


def held_name(caption: str | None) -> str:
    """How the robot names what it holds: "the red cup", or "what I am holding"."""
    return f"the {caption}" if caption else "what I am holding"


def prompt(held: str | None, examples: bool = False) -> str:
    """What the robot asks for next: where to put `held`, or (holding nothing, None) what to
    pick up, with `examples` of commands."""
    if held is not None:
        return f"Where should I put {held}?"
    return f"What should I pick up{', ' + EXAMPLES if examples else ''}?"


def unsure(question: str) -> str:
    """A question asked about a candidate the grounder is not sure of."""
    return "I am not sure, but " + question[0].lower() + question[1:]


def no_other_candidate(text: str, rejected: int) -> str:
    """Every candidate of `text` was rejected (`rejected` of them)."""
    tried = "the one I showed" if rejected == 1 else "those"
    return f"I have no other candidate for '{text}' than {tried}. Could you say it another way?"


# The replies that say why nothing happened: the state stays or returns to awaiting a command.
GOODBYE = "Goodbye."
ASK_PICK = "What should I pick up?"
NOT_HOLDING = "I am not holding anything. What should I pick up?"


def already_holding(held: str, then: str) -> str:
    return f"I am already holding {held}. {then}"


def where_to_put(held: str) -> str:
    return f"Where should I put {held}?"


def nothing_asked(then: str) -> str:
    return f"I have not asked anything. {then}"


def nothing_to_cancel(then: str) -> str:
    return f"Okay, nothing to cancel. {then}"


def not_heard(then: str) -> str:
    return f"I did not hear anything. {then}"


CAN_DO = (
    "I can pick things up and put them on or in others, put them back, learn names ('this is "
    "my mug') and answer 'what do you see?', 'how many cups are there?' or 'where is the red "
    "cup?'."
)


def not_understood(text: str, then: str) -> str:
    """Words that are none of the commands: what the robot can do instead."""
    return f"Sorry, I did not understand '{text}'. {CAN_DO} {then}"


def stopped(then: str) -> str:
    return f"Okay, I stopped. {then}"


def answer_please(question: str) -> str:
    return f"Please answer yes or no, or tell me which one you mean. {question}"


def sorry(why: object, then: str | None = None) -> str:
    """An apology for input the dialogue could not take (`then`: what it asks for next)."""
    return f"Sorry, {why}" if then is None else f"Sorry, {why} {then}"


def went_wrong(exc: Exception, then: str) -> str:
    return f"Sorry, something went wrong ({exc}). {then}"


# The replies of acting on a confirmed candidate (`name`: its caption in the person's words).
def no_depth(name: str, then: str) -> str:
    return f"I cannot tell where the {name} is (no depth there). {then}"


def not_grasped(why: str, then: str) -> str:
    return f"I could not grasp it: {why}. {then}"


def have_it(name: str, then: str) -> str:
    return f"I have the {name}. {then}"


def picked_up(name: str) -> str:
    return f"I picked up the {name}. Where should I put it?"


def cannot_put(held: str, why: str, then: str) -> str:
    return f"I cannot put {held} there: {why}. {then}"


def placed(held: str, relation: str, name: str, then: str) -> str:
    return f"Done: {held} is {relation} the {name}. {then}"


def not_placed(relation: str, name: str, why: str, then: str) -> str:
    return f"I could not put it {relation} the {name}: {why}. {then}"


# --- sets ("Do you mean these three red blocks?") ----------------------------------------------
WHICH_OF_THEM = "Which of them do you mean? You can say, for example, 'not the small one'."
WHERE_TO_PUT_THEM = "I can hold one thing at a time. Where should I put them?"
NONE_LEFT = "Then none of them is left."
DROPPED_ANOTHER = "Then I left out the wrong one."
ONE_MORE = "Then perhaps I missed one."
_ORDINALS = ("first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth",
             "ninth", "tenth", "eleventh", "twelfth")  # fmt: skip


def number(n: int) -> str:
    """A count in words ("three"), in digits past twelve."""
    return NUMBER_NAMES.get(n, str(n))


def many(text: str, n: int = 2) -> str:
    """A singular description ("the red block left of the bowl") of `n` things, without its
    article: "red blocks left of the bowl" (n = 1: "red block left of the bowl")."""
    words = re.sub(r"^(the|a|an|any|this|that) ", "", normalise(text)).split()
    heads = {name.split()[-1] for names in CATEGORY_NAMES.values() for name in names} | {"one"}
    for i, w in enumerate(words):
        if w in heads:
            if n != 1:
                words[i] = plural_of(w)
            break
    return " ".join(words) or ("things" if n != 1 else "thing")


def these(n: int, text: str) -> str:
    return (
        f"Do you mean these {number(n)} {many(text, n)}?"
        if n != 1
        else (f"Do you mean this {many(text, 1)}?")
    )


def none_of(text: str) -> str:
    return f"I don't see any {many(text)}."


def only_one(text: str) -> str:
    return f"I see only one {many(text, 1)}."


def not_that_many(n: int, said: int, text: str) -> str:
    return f"I see {number(n)} {many(text, n)}, not {number(said)}."


def not_among(text: str) -> str:
    return f"I don't see {missing(text, [])} among them."


def set_placed(
    done: int, n: int, text: str, relation: str, where: str, missed: Sequence[tuple[int, str, str]]
) -> str:
    """How a set's place went: all of them, or how many and why each other one is not there
    (`missed`: (its index in the set, its name, why))."""
    if done == n:
        lead = "Both" if n == 2 else f"All {number(n)}"
        return f"{lead} {many(text, n)} are {relation} the {where}."
    verb = "is" if done == 1 else "are"
    head = f"{number(done).capitalize()} of {number(n)} {verb}" if done else "None of them is"
    why = " ".join(
        f"The {_ORDINALS[k] if k < len(_ORDINALS) else str(k + 1)} (the {name}) is not: {w}."
        for k, name, w in missed
    )
    return f"{head} {relation} the {where}. {why}"


# --- names ("this is my mug") --------------------------------------------------------------------
NOT_IDENTIFIED = "I cannot tell which object that is."


def named(what: str, name: str, then: str | None = None) -> str:
    return f"Okay, {what} is {name}." + (f" {then}" if then else "")


def which_to_name(name: str) -> str:
    return (f"Which one is {name}? Ask me where it is first ('where is the red cup?') and "
            "then tell me, or describe it: 'the red cup is mine'.")  # fmt: skip


def no_such_name(name: str) -> str:
    return f"I did not know which one is {name}."


def forgot_name(name: str) -> str:
    return f"Okay, I will forget that it is {name}."


def named_question(name: str) -> str:
    """The question about a named object: the name says what it is (stage 1 may caption a
    block in a bowl "cup"), the highlight where."""
    return f"Do you mean {name}, the one I show?"


def here_is(name: str) -> str:
    return f"Here is {name}."


def holding_named(name: str, then: str) -> str:
    return f"I am holding {name}. {then}"


def lost_named(name: str, then: str) -> str:
    return f"{not_seen_any_more(name)} {then}"


def unknown_name(name: str, said: str) -> str:
    return f"I don't know which one is {name} yet. Show it to me and say 'this is {said}'."


# --- put it back ---------------------------------------------------------------------------------
def nothing_moved(then: str) -> str:
    return f"I have not moved anything yet. {then}"


def lost_moved(name: str, then: str) -> str:
    return f"I don't know where the {name} is now. {then}"


def back(name: str, then: str) -> str:
    return f"Done: the {name} is back where it was. {then}"


def back_near(name: str, off: float, then: str) -> str:
    """Put down `off` m from where it was picked: its spot is taken."""
    return (
        f"Its place is taken: I put the {name} down {off * 100:.0f} cm from where it was, "
        f"as near as is free. {then}"
    )


def not_picked_again(result: ActionResult) -> str:
    return f"I could not pick it up from where it is ({reason(result)})"


def not_back(name: str, why: str, then: str) -> str:
    return f"I could not put the {name} back: {why}. {then}"


# --- questions about the table -------------------------------------------------------------------
HOLDING_NOTHING = "I am not holding anything."


def i_see(things: Sequence[tuple[str | None, str]]) -> str:
    """What is on the table ("I see two yellow bottles, a red cup and a purple box."):
    `things` (colour or None, category) grouped by category, most first; a category's colours
    are said when each of them has one ("a gray bottle, a white bottle"), else it is counted
    whole ("three bowls")."""
    if not things:
        return "I don't see anything on the table."
    kinds = Counter(category for _, category in things)
    groups: Counter[str] = Counter()
    for colour, category in things:
        coloured = all(c for c, k in things if k == category)
        groups[f"{colour} {category}" if coloured else category] += 1
    order = sorted(groups, key=lambda g: (-kinds[g.split()[-1]], g.split()[-1], -groups[g]))
    parts = [f"{number(groups[g])} {many(g, groups[g])}" if groups[g] > 1 else an(g) for g in order]
    listed = parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]
    return f"I see {listed}."


def i_see_one(description: str) -> str:
    return f"I see {description}."


def count(n: int, text: str) -> str:
    return f"I see {number(n)} {many(text, n)}." if n else none_of(text)


def not_seen_any_more(name: str) -> str:
    return f"I don't see {name} any more."


def it_is(description: str) -> str:
    return f"It is {description}."


def closest(description: str) -> str:
    return f"The closest I see is {description}."


def in_hand(held: str) -> str:
    return f"I am holding {held}."


def _after_comma(sentence: str) -> str:
    return sentence if sentence.startswith("I ") else sentence[0].lower() + sentence[1:]


def yes_(sentence: str) -> str:
    return "Yes, " + _after_comma(sentence)


def no_(sentence: str) -> str:
    return "No, " + _after_comma(sentence)
