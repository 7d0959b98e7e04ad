"""Command and answer parsing: the ways people say pick, place, yes, no and corrections, typed or
as speech recognition prints them."""

from __future__ import annotations

import pytest

from dialog.parse import Intent, parse


@pytest.mark.parametrize(
    "text",
    [
        "pick up the red cup", "grab the red cup", "take the red cup", "pick the red cup up",
        "can you pick up the red cup", "get me the red cup", "please hand me the red cup",
        "Um, could you grab the red cup, please?", "PICK UP THE RED CUP",
        "okay robot pick up the red cup", "i want you to pick up the red cup",
        "fetch the red cup for me",
    ],
)  # fmt: skip
def test_pick_forms_leave_the_description_for_the_grounder(text: str) -> None:
    assert parse(text).intent is Intent.PICK
    assert parse(text).target == "the red cup"


@pytest.mark.parametrize(
    ("text", "relation", "place"),
    [
        ("put it in the blue bowl", "in", "the blue bowl"),
        ("put it inside the blue bowl", "in", "the blue bowl"),
        ("place it on the plate", "on", "the plate"),
        ("drop it in the mug", "in", "the mug"),
        ("put that in the blue bowl", "in", "the blue bowl"),
        ("put it on top of the box please", "on", "the box"),
        ("put it down on the plate", "on", "the plate"),
        ("place it on the plate on the left", "on", "the plate on the left"),
        ("put it in the bowl in front of the mug", "in", "the bowl in front of the mug"),
        ("into the bowl", "in", "the bowl"),
    ],
)
def test_place_forms_give_the_target_and_the_preposition(text, relation, place) -> None:
    u = parse(text)
    assert (u.intent, u.relation, u.place) == (Intent.PLACE, relation, place)


@pytest.mark.parametrize(
    ("text", "target", "place"),
    [
        ("pick up the red cup and put it in the bowl", "the red cup", "the bowl"),
        ("grab the cup then place it on the plate", "the cup", "the plate"),
        ("pick up the cup and then drop it in the mug", "the cup", "the mug"),
        ("put the red cup in the bowl", "the red cup", "the bowl"),
        ("put the cup on the left in the bowl", "the cup on the left", "the bowl"),
        ("put the cup in front of the bowl on a plate", "the cup in front of the bowl", "a plate"),
    ],
)  # fmt: skip
def test_combined_commands_pick_first_then_place(text, target, place) -> None:
    u = parse(text)
    assert (u.intent, u.target, u.place) == (Intent.PICK_PLACE, target, place)


def test_a_spatial_in_or_on_stays_part_of_the_description() -> None:
    assert parse("pick up the cup in front of the bowl").target == "the cup in front of the bowl"
    assert parse("pick up the cup on the left").target == "the cup on the left"


@pytest.mark.parametrize(
    "text", ["yes", "Yeah.", "yep", "correct", "that one", "right", "exactly", "yes please", "ok"]
)
def test_yes(text: str) -> None:
    assert parse(text).intent is Intent.YES


@pytest.mark.parametrize("text", ["no", "No!", "nope", "wrong", "not that one", "no no", "nah"])
def test_no(text: str) -> None:
    assert parse(text).intent is Intent.NO


@pytest.mark.parametrize("text", ["cancel", "stop", "start over", "never mind"])
def test_cancel(text: str) -> None:
    assert parse(text).intent is Intent.CANCEL


@pytest.mark.parametrize(
    ("text", "target"),
    [
        ("no, the one on the left", "the one on the left"),
        ("the other one", "the other one"),
        ("the bigger one", "the bigger one"),
        ("no I meant the blue one", "the blue one"),
        ("not that one, the red one", "the red one"),
        ("wrong, the cup behind the bowl", "the cup behind the bowl"),
    ],
)
def test_corrections_carry_the_refined_description(text: str, target: str) -> None:
    u = parse(text)
    assert (u.intent, u.target) == (Intent.CORRECTION, target)


@pytest.mark.parametrize("text", ["", "   ", "\n"])
def test_empty(text: str) -> None:
    assert parse(text).intent is Intent.EMPTY


@pytest.mark.parametrize("text", ["asdf qwerty", "sing a song", "42", "你好", "please", "um"])
def test_anything_else_is_other(text: str) -> None:
    assert parse(text).intent is Intent.OTHER


