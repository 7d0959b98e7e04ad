"""One test per row of the dialogue's transition table (dialog.manager.TABLE): the manager is
brought into the row's state on scene 1 of 6 objects (1 purple bowl, 2 yellow block, 3 white
bowl, 4-6 red, purple and blue bottles) with the real networks and the simulated arm, then
hears an utterance of the row's intent; the test checks the state it moves to and what it says.
A set is confirmed as "all the bottles"; names, "put it back" and the questions about the table
are answered in every state (a question of the robot's own that is open stays open).
"""

from __future__ import annotations

from collections.abc import Callable

import pytest

from dialog import Intent, State, Turn
from dialog.manager import TABLE
from dialog.parse import parse

BLOCK = 2
A, C, P, D = State.AWAIT_COMMAND, State.CONFIRM_PICK, State.CONFIRM_PLACE, State.DONE
S, W = State.CONFIRM_SET, State.AWAIT_SET_PLACE

# What the person says for each intent; a correction is a bare description while no question is
# open, a refinement of the one asked about otherwise.
SAID = {
    Intent.PICK: "pick up the yellow block",
    Intent.PICK_PLACE: "pick up the yellow block and put it in the white bowl",
    Intent.PLACE: "put it in the white bowl",
    Intent.YES: "yes",
    Intent.NO: "no",
    Intent.CANCEL: "cancel",
    Intent.BYE: "bye",
    Intent.EMPTY: "",
    Intent.OTHER: "sing me a song",
    Intent.NAME: "this is mine",
    Intent.UNNAME: "that is not my bottle",
    Intent.PUT_BACK: "put it back",
    Intent.WHAT_SEE: "what do you see?",
    Intent.WHAT_HOLDING: "what are you holding?",
    Intent.HOW_MANY: "how many bottles are there?",
    Intent.WHERE_IS: "where is the yellow block?",
    Intent.IS_THERE: "is there a yellow block?",
}
CORRECTION = {A: "the yellow block", D: "the yellow block", C: "no, the one on the left",
              P: "no, the white one", S: "not the blue one", W: "the white bowl"}  # fmt: skip
# What a question about the table says first, in any state.
ANSWER = {
    Intent.WHAT_SEE: "I see",
    Intent.HOW_MANY: "I see three bottles.",
    Intent.WHERE_IS: "It is the yellow block",
    Intent.IS_THERE: "Yes, I see the yellow block",
}

