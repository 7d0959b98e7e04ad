"""Beyond one object per command (issue 31), through DialogManager with the real networks and the
simulated arm: sets, taught names, "put it back" and questions about the table.

Scene 1 of 6 objects: 1 purple bowl, 2 yellow block, 3 white bowl, 4-6 red, purple and blue
bottles. Scene 0 of 8: 1 pink plate, 2 gray bottle, 3 red bowl, 4 blue ball, 5 gray bowl,
6 black bowl, 7 purple ball, 8 white bottle.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable

import numpy as np
import pybullet as p
import pytest

from app.bridge import is_object
from dialog import State, Turn
from dialog.wording import CAN_DO
from sim.mico import HOME

BOWL, BLOCK, WHITE_BOWL, RED, PURPLE, BLUE = 1, 2, 3, 4, 5, 6
BOTTLES = {RED, PURPLE, BLUE}


def _shown(s, turn: Turn) -> set[int]:
    """The scene ids of the objects a turn's set highlights."""
    objects = s.objects()
    return {o["id"] for h in turn.highlights for o in objects if is_object(h.box, o)}


def test_a_set_is_shown_at_once_narrowed_and_asked_where(dialog: Callable) -> None:
    s = dialog(1)
    turn = s.say("pick up all the bottles")
    assert turn.state is State.CONFIRM_SET and turn.say == "Do you mean these three bottles?"
    assert _shown(s, turn) == BOTTLES and turn.highlight is None
    line = turn.to_json()
    assert len(line["highlights"]) == 3 and set(line["highlights"][0]) == {"box", "centroid",
                                                                           "caption"}  # fmt: skip
    turn = s.say("no")  # perhaps one is missing: the next likeliest is added
    assert turn.say == "Then perhaps I missed one. Do you mean these four bottles?", turn.say
    assert turn.state is State.CONFIRM_SET and _shown(s, turn) > BOTTLES
    turn = s.say("no")  # not that either: the set as it was, and which of them
    assert "Which of them" in turn.say and _shown(s, turn) == BOTTLES
    turn = s.say("not the blue one")
    assert _shown(s, turn) == {RED, PURPLE}, turn.say
    turn = s.say("yes")
    assert turn.state is State.AWAIT_SET_PLACE and "Where should I put them?" in turn.say
    assert turn.to_json()["state"] == "await_command" and s.robot.robot.holding is None


def test_no_to_a_set_narrowed_wrongly_drops_the_next_one_the_words_may_mean(
    dialog: Callable,
) -> None:
    # Scene 2573 of 8: 4 red bottle, 5 green bottle, 7 a pink cup two thirds hidden, which the
    # models take for a third bottle; of "not the pink one" they first drop the red bottle.
    s = dialog(2573, 8)
    turn = s.say("put both bottles on the plate")
    assert _shown(s, turn) == {4, 5, 7} and turn.say.startswith("I see three bottles, not two.")
    turn = s.say("not the pink one")
    assert _shown(s, turn) == {5, 7}, turn.say
    turn = s.say("no")
    assert turn.state is State.CONFIRM_SET and _shown(s, turn) == {4, 5}, turn.say
    assert turn.say == "Then I left out the wrong one. Do you mean these two bottles?"
    turn = s.say("no")  # the green bottle is the last the words may mean
    assert _shown(s, turn) == {4, 7}, turn.say
    turn = s.say("no")  # nothing else: which of them, then
    assert "Which of them" in turn.say and _shown(s, turn) == {4, 7}


def test_no_to_a_set_narrowed_by_only_adds_nothing_back(dialog: Callable) -> None:
    s = dialog(1)
    s.say("pick up all the bottles")
    turn = s.say("only the red one")
    assert _shown(s, turn) == {RED}, turn.say
    turn = s.say("no")
    assert "Which of them" in turn.say and _shown(s, turn) == {RED}, turn.say


