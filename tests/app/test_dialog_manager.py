"""The dialogue manager on real rendered scenes with the real networks and the simulated arm; a
scripted user. Scene 1 of 6 objects: 1 purple bowl, 2 yellow block, 3 white bowl, 4 red bottle,
5 purple bottle, 6 blue bottle. Scene 0 of 6: 1 pink plate (too flat to grasp) among bowls."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from dialog import State
from dialog.wording import in_their_words
from grounding.boxes import box_iou

BLOCK, WHITE_BOWL, RED_BOTTLE, BOTTLES = 2, 3, 4, (4, 5, 6)


def _centre_x(obj: dict) -> float:
    return 0.5 * (obj["box"][0] + obj["box"][2])


def test_opening_line_asks_for_a_command(dialog) -> None:
    s = dialog(1)
    assert s.opening.state is State.AWAIT_COMMAND
    assert "pick up" in s.opening.say and s.opening.holding is None


def test_happy_path_picks_then_puts_it_in_the_bowl(dialog) -> None:
    s = dialog(1)
    block_box = s.obj(BLOCK)["box"]
    asked = s.say("can you pick up the yellow block please")
    assert asked.state is State.CONFIRM_PICK and s.shows(asked, BLOCK)
    assert asked.say.startswith("Do you mean the ") and "block" in asked.say
    picked = s.say("yes")
    assert picked.action is not None and picked.action.type == "pick" and picked.action.ok
    assert picked.say.startswith("I picked up the ") and "block" in picked.say
    assert picked.action.object_id == BLOCK and picked.holding == BLOCK
    # The scene was captured again: no proposal is left where the block stood.
    boxes = np.asarray(s.manager.grounder.scene.boxes, dtype=float)
    assert (box_iou(boxes, np.array([block_box], dtype=float)) < 0.5).all()
    asked = s.say("put it in the white bowl")
    assert asked.state is State.CONFIRM_PLACE and s.shows(asked, WHITE_BOWL)
    placed = s.say("yep")
    assert placed.action is not None and placed.action.type == "place" and placed.action.ok
    assert placed.action.object_id == BLOCK and placed.holding is None
    block, bowl = s.obj(BLOCK), s.obj(WHITE_BOWL)
    assert math.dist(block["position"][:2], bowl["position"][:2]) < 0.5 * bowl["dims"][0]
    assert placed.state is State.AWAIT_COMMAND


def test_combined_command_picks_then_asks_where(dialog) -> None:
    s = dialog(1)
    asked = s.say("grab the yellow block and put it in the white bowl")
    assert s.shows(asked, BLOCK)
    picked = s.say("yes")
    assert picked.action is not None and picked.action.ok and picked.holding == BLOCK
    assert picked.state is State.CONFIRM_PLACE and s.shows(picked, WHITE_BOWL)
    placed = s.answer_until(picked, WHITE_BOWL)
    assert placed.action is not None and placed.action.ok and placed.holding is None


def test_no_moves_to_the_next_candidate_by_likelihood(dialog) -> None:
    s = dialog(1)
    first = s.say("pick up the bottle")
    assert first.state is State.CONFIRM_PICK
    assert any(s.shows(first, i) for i in BOTTLES)
    assert len(first.others) >= 1
    assert first.highlight is not None
    rejected = first.highlight.box
    second = s.say("no")
    assert second.state is State.CONFIRM_PICK and second.highlight is not None
    assert second.highlight.box != rejected and any(s.shows(second, i) for i in BOTTLES)
    # The next is the grounder's best once the rejected one is excluded.
    again = s.manager.grounder.query("the bottle", exclude=[rejected])
    assert again.target is not None and second.highlight.box == again.target.box


def test_running_out_of_candidates_asks_to_say_it_another_way(dialog) -> None:
    s = dialog(1)
    turn = s.say("pick up the bottle")
    shown = []
    while turn.state.confirming:
        assert turn.highlight is not None and turn.highlight.box not in shown
        shown.append(turn.highlight.box)
        assert len(shown) <= 6
        turn = s.say("nope")
    assert len(shown) >= 3  # each of the three bottles was offered
    assert "another way" in turn.say and turn.highlight is None and turn.action is None
    assert turn.state is State.AWAIT_COMMAND and not s.manager.pending


def test_correction_regrounds_among_the_remaining_candidates(dialog) -> None:
    s = dialog(1)
    first = s.say("pick up the bottle")
    rejected = next(i for i in BOTTLES if s.shows(first, i))
    rest = [s.obj(i) for i in BOTTLES if i != rejected]
    leftmost = min(rest, key=_centre_x)["id"]
    corrected = s.say("no, the one on the left")
    assert corrected.state is State.CONFIRM_PICK
    assert s.shows(corrected, leftmost), corrected.say


def test_put_it_while_holding_nothing_says_so(dialog) -> None:
    s = dialog(1)
    turn = s.say("put it in the white bowl")
    assert "not holding anything" in turn.say
    assert turn.action is None and turn.state is State.AWAIT_COMMAND and turn.holding is None


def test_a_target_nothing_can_rest_on_is_refused_without_moving(dialog) -> None:
    s = dialog(1)
    s.answer_until(s.say("pick up the yellow block"), BLOCK)
    assert s.robot.robot.holding == BLOCK
    held_at = s.obj(BLOCK)["position"]
    refused = s.answer_until(s.say("put it on the red bottle"), RED_BOTTLE)
    assert refused.action is None and "cannot" in refused.say and "bottle" in refused.say
    assert refused.holding == BLOCK and refused.state is State.AWAIT_COMMAND
    assert math.dist(s.obj(BLOCK)["position"], held_at) < 0.01
    again = s.say("pick up the purple bottle")
    assert "already holding" in again.say and again.holding == BLOCK


def test_an_absent_object_is_named_as_missing(dialog) -> None:
    s = dialog(1)
    turn = s.say("pick up the purple elephant")
    assert turn.say.startswith("I don't see") and "elephant" in turn.say
    assert turn.state is State.AWAIT_COMMAND and turn.highlight is None
    turn = s.say("grab the green cup")
    assert turn.say.startswith("I don't see") and "cup" in turn.say


def test_nonsense_gets_an_answer_in_either_state(dialog) -> None:
    s = dialog(1)
    turn = s.say("asdf qwerty")
    assert "did not understand" in turn.say and turn.state is State.AWAIT_COMMAND
    for text in ("yes", "no", "cancel", "你好", "?!", "x" * 5000, "pick up " + "the " * 300):
        assert s.say(text).state is State.AWAIT_COMMAND
    asked = s.say("pick up the yellow block")
    turn = s.say("sing me a song")
    assert turn.state is State.CONFIRM_PICK and "yes or no" in turn.say
    assert turn.highlight == asked.highlight
    assert s.say("cancel").state is State.AWAIT_COMMAND


def test_an_empty_line_gets_an_answer_in_either_state(dialog) -> None:
    s = dialog(1)
    turn = s.say("")
    assert "did not hear" in turn.say and turn.state is State.AWAIT_COMMAND
    s.say("pick up the yellow block")
    turn = s.say("   ")
    assert turn.state is State.CONFIRM_PICK and "yes or no" in turn.say


def test_a_failed_grasp_is_reported_with_its_reason(dialog) -> None:
    s = dialog(0)
    plate = next(o for o in s.objects() if o["category"] == "plate")
    turn = s.answer_until(s.say("pick up the pink plate"), plate["id"])
    assert turn.action is not None and turn.action.type == "pick" and not turn.action.ok
    assert turn.say.startswith("I could not grasp it: it is too flat")
    assert turn.holding is None and turn.state is State.AWAIT_COMMAND


def test_cli_writes_the_contract_jsonl(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    script = tmp_path / "turns.txt"
    turns = ["pick up the yellow block", "yes", "", "asdf", "put it in the white bowl", "yes"]
    script.write_text("\n".join(turns) + "\n")
    code = main(["dialog", "--seed", "1", "--objects", "6", "--script", str(script), "--jsonl"])
    assert code == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert len(lines) == 1 + len(turns) + 1
    for line in lines[:-1]:
        assert set(line) == {"say", "state", "highlight", "action", "holding"}
        assert isinstance(line["say"], str) and line["say"]
        assert line["state"] in ("await_command", "await_confirm", "done")
        if line["highlight"] is not None:
            assert set(line["highlight"]) == {"box", "centroid", "caption"}
            x1, y1, x2, y2 = line["highlight"]["box"]
            assert x2 > x1 and y2 > y1 and len(line["highlight"]["centroid"]) == 3
        if line["action"] is not None:
            assert set(line["action"]) == {"type", "ok", "object_id"}
            assert line["action"]["type"] in ("pick", "place")
    assert lines[0]["state"] == "await_command" and lines[0]["action"] is None
    assert lines[2]["action"] == {"type": "pick", "ok": True, "object_id": BLOCK}
    assert lines[2]["holding"] == BLOCK
    assert lines[6]["action"] == {"type": "place", "ok": True, "object_id": BLOCK}
    assert lines[6]["holding"] is None
    final = lines[-1]["final"]
    assert [o["id"] for o in final] == [1, 2, 3, 4, 5, 6]
    assert all(len(o["position"]) == 3 for o in final)


def test_cli_bad_script_is_one_line_and_exit_2(tmp_path: Path, capsys) -> None:
    code = main(["dialog", "--seed", "1", "--script", str(tmp_path / "missing.txt"), "--jsonl"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "missing.txt" in err


def test_questions_name_things_in_the_persons_words_else_the_plain_name() -> None:
    assert in_their_words("Do you mean the yellow cube?", "pick up the yellow blocks") == (
        "Do you mean the yellow block?"
    )
    assert in_their_words("Do you mean the red tumbler left of the dish?", "the red glass") == (
        "Do you mean the red glass left of the plate?"
    )
    said = in_their_words("Do you mean the red coffee mug?", "the mug")
    assert said == "Do you mean the red mug?"
    # "can you" is a request, not a can: the plain name stays.
    assert in_their_words("Do you mean the tin?", "can you get the blue one") == (
        "Do you mean the can?"
    )