# (state, intent) -> (the state it moves to, words of the reply). While a pick is confirmed
# nothing is held; while a place is confirmed the yellow block is.
EXPECTED: dict[tuple[State, Intent], tuple[State, str]] = {
    **{
        (state, intent): row
        for state in (A, D)
        for intent, row in {
            Intent.PICK: (C, "Do you mean"),
            Intent.PICK_PLACE: (C, "Do you mean"),
            Intent.PLACE: (A, "I am not holding anything."),
            Intent.CORRECTION: (C, "Do you mean"),
            Intent.YES: (A, "I have not asked anything."),
            Intent.NO: (A, "I have not asked anything."),
            Intent.CANCEL: (A, "Okay, nothing to cancel."),
            Intent.BYE: (D, "Goodbye."),
            Intent.EMPTY: (A, "I did not hear anything."),
            Intent.OTHER: (A, "Sorry, I did not understand 'sing me a song'."),
        }.items()
    },
    (C, Intent.YES): (A, "I picked up the"),
    (C, Intent.NO): (C, "Do you mean"),
    (C, Intent.CORRECTION): (C, "Do you mean"),
    (C, Intent.CANCEL): (A, "Okay, I stopped."),
    (C, Intent.PICK): (C, "Do you mean"),
    (C, Intent.PICK_PLACE): (C, "Do you mean"),
    (C, Intent.PLACE): (A, "I am not holding anything."),
    (C, Intent.BYE): (D, "Goodbye."),
    (C, Intent.EMPTY): (C, "Please answer yes or no"),
    (C, Intent.OTHER): (C, "Please answer yes or no"),
    (P, Intent.YES): (A, "Done: the"),
    (P, Intent.NO): (P, "Do you mean"),
    (P, Intent.CORRECTION): (P, "Do you mean"),
    (P, Intent.CANCEL): (A, "Okay, I stopped. Where should I put the"),
    (P, Intent.PICK): (A, "I am already holding the"),
    (P, Intent.PICK_PLACE): (A, "I am already holding the"),
    (P, Intent.PLACE): (P, "Do you mean"),
    (P, Intent.BYE): (D, "Goodbye."),
    (P, Intent.EMPTY): (P, "Please answer yes or no"),
    (P, Intent.OTHER): (P, "Please answer yes or no"),
    (S, Intent.YES): (W, "I can hold one thing at a time. Where should I put them?"),
    (S, Intent.NO): (S, "Then perhaps I missed one."),
    (S, Intent.CORRECTION): (S, "Do you mean these two bottles?"),
    (S, Intent.CANCEL): (A, "Okay, I stopped."),
    (S, Intent.PICK): (C, "Do you mean"),
    (S, Intent.PICK_PLACE): (C, "Do you mean"),
    (S, Intent.PLACE): (A, "I am not holding anything."),
    (S, Intent.BYE): (D, "Goodbye."),
    (S, Intent.EMPTY): (S, "Please answer yes or no"),
    (S, Intent.OTHER): (S, "Please answer yes or no"),
    **{
        (W, i): (W, "Where should I put them?")
        for i in (Intent.YES, Intent.NO, Intent.EMPTY, Intent.OTHER)
    },
    (W, Intent.PLACE): (P, "Do you mean"),
    (W, Intent.CORRECTION): (P, "Do you mean"),
    (W, Intent.CANCEL): (A, "Okay, I stopped."),
    (W, Intent.PICK): (C, "Do you mean"),
    (W, Intent.PICK_PLACE): (C, "Do you mean"),
    (W, Intent.BYE): (D, "Goodbye."),
    # Said anywhere: an open question stays open (asked again after the answer).
    **{
        (state, intent): (state if state in (C, P, S, W) else A, words)
        for state in State
        for intent, words in ANSWER.items()
    },
    # While the block is held it is where the robot says it is.
    (P, Intent.WHERE_IS): (P, "I am holding the yellow block."),
    (P, Intent.IS_THERE): (P, "Yes, I am holding the yellow block."),
    **{
        (state, Intent.WHAT_HOLDING): (
            state if state in (C, P, S, W) else A,
            "I am holding the" if state is P else "I am not holding",
        )
        for state in State
    },
    **{
        (state, Intent.UNNAME): (state if state in (C, P, S, W) else A, "I did not know which one")
        for state in State
    },
    # "this is mine": the candidate asked about, or the held block; with none shown, which?
    **{
        (state, Intent.NAME): (
            state if state in (C, P, S, W) else A,
            "Okay, that is your" if state in (C, P) else "Which one is",
        )
        for state in State
    },
    # "put it back": the held block goes back; with nothing moved yet, that is said.
    **{
        (state, Intent.PUT_BACK): (
            A,
            "is back where it was" if state is P else "I have not moved anything yet.",
        )
        for state in State
    },
}


def test_the_table_has_a_row_for_every_state_and_intent() -> None:
    assert set(TABLE) == {(s, i) for s in State for i in Intent} == set(EXPECTED)


def _into(s, state: State) -> Turn:
    """Brings the dialogue into `state`: a pick asked about among the bottles, or the yellow
    block picked and a place asked about among the bowls, or goodbye said."""
    if state is C:
        return s.say("pick up the bottle")
    if state is P:
        turn = s.answer_until(s.say("pick up the yellow block"), BLOCK)
        assert turn.holding == BLOCK
        return s.say("put it in the bowl")
    if state in (S, W):
        turn = s.say("pick up all the bottles")
        return s.say("yes") if state is W else turn
    return s.say("bye") if state is D else s.opening


@pytest.mark.parametrize(
    ("state", "intent"), sorted(EXPECTED, key=lambda k: (list(State).index(k[0]), k[1].value))
)
def test_row(dialog: Callable, state: State, intent: Intent) -> None:
    s = dialog(1)
    before = _into(s, state)
    assert before.state is state and s.manager.state is state, before.say
    text = CORRECTION[state] if intent is Intent.CORRECTION else SAID[intent]
    assert parse(text).intent is intent
    turn = s.say(text)
    after, words = EXPECTED[state, intent]
    assert turn.state is after, turn.say
    assert words in turn.say, turn.say
    assert turn.to_json()["state"] == after.contract
    if after is S:
        assert len(turn.highlights) >= 2 and turn.highlight is None
    elif after.confirming:
        assert turn.highlight is not None
    if after in (C, P) and state in (C, P) and intent is Intent.NO:
        assert turn.highlight != before.highlight  # "no" moves on
    if intent is Intent.YES and state in (C, P):
        assert turn.action is not None and turn.action.ok
    if intent.question or intent in (Intent.NAME, Intent.UNNAME):
        assert turn.action is None  # the arm does not act on them
        if state.keeps_task:  # the open question is asked again, the same thing shown
            assert turn.highlight == before.highlight and turn.highlights == before.highlights