def test_parse_never_raises_on_odd_input() -> None:
    for text in ["\x00", "'''", "pick up", "put it", "put", "and", "x" * 10000, None]:
        parse(text)  # type: ignore[arg-type]
    assert parse("pick up").target is None and parse("put it").place is None


PP = Intent.PICK_PLACE


@pytest.mark.parametrize(
    ("text", "intent", "target", "place", "count"),
    [
        ("put all the red blocks in the bowl", PP, "the red block", "the bowl", None),
        ("put both cups on the plate", PP, "the cup", "the plate", 2),
        ("move every ball into the blue bowl", PP, "the ball", "the blue bowl", None),
        ("put the cans on the tray one by one", PP, "the can", "the tray", None),
        ("pick up all the cups", Intent.PICK, "the cup", None, None),
        ("grab the three glasses", Intent.PICK, "the glass", None, 3),
        ("take all of the boxes", Intent.PICK, "the box", None, None),
    ],
)  # fmt: skip
def test_sets_are_said_of_one_of_them(
    text: str, intent: Intent, target: str, place: str | None, count: int | None
) -> None:
    u = parse(text)
    assert (u.intent, u.target, u.place, u.many, u.count) == (intent, target, place, True, count)


@pytest.mark.parametrize(
    "text", ["pick up the red cup", "pick up the cup between the plates", "grab the glass"]
)
def test_one_object_is_no_set(text: str) -> None:
    assert not parse(text).many


@pytest.mark.parametrize(
    ("text", "intent", "name", "about"),
    [
        ("this is my mug", Intent.NAME, "my mug", None),
        ("that one is Anna's cup", Intent.NAME, "anna's cup", None),
        ("call this one Anna's cup", Intent.NAME, "anna's cup", None),
        ("this is mine", Intent.NAME, "my", None),
        ("the red cup is mine", Intent.NAME, "my", "the red cup"),
        ("the red cup is Anna's", Intent.NAME, "anna's", "the red cup"),
        ("the red cup is called Tom's cup", Intent.NAME, "tom's cup", "the red cup"),
        ("that is not my mug", Intent.UNNAME, "my mug", None),
        ("this isn't Anna's cup", Intent.UNNAME, "anna's cup", None),
        ("the red cup is not mine", Intent.UNNAME, "my", "the red cup"),
    ],
)
def test_names_taught_and_taken_back(
    text: str, intent: Intent, name: str, about: str | None
) -> None:
    u = parse(text)
    assert (u.intent, u.name, u.target) == (intent, name, about)


@pytest.mark.parametrize(
    "text", ["place those inside the bowl at the back", "put it in the box at the back"]
)
def test_at_the_back_is_a_place_not_put_back(text: str) -> None:
    assert parse(text).intent is not Intent.PUT_BACK


@pytest.mark.parametrize("text", ["that is my left", "the cup on my left", "that is not it"])
def test_my_of_the_layout_is_no_name(text: str) -> None:
    assert parse(text).intent not in (Intent.NAME, Intent.UNNAME)


@pytest.mark.parametrize(
    ("text", "what"),
    [("put it back", "it"), ("undo that", "it"), ("no, put it back where it was", "it"),
     ("put the cup back", "the cup"), ("oops, put that back", "that")],
)  # fmt: skip
def test_put_it_back(text: str, what: str) -> None:
    assert (parse(text).intent, parse(text).target) == (Intent.PUT_BACK, what)


@pytest.mark.parametrize(
    ("text", "intent", "target"),
    [
        ("what do you see?", Intent.WHAT_SEE, None),
        ("What's on the table?", Intent.WHAT_SEE, None),
        ("how many cups are there?", Intent.HOW_MANY, "the cup"),
        ("how many red blocks do you see", Intent.HOW_MANY, "the red block"),
        ("where is the green ball?", Intent.WHERE_IS, "the green ball"),
        ("show me the green ball", Intent.WHERE_IS, "the green ball"),
        ("where's my mug", Intent.WHERE_IS, "my mug"),
        ("what are you holding?", Intent.WHAT_HOLDING, None),
        ("is there a red cup?", Intent.IS_THERE, "a red cup"),
        ("are there any balls?", Intent.IS_THERE, "the ball"),
    ],
)
def test_questions_about_the_table(text: str, intent: Intent, target: str | None) -> None:
    u = parse(text)
    assert (u.intent, u.target) == (intent, target)
    assert u.intent.question