def test_no_to_a_set_as_first_shown_adds_the_next_likeliest(dialog: Callable) -> None:
    # Scene 2596 of 8: mugs 1 yellow, 2 blue, 3 purple, 8 gray; the models caption the blue one
    # "blue glass" and leave it out of "every mug".
    s = dialog(2596, 8)
    turn = s.say("move every mug onto the plate")
    assert _shown(s, turn) == {1, 3, 8}, turn.say
    turn = s.say("no")
    assert turn.say == "Then perhaps I missed one. Do you mean these four mugs?"
    assert turn.state is State.CONFIRM_SET and _shown(s, turn) == {1, 2, 3, 8}


def test_no_to_the_only_one_a_plural_fits_shows_the_next_likeliest_with_it(
    dialog: Callable,
) -> None:
    # Scene 2440 of 8: 2 orange mug, 5 purple mug; the models judge only the purple one a mug.
    s = dialog(2440, 8)
    turn = s.say("move every mug on the plate")
    assert turn.say.startswith("I see only one mug.") and s.shows(turn, 5)
    turn = s.say("no")
    assert turn.state is State.CONFIRM_SET and _shown(s, turn) == {2, 5}, turn.say
    assert turn.say == "Do you mean these two mugs?"


def test_a_plural_that_fits_one_object_or_none_says_so(dialog: Callable) -> None:
    s = dialog(1)
    turn = s.say("pick up all the blocks")
    assert turn.say.startswith("I see only one block.") and turn.state is State.CONFIRM_PICK
    assert s.shows(turn, BLOCK)
    turn = s.say("put both balls in the bowl")
    assert turn.say.startswith("I don't see any balls.") and turn.action is None


def test_a_set_is_placed_one_by_one_and_each_is_reported(dialog: Callable) -> None:
    s = dialog(0, 8)
    turn = s.say("put all the balls in the gray bowl")
    assert _shown(s, turn) == {4, 7}, turn.say
    turn = s.answer_until(s.say("yes"), 5)
    picks = [a for a in turn.actions if a.type == "pick"]
    assert {a.object_id for a in picks if a.ok} == {4, 7}, turn.say
    placed = {a.object_id for a in turn.actions if a.type == "place" and a.ok}
    line = json.loads(json.dumps(turn.to_json()))
    assert line["action"] == line["actions"][-1] and len(line["actions"]) == len(turn.actions)
    # What it says is what the simulator shows: each ball in the bowl or said not to be.
    inside = {i for i in (4, 7) if _rests_in(s, i, 5)}
    said = 2 if turn.say.startswith("Both") else int(turn.say.startswith("One of two"))
    assert len(inside) == said, turn.say
    assert inside <= placed


def _rests_in(s, object_id: int, target_id: int) -> bool:
    """Whether the object lies within the target's footprint, above its base (simulator)."""
    o, t = s.obj(object_id), s.obj(target_id)
    gap = np.linalg.norm(np.subtract(o["position"][:2], t["position"][:2]))
    return bool(gap < 0.5 * max(t["dims"][:2]) and o["position"][2] > t["position"][2] - 0.01)


def test_a_taught_name_follows_its_object_and_can_be_taken_back(dialog: Callable) -> None:
    s = dialog(1)
    turn = s.say("where is the yellow block?")
    assert s.shows(turn, BLOCK) and turn.say.startswith("It is the yellow block")
    turn = s.say("this is my block")
    assert turn.to_json()["names"] == {"my block": BLOCK} and "your block" in turn.say
    s.answer_until(s.say("pick up the yellow block"), BLOCK)
    turn = s.answer_until(s.say("put it in the white bowl"), WHITE_BOWL)
    assert turn.action is not None and turn.action.ok, turn.say
    turn = s.say("where is my block?")
    assert s.shows(turn, BLOCK), turn.say
    assert turn.to_json()["names"] == {"my block": BLOCK}
    turn = s.say("pick up my block")
    assert turn.state is State.CONFIRM_PICK and s.shows(turn, BLOCK)
    assert turn.say.startswith("Do you mean your block")
    s.say("cancel")
    turn = s.say("pick up the bottle on my left")  # "my left" is the layout, no name
    assert turn.state is State.CONFIRM_PICK and "your" not in turn.say
    s.say("cancel")
    turn = s.say("that is not my block")
    assert "names" not in turn.to_json() and "forget" in turn.say
    turn = s.say("give me my block")
    assert turn.say.startswith("I don't know which one is your block yet")
    assert turn.action is None and turn.highlight is None


