"""The bad-input suite, continued: what a user meets first (issue 33).

Errors answered at once (checked before torch is imported or a model is built, in
subprocesses, timed); a frame with no proposals, which names what the query asked for; control
characters and escape sequences removed from every text input (query, batch line, dialogue
turn) and never echoed raw; a dialogue turn capped as a query is, in one sentence.
"""

from __future__ import annotations

import datetime
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from PIL import Image

from app.cli import main, one_line
from dialog.manager import DialogManager, State
from dialog.protocols import ActionResult
from grounding.errors import GroundingError
from grounding.frame import load_frame
from grounding.grounder import Grounder
from grounding.text import clean_text
from sim.io import save_scene
from sim.scene import SceneConfig

SEED, OBJECTS = 1, 2  # a yellow block and a large bowl
SEEDED = ["ground", "--seed", str(SEED), "--objects", str(OBJECTS)]
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def scene_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("first") / "scene"
    save_scene(folder, SceneConfig(seed=SEED, objects=OBJECTS))
    return folder


@pytest.fixture(scope="module")
def empty_dirs(scene_dir: Path) -> dict[str, Path]:
    """Scene 1's folder spoilt two ways that leave no proposal: a constant depth image (a wall
    1 m away), and a scene.json without objects (for --proposals gt)."""
    flat = scene_dir.parent / "flat"
    shutil.copytree(scene_dir, flat)
    Image.fromarray(np.full((480, 640), 1000, np.uint16)).save(flat / "depth.png")
    bare = scene_dir.parent / "bare"
    shutil.copytree(scene_dir, bare)
    (bare / "scene.json").write_text(json.dumps({"seed": SEED, "objects": []}))
    return {"constant-depth": flat, "gt-no-objects": bare}


def _strict(text: str) -> dict:
    def no_nan(token: str) -> float:
        raise AssertionError(f"{token} is not JSON")

    return json.loads(text, parse_constant=no_nan)


# --- answered at once: checked before torch loads or a model is built -------------------------

# (arguments, with {names} for the files of _files and {scene}; the line that must come back)
# of error paths that once took 3-12 s because the networks were built (or torch imported)
# before the input was looked at.
FAST_CASES = [
    (["ground", "--scene", "/no/such/folder", "--query", "the cup"], "does not exist"),
    (["ground", "--batch", "/no/such/file.jsonl"], "does not exist"),
    (["ground", "--seed", "1", "--query", ""], "the query is empty"),
    (["ground", "--seed", "1", "--query", "\x1b[31m\x07"], "the query is empty"),
    (["ground", "--scene", "{scene}", "--query", "x", "--proposals", "foo"], "invalid choice"),
    ([*SEEDED, "--query", "the cup", "--weights", "{code.pt}"], "Python objects besides tensors"),
    ([*SEEDED, "--query", "the cup", "--weights", "{text.pt}"], "is not a torch file"),
    (["ground", "--seed", "-1", "--query", "the cup"], "seed must be a non-negative integer"),
    (["dialog", "--seed", "1", "--script", "/missing"], "is not a readable file"),
    (["eval", "--data", "/missing"], "does not exist"),
    (["app", "--port", "70000"], "port must be an integer from 0 to 65535"),
    (["view", "--host", "8.8.8.8"], "is not an address of this machine"),
    (["train", "--data", "{folder}", "--out", "{ckpt}", "--resume"], "is not a torch file"),
    (["train", "--data", "/missing"], "does not exist; make one with"),
]
# The floor is 1 s on two cores (measured 0.06-0.7 s under load 3, 3-7 s before); the margin
# is for a machine that others load.
FAST_S = 2.5
HEAVY = ("torch", "open3d", "viser")


def _files(tmp: Path) -> dict[str, Path]:
    paths = {
        "code.pt": tmp / "code.pt",
        "text.pt": tmp / "text.pt",
        "folder": tmp / "a-folder",
        "ckpt": tmp / "ckpt",
    }
    torch.save({"made": datetime.date(2026, 1, 1)}, paths["code.pt"])  # a class of a module
    paths["text.pt"].write_text("not torch\n")
    paths["folder"].mkdir(exist_ok=True)
    paths["ckpt"].mkdir(exist_ok=True)
    (paths["ckpt"] / "checkpoint.pt").write_text("not torch\n")
    return paths


