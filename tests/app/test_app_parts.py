"""The app's parts without a browser: its command line, the arm's pace, the highlight's boxes,
the transcript's markdown, the log's lines and the speech grammar's scene; a set's boxes and the
taught names' labels (issue 31)."""

from __future__ import annotations

import json
import socket
import time
from pathlib import Path

import numpy as np
import pytest

from app.bridge.frames import render_seed
from app.cli import build_parser, main
from app.ui.highlight import TARGET_COLOR, Box3D, Highlighter, NameLabels, candidate_box, draw_boxes
from app.ui.panel import Line, escape
from app.ui.speech import seen_objects
from app.web.pace import pace
from dialog.manager import Action, Highlight, State, Turn
from grounding.boxes import box_iou
from grounding.perception import propose
from sim import SceneConfig, World
from sim.skills import Robot


def test_app_binds_loopback_port_8080_by_default() -> None:
    args = build_parser().parse_args(["app"])
    assert (args.host, args.port, args.seed, args.objects) == ("127.0.0.1", 8080, 0, 8)
    assert (args.asr, args.log, args.quiet) == ("auto", None, False)


@pytest.mark.parametrize(
    "argv",
    [
        ["--seed", "-1"],
        ["--objects", "31"],
        ["--port", "70000"],
        ["--asr", "whisper"],
        ["--log", "/no/such/folder/dialog.jsonl"],
        ["--host", ""],
    ],
)
def test_bad_app_input_is_one_line_and_exit_2(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["app", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("refground: error: ") and err.count("\n") == 1, err


def test_app_on_a_port_in_use_is_one_line_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert main(["app", "--port", str(port)]) == 2
    err = capsys.readouterr().err
    assert "--port" in err and err.count("\n") == 1


@pytest.mark.slow
def test_paced_arm_never_runs_ahead_of_the_wall_clock() -> None:
    ticks: list[float] = []
    with World(SceneConfig(seed=0, objects=6)) as world:
        robot = Robot(world)
        pacer = pace(robot, ticks.append, tick_hz=20.0)
        target = next(s.id for s in world.specs if s.category in ("cup", "bottle", "ball"))
        start = time.monotonic()
        assert robot.point_at(target).ok
        wall = time.monotonic() - start
        robot.close()
    assert pacer.sim_s > 0.5
    assert wall >= pacer.sim_s - 0.01, (wall, pacer.sim_s)
    assert abs(len(ticks) - pacer.sim_s * 20.0) <= 2
    assert all(b > a for a, b in zip(ticks, ticks[1:], strict=False))


def test_box_edges_are_its_twelve_edges() -> None:
    box = Box3D(center=(0.5, 0.1, 0.05), dims=(0.2, 0.1, 0.1), yaw=0.3)
    edges = box.edges()
    assert edges.shape == (12, 2, 3)
    lengths = sorted(np.round(np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1), 6))
    assert lengths == [0.1] * 8 + [0.2] * 4
    assert np.allclose(edges.reshape(-1, 3).mean(axis=0), box.center)
    assert np.isclose(box.top[2], 0.1)


def test_draw_boxes_outlines_the_target_in_the_highlight_colour() -> None:
    rgb = np.zeros((40, 60, 3), np.uint8)
    out = draw_boxes(rgb, (10, 5, 30, 25), [(40, 10, 55, 30)])
    assert tuple(out[5, 20]) == TARGET_COLOR and tuple(out[15, 10]) == TARGET_COLOR
    assert tuple(out[15, 20]) == (0, 0, 0)  # inside stays as it was
    assert out[10, 47].any() and tuple(out[10, 47]) != TARGET_COLOR
    assert not rgb.any()  # the input is not drawn on


def test_draw_boxes_outlines_every_member_of_a_set_in_the_highlight_colour() -> None:
    rgb = np.zeros((40, 60, 3), np.uint8)
    out = draw_boxes(rgb, None, more=[(2, 2, 12, 12), (30, 20, 50, 35)])
    assert tuple(out[2, 6]) == TARGET_COLOR and tuple(out[20, 40]) == TARGET_COLOR
    assert tuple(out[7, 7]) == (0, 0, 0) and tuple(out[27, 40]) == (0, 0, 0)


def test_a_set_and_the_taught_names_are_drawn_in_the_3d_view() -> None:
    import viser

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        boxes = [Box3D((0.4, y, 0.05), (0.1, 0.1, 0.1)) for y in (-0.2, 0.0, 0.2)]
        highlighter = Highlighter(server)
        highlighter.show_set(boxes, "Do you mean these three red blocks?")
        assert highlighter.target == boxes[0]
        assert highlighter.caption == "Do you mean these three red blocks?"
        names = NameLabels(server)
        names.show({"my mug": (0.5, 0.1, 0.05), "anna's cup": (0.3, -0.1, 0.04)})
        assert set(names.labels) == {"my mug", "anna's cup"}
        assert names.labels["my mug"].text == "my mug"
        assert np.allclose(names.labels["my mug"].position, (0.5, 0.1, 0.07))
        names.show({"my mug": (0.6, 0.2, 0.05)})  # moved; anna's cup taken back
        assert set(names.labels) == {"my mug"}
        assert np.allclose(names.labels["my mug"].position, (0.6, 0.2, 0.07))
        names.clear()
        assert names.labels == {}
        highlighter.show_set([], "")
        assert highlighter.target is None
    finally:
        server.stop()


@pytest.mark.slow
def test_candidate_box_surrounds_the_object_it_names() -> None:
    frame, record = render_seed(0, objects=8)
    proposals = propose(frame)
    boxes = np.array([p.box for p in proposals])
    checked = 0
    for obj in record["objects"]:
        if obj["visible_fraction"] < 0.8 or obj["category"] == "plate":
            continue
        iou = box_iou(boxes, np.array([obj["box"]]))[:, 0]
        if iou.max() < 0.7:
            continue
        found = proposals[int(np.argmax(iou))]
        box = candidate_box(frame, proposals, found.box, found.centroid)
        assert box is not None
        c, s = np.cos(-box.yaw), np.sin(-box.yaw)
        offset = np.asarray(obj["position"][:2]) - np.asarray(box.center[:2])
        local = np.array([[c, -s], [s, c]]) @ offset
        assert np.all(np.abs(local) <= np.asarray(box.dims[:2]) / 2 + 0.01), obj
        assert 0.6 * obj["dims"][2] <= box.dims[2] <= obj["dims"][2] + 0.04, obj
        checked += 1
    assert checked >= 3


def test_transcript_lines_escape_markdown_and_mark_speech() -> None:
    assert escape("*bold* <b>x</b> [a](b)") == r"\*bold\* &lt;b&gt;x&lt;/b&gt; \[a\]\(b\)"
    assert Line("You", "pick up the red cup", "speech").markdown() == (
        "**You** *(spoken)*: pick up the red cup"
    )
    assert Line("Robot", "Do you mean the cup?").markdown() == "**Robot**: Do you mean the cup?"


def test_log_lines_follow_the_dialog_jsonl_schema(tmp_path: Path) -> None:
    from app.ui.app import DialogLog

    path = tmp_path / "log.jsonl"
    log = DialogLog(path)
    log.user("pick up the red cup", "text")
    turn = Turn(
        "Do you mean the red cup?",
        State.CONFIRM_PICK,
        Highlight((1.0, 2.0, 30.0, 40.0), (0.5, 0.1, 0.04), "red cup"),
        None,
        None,
    )
    log.turn(turn)
    picked = Action("pick", True, 9)
    log.turn(Turn("I picked up the red cup.", State.AWAIT_COMMAND, None, picked, 9))
    log.close()
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    assert lines[0] == {"user": "pick up the red cup", "via": "text"}
    assert set(lines[1]) == {"say", "state", "highlight", "action", "holding"}
    assert lines[1]["state"] == "await_confirm" and lines[1]["highlight"]["caption"] == "red cup"
    assert lines[2]["action"] == {"type": "pick", "ok": True, "object_id": 9}


def test_log_lines_keep_a_set_its_actions_and_the_taught_names(tmp_path: Path) -> None:
    from app.ui.app import DialogLog

    path = tmp_path / "log.jsonl"
    log = DialogLog(path)
    blocks = tuple(
        Highlight((10.0 * i, 2.0, 10.0 * i + 8, 40.0), (0.4, 0.1 * i, 0.02), "red block")
        for i in range(3)
    )
    log.turn(Turn("Do you mean these three red blocks?", State.AWAIT_COMMAND, None, None, None,
                  highlights=blocks, names={"my mug": 4}))  # fmt: skip
    moves = (Action("pick", True, 1), Action("place", True, 1), Action("pick", True, 2))
    log.turn(Turn("2 of 3 are in the blue bowl.", State.AWAIT_COMMAND, None, moves[-1], 2,
                  actions=moves, names={"my mug": 4}))  # fmt: skip
    log.turn(Turn("What should I pick up?", State.AWAIT_COMMAND, None, None, None))
    log.close()
    shown, placed, plain = (json.loads(line) for line in path.read_text().splitlines())
    assert [h["caption"] for h in shown["highlights"]] == ["red block"] * 3
    assert shown["highlights"][1]["box"] == [10.0, 2.0, 18.0, 40.0]
    assert shown["names"] == placed["names"] == {"my mug": 4} and "actions" not in shown
    assert [a["type"] for a in placed["actions"]] == ["pick", "place", "pick"]
    assert placed["action"] == placed["actions"][-1] and "highlights" not in placed
    assert set(plain) == {"say", "state", "highlight", "action", "holding"}


def test_speech_grammar_is_weighted_towards_what_the_captions_name() -> None:
    captions = ["small red cup", "blue bowl", "large red cup", "thing", "gray bottle"]
    assert seen_objects(captions) == (("cup", "red"), ("bowl", "blue"), ("bottle", "gray"))