def test_a_name_taught_with_a_description_or_while_held(dialog: Callable) -> None:
    s = dialog(1)
    turn = s.say("the red bottle is mine")
    assert turn.to_json()["names"] == {"my bottle": RED}, turn.say
    s.answer_until(s.say("pick up the yellow block"), BLOCK)
    turn = s.say("call this one anna's block")
    assert turn.to_json()["names"] == {"my bottle": RED, "anna's block": BLOCK}, turn.say


def test_put_it_back_returns_the_last_object_moved(dialog: Callable) -> None:
    s = dialog(4, 8)  # 4 green block, 5 and 8 purple plates
    start = np.array(s.obj(4)["position"])
    turn = s.say("put it back")
    assert turn.say.startswith("I have not moved anything yet") and turn.action is None
    s.answer_until(s.say("pick up the green block"), 4)
    turn = s.say("undo that")  # held: put down where it was picked from
    assert "is back where it was" in turn.say and turn.holding is None, turn.say
    assert np.linalg.norm(np.subtract(s.obj(4)["position"][:2], start[:2])) < 0.02
    s.answer_until(s.say("pick up the green block"), 4)
    turn = s.answer_until(s.say("put it on the purple plate"), 5)
    assert turn.action is not None and turn.action.ok, turn.say
    turn = s.say("no, put it back where it was")  # let go: picked again, then put down
    assert "is back where it was" in turn.say, turn.say
    assert [a.type for a in turn.actions] == ["pick", "place"] and turn.holding is None
    now = np.array(s.obj(4)["position"])
    assert np.linalg.norm(now[:2] - start[:2]) < 0.02


def test_put_back_where_the_place_is_taken_says_how_far_from_it(dialog: Callable) -> None:
    # bench --beyond seed 2409: with its spot taken, a bowl was put down at the nearest free
    # spot 20 cm away, and the robot said it was back where it was.
    s = dialog(4, 8)  # 4 green block, 5 and 8 purple plates
    start = np.array(s.obj(4)["position"])
    s.answer_until(s.say("pick up the green block"), 4)
    plate = s.world.bodies[5]
    _, orn = p.getBasePositionAndOrientation(plate, physicsClientId=s.world.client)
    spot = [float(start[0]), float(start[1]), float(s.obj(5)["position"][2])]
    p.resetBasePositionAndOrientation(plate, spot, orn, physicsClientId=s.world.client)
    turn = s.say("put it back")
    assert turn.action is not None and turn.action.ok and turn.holding is None, turn.say
    off = np.linalg.norm(np.subtract(s.obj(4)["position"][:2], start[:2]))
    assert off > 0.02
    assert turn.say.startswith("Its place is taken: I put the ") and "back where" not in turn.say
    assert f" down {off * 100:.0f} cm from where it was" in turn.say, turn.say


def test_questions_about_the_table_do_not_move_the_arm(dialog: Callable) -> None:
    s = dialog(1)
    before = {o["id"]: o["position"] for o in s.objects()}
    turn = s.say("how many bottles are there?")
    assert turn.say.startswith("I see three bottles.") and _shown(s, turn) == BOTTLES
    turn = s.say("what do you see?")
    for name in ("bowl", "block", "bottle"):
        assert re.search(rf"\b{name}s?\b", turn.say), turn.say
    assert len(turn.highlights) == 6
    assert s.say("what are you holding?").say.startswith("I am not holding anything.")
    turn = s.say("is there a red cup?")
    assert turn.say.startswith("No, I don't see a red cup.") and turn.highlight is None
    turn = s.say("is there a yellow block?")
    assert turn.say.startswith("Yes, I see the yellow block") and s.shows(turn, BLOCK)
    for text in ("where is the purple bottle?", "show me the purple bottle"):
        turn = s.say(text)
        assert s.shows(turn, PURPLE) and turn.say.startswith("It is the "), turn.say
    assert all(t.action is None for t in [turn])
    after = {o["id"]: o["position"] for o in s.objects()}
    assert all(np.allclose(before[i], after[i], atol=1e-4) for i in before)