def _argv(template: list[str], paths: dict[str, Path], scene: Path) -> list[str]:
    table = {f"{{{k}}}": str(v) for k, v in paths.items()} | {"{scene}": str(scene)}
    out = []
    for arg in template:
        for key, value in table.items():
            arg = arg.replace(key, value)
        out.append(arg)
    return out


@pytest.mark.parametrize(("template", "line"), FAST_CASES, ids=lambda v: ascii(v)[:40])
def test_bad_input_is_answered_at_once_before_torch_loads(
    template: list[str], line: str, scene_dir: Path, tmp_path: Path
) -> None:
    argv = _argv(template, _files(tmp_path), scene_dir)
    script = (
        "import sys\nfrom app.cli import main\ncode = main(sys.argv[1:])\n"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))\nsys.exit(code)\n"
    )
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", script, *argv],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        timeout=60,
    )
    wall = time.perf_counter() - start
    err = proc.stderr.decode()
    assert proc.returncode == 2 and err.count("\n") == 1 and line in err, err
    assert "\x1b" not in err and "\x07" not in err
    assert proc.stdout == b"[]\n"  # none of HEAVY was imported
    assert wall < FAST_S, f"{wall:.2f} s"


# --- a frame with no proposals ------------------------------------------------------------------


@pytest.mark.parametrize("spoilt", ["constant-depth", "gt-no-objects"])
def test_a_frame_with_no_proposals_names_what_the_query_asked_for(
    spoilt: str, empty_dirs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    extra = ["--proposals", "gt"] if spoilt == "gt-no-objects" else []
    plain = ["ground", "--scene", str(empty_dirs[spoilt]), *extra, "--query"]
    argv = [*plain[:-1], "--json", "--query"]
    for query, named in (
        ("the red cup", ["red", "cup"]),
        ("the small cup left of the blue bowl", ["small", "cup", "blue", "bowl"]),
        ("the toaster", ["toaster"]),
    ):
        assert main([*argv, query]) == 0
        result = _strict(capsys.readouterr().out)
        assert result["target"] is None and result["candidates"] == []
        assert result["fit"] == {"ok": False, "score": 0.0, "unsupported": named}
    assert main([*plain, "the red cup"]) == 0  # the plain answer says it too
    assert "nothing bears: red, cup" in capsys.readouterr().out


@pytest.fixture(scope="module")
def grounder() -> Grounder:
    return Grounder()


def test_proposals_the_person_rejected_still_bear_their_words(
    scene_dir: Path, grounder: Grounder
) -> None:
    """Every proposal excluded is not an empty frame: nothing is named as missing for it."""
    grounder.load(load_frame(scene_dir))
    boxes = [c.box for c in grounder.query("the yellow block").candidates]
    result = grounder.query("the yellow block", exclude=boxes)
    assert result.target is None and result.fit.unsupported == []


class _StillRobot:
    """A DialogRobot that only looks: it sees `frame` and holds nothing."""

    holding = None

    def __init__(self, frame: object) -> None:
        self.frame = frame

    def capture(self) -> object:
        return self.frame

    def home(self) -> ActionResult:
        return ActionResult(True)

    def point_at(self, position: object, extent: float = 0.0) -> ActionResult:
        return ActionResult(True)

    def pick_at(self, position: object, extent: float = 0.0) -> ActionResult:
        return ActionResult(False, "it only looks")

    place_at = pick_at

    def relation_at(self, position: object, extent: float = 0.0) -> str | None:
        return None


def test_the_dialogue_says_what_it_does_not_see(
    scene_dir: Path, empty_dirs: dict[str, Path], grounder: Grounder
) -> None:
    empty = load_frame(empty_dirs["constant-depth"])
    manager = DialogManager(grounder, _StillRobot(empty))  # type: ignore[arg-type]
    manager.start()
    turn = manager.handle("pick up the red cup")
    assert turn.say == "I don't see anything on the table. What should I pick up?"
    manager = DialogManager(grounder, _StillRobot(load_frame(scene_dir)))  # type: ignore[arg-type]
    manager.start()
    assert manager.handle("pick up the red cup").say.startswith("I don't see a red cup.")


# --- a dialogue turn capped as a query is -------------------------------------------------------


def test_the_dialogue_refuses_an_endless_turn_in_one_sentence_and_changes_nothing(
    scene_dir: Path, grounder: Grounder
) -> None:
    manager = DialogManager(grounder, _StillRobot(load_frame(scene_dir)))  # type: ignore[arg-type]
    manager.start()
    for endless, why in (
        ("x" * 10_000, "10000 characters; at most 2000"),
        ("pick up " + "the " * 300, "302 words; at most 200"),
    ):
        turn = manager.handle(endless)
        assert turn.say == f"Sorry, that has {why} are accepted."  # one sentence, no echo
        assert turn.state is State.AWAIT_COMMAND and turn.highlight is None
    asked = manager.handle("pick up the yellow block")
    assert asked.state is State.CONFIRM_PICK and asked.highlight is not None
    turn = manager.handle("the " * 201)
    assert turn.say == "Sorry, that has 201 words; at most 200 are accepted."
    assert turn.state is State.CONFIRM_PICK
    assert (turn.highlight, turn.others) == (asked.highlight, asked.others)  # still shown
    assert not manager.handle("yes").state.confirming  # the question stood


def test_the_dialog_command_answers_an_endless_line_without_echoing_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    script = tmp_path / "turns.txt"
    script.write_text("x" * 10_000 + "\n")
    assert main(["dialog", *SEEDED[1:], "--script", str(script), "--jsonl"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert lines[1]["say"] == "Sorry, that has 10000 characters; at most 2000 are accepted."
    assert lines[1]["state"] == "await_command" and "final" in lines[2]


# --- control characters and escape sequences ----------------------------------------------------


@pytest.mark.parametrize(
    ("raw", "clean"),
    [("the red cup \x1b[31mX", "the red cup X"),
     ("\x1b[1;32mthe\x1b[0m green\tbowl\r\n", "the green bowl  "),
     ("a\x1b]0;title\x07b\x9b2Jc", "abc"),
     ("no\x00 nul\x07 bell\x7f del\u200b zwsp\u202e bidi", "no nul bell del zwsp bidi")],
)  # fmt: skip
def test_clean_text_removes_control_characters_and_escape_sequences(raw: str, clean: str) -> None:
    assert clean_text(raw) == clean


def test_an_error_shows_a_control_character_as_its_code() -> None:
    exc = GroundingError("scene folder /tmp/\x1b[31mx does not exist.")
    assert one_line(exc) == "scene folder /tmp/\\x1b[31mx does not exist."


def test_control_characters_never_reach_the_answer_or_the_terminal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Scene 34 of 3 objects: a red cup, a green plate, an orange mug."""
    argv = ["ground", "--seed", "34", "--objects", "3", "--query"]
    assert main([*argv, "the red cup", "--json"]) == 0
    plain = _strict(capsys.readouterr().out)
    assert plain["fit"]["ok"] and plain["target"]["caption"].startswith("red")
    dirty = "the red cup \x1b[31mX\x1b[0m\x07"
    assert main([*argv, dirty, "--json"]) == 0
    answer = _strict(capsys.readouterr().out)
    assert answer["query"] == "the red cup X" and answer["fit"]["unsupported"] == []
    assert answer["target"]["box"] == plain["target"]["box"]
    assert main([*argv, dirty]) == 0
    out = capsys.readouterr().out
    assert '"the red cup X": the' in out and "\x1b" not in out and "\x07" not in out
    batch = tmp_path / "batch.jsonl"
    escaped = json.dumps({"seed": 34, "objects": 3, "query": dirty})  # "\u001b" in the JSON
    raw = escaped.replace("\\u001b", "\x1b").replace("\\u0007", "\x07")  # raw bytes: not JSON
    batch.write_text(f"{escaped}\n{raw}\n")
    assert main(["ground", "--batch", str(batch)]) == 0
    lines = [_strict(line) for line in capsys.readouterr().out.splitlines()]
    for line in lines:
        assert line["query"] == "the red cup X" and line["target"]["box"] == plain["target"]["box"]
    assert len(lines) == 2
    script = tmp_path / "turns.txt"
    script.write_text(f"pick up {dirty}\nno\x1b[2J\n")
    assert main(["dialog", "--seed", "34", "--objects", "3", "--script", str(script)]) == 0
    out = capsys.readouterr().out
    assert "you: pick up the red cup X\n" in out and "\x1b" not in out and "\x07" not in out