def test_where_is_what_nothing_fits_shows_the_closest_and_says_so(dialog: Callable) -> None:
    # Scene 2495 of 8: 6 a blue mug, which the models caption "blue glass"; 3 a pink block.
    s = dialog(2495, 8)
    turn = s.say("where is the blue mug?")
    assert turn.say.startswith("I don't see a blue mug. The closest I see is the "), turn.say
    assert s.shows(turn, 6) and turn.action is None
    for text in ("where is the green mug?", "where is the blue elephant?"):  # a word is off
        turn = s.say(text)
        assert turn.say.startswith("I don't see a") and "closest" not in turn.say, turn.say
        assert turn.highlight is None


@pytest.mark.parametrize(
    "text",
    ["what colour is the bowl", "how heavy is the bottle", "stack the bowls", "rename my block",
     "tell me a story about the table"],
)  # fmt: skip
def test_what_it_does_not_understand_gets_what_it_can_do(dialog: Callable, text: str) -> None:
    s = dialog(1)
    turn = s.say(text)
    assert CAN_DO in turn.say and turn.action is None and turn.state is State.AWAIT_COMMAND


# Spent seeds, through the bench's dialogue: 2797 of 8, the purple cup (6, 8.8 cm wide, 60 g)
# put on the blue box (5) and taken off it again from above swings in the fingers on the way
# down: no put down left it on its spot, and the retake's set down knocked it over ("it slid
# 7 cm"); set down as the rehearsal that left it standing nearest the spot ended, it is taken
# again from there. 2694 of 8: the orange bowl (3, 11.4 cm) put into the green bowl (5, 13.7 cm)
# leans 25 degrees in it; the pinches of its rim whose closed fingers touch the green bowl,
# rehearsed first, closed on both walls and lifted neither; rehearsed after the others, one that
# clears it holds. 2642 of 8: the blue bottle (7) taken off the purple plate (8) hung 30 degrees
# askew and fell over in every put down; a tall object askew beyond 20 degrees has another grasp
# rehearsed first, and it hangs straighter and stands.
@pytest.mark.parametrize(
    ("seed", "command", "thing", "where"),
    [
        (2797, "pick up the purple cup and put it on the blue box", 6, 5),
        (2694, "pick up the orange bowl and put it into the green bowl", 3, 5),
        (2642, "pick up the blue bottle and put it onto the purple plate", 7, 8),
    ],
)
def test_put_back_of_what_hangs_loose_or_leans_in_a_bowl_is_where_it_was(
    dialog: Callable, seed: int, command: str, thing: int, where: int
) -> None:
    s = dialog(seed, 8)
    start = np.array(s.obj(thing)["position"])
    turn = s.answer_until(s.say(command), thing)
    if turn.state.confirming:  # and the target
        turn = s.answer_until(turn, where)
    assert turn.action is not None and turn.action.ok, turn.say
    turn = s.say("put it back")
    assert "is back where it was" in turn.say and turn.holding is None, turn.say
    assert np.linalg.norm(np.subtract(s.obj(thing)["position"][:2], start[:2])) < 0.02


# Spent seed 241 of 8: the blue cup (5) put into the pink bowl (7) and put back. Let go of from
# above, the open fingers still touch the wide cup's rim, and every way up would drag it: opened
# all the way first, the hand goes home. Before, the put back was done with the arm left round
# the cup, where the next command would start.
def test_after_put_back_the_arm_is_home_not_round_the_cup(dialog: Callable) -> None:
    s = dialog(241, 8)
    start = np.array(s.obj(5)["position"])
    turn = s.answer_until(s.say("pick up the blue cup and put it into the pink bowl"), 5)
    if turn.state.confirming:  # and the target
        turn = s.answer_until(turn, 7)
    assert turn.action is not None and turn.action.ok, turn.say
    turn = s.say("put it back")
    assert "is back where it was" in turn.say and turn.holding is None, turn.say
    assert np.linalg.norm(np.subtract(s.obj(5)["position"][:2], start[:2])) < 0.02
    assert float(np.abs(s.robot.robot.arm.q() - HOME).max()) < 0.1, "the arm was left there"
