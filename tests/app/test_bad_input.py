"""Bad input to every command: one line on stderr that says what is wrong, exit 2, no traceback.

A table of inputs and the line each must give (issue 12's sweep and the classes around it),
run in-process through `app.cli.main`; a batch whose bad lines each get their own error; the
robot's `ok: false` answers; and, in subprocesses, a closed pipe and Ctrl-C during start-up.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import shutil
import signal
import struct
import subprocess
import sys
import time
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch
from PIL import Image

from app.cli import main
from sim.io import save_scene
from sim.scene import SceneConfig

SEED, OBJECTS = 1, 2
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def scene_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("bad") / "scene"
    save_scene(folder, SceneConfig(seed=SEED, objects=OBJECTS))
    return folder


# --- ways to spoil a scene folder (each returns a spoilt copy) ------------------------------------


def _copy(scene: Path, tmp: Path, name: str) -> Path:
    out = tmp / name
    if not out.exists():
        shutil.copytree(scene, out)
    return out


def _name(value: object) -> str:
    return hashlib.sha1(repr(value).encode()).hexdigest()[:10]


def camera(**change: object) -> Callable[[Path, Path], Path]:
    def spoil(scene: Path, tmp: Path) -> Path:
        out = _copy(scene, tmp, "camera-" + _name(change))
        cam = json.loads((out / "camera.json").read_text())
        cam.update(change)
        (out / "camera.json").write_text(json.dumps(cam))  # NaN and Infinity as Python writes them
        return out

    return spoil


def drop(key: str) -> Callable[[Path, Path], Path]:
    def spoil(scene: Path, tmp: Path) -> Path:
        out = _copy(scene, tmp, f"no-{key}")
        cam = json.loads((out / "camera.json").read_text())
        del cam[key]
        (out / "camera.json").write_text(json.dumps(cam))
        return out

    return spoil


def png_header(width: int, height: int) -> bytes:
    """A PNG whose header claims width x height 8-bit RGB pixels, with almost no pixel data."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(b"\x00" * 16))
        + chunk(b"IEND", b"")
    )


def image(
    name: str, make: Callable[[], Image.Image | bytes | None]
) -> Callable[[Path, Path], Path]:
    def spoil(scene: Path, tmp: Path) -> Path:
        out = _copy(scene, tmp, f"{name}-{make.__name__}")
        content = make()
        if content is None:
            (out / name).unlink()
        elif isinstance(content, bytes):
            (out / name).write_bytes(content)
        else:
            content.save(out / name)
        return out

    return spoil


def bomb() -> bytes:
    return png_header(20000, 20000)


def big() -> bytes:  # above Pillow's warning limit, below its error limit
    return png_header(10000, 10000)


def eight_bit() -> Image.Image:
    return Image.fromarray(np.full((480, 640), 200, np.uint8))


def sixteen_bit() -> Image.Image:
    return Image.fromarray(np.full((480, 640), 40000, np.uint16))


def small() -> Image.Image:
    return Image.fromarray(np.zeros((240, 320, 3), np.uint8))


def text() -> bytes:
    return b"this is not an image\n"


def missing() -> None:
    return None


def boxes(*box: list[float]) -> Callable[[Path, Path], Path]:
    def spoil(scene: Path, tmp: Path) -> Path:
        out = _copy(scene, tmp, "boxes-" + _name(box))
        record = json.loads((out / "scene.json").read_text())
        for obj, b in zip(record["objects"], box, strict=False):
            obj["box"] = b
        (out / "scene.json").write_text(json.dumps(record))
        return out

    return spoil


def scene_json(content: str) -> Callable[[Path, Path], Path]:
    def spoil(scene: Path, tmp: Path) -> Path:
        out = _copy(scene, tmp, "scene-json-" + _name(content))
        (out / "scene.json").write_text(content)
        return out

    return spoil


def as_is(scene: Path, tmp: Path) -> Path:
    return scene


def a_file(scene: Path, tmp: Path) -> Path:
    return scene / "rgb.png"


def nowhere(scene: Path, tmp: Path) -> Path:
    return tmp / "no-such-scene"


RIGID = [[0.0, 0.75377273, -0.6571352, 0.92], [1, 0, 0, 0], [0, -0.6571352, -0.75377273, 0.78]]
NAN = float("nan")

# (how to spoil the scene, extra arguments, the line that must come back)
GROUND_CASES = [
    pytest.param(camera(fx=NAN), [], "fx must be a finite number", id="fx-nan"),
    pytest.param(camera(fx=0.0), [], "fx must be positive", id="fx-zero"),
    pytest.param(camera(fy=-525.0), [], "fy must be positive", id="fy-negative"),
    pytest.param(camera(fx=float("inf")), [], "fx must be a finite number", id="fx-inf"),
    pytest.param(camera(fx="525"), [], "fx must be a number", id="fx-string"),
    pytest.param(
        camera(cx=9000.0), [], "principal point (9000.0, 240.0) lies outside", id="cx-out"
    ),
    pytest.param(camera(cy=-1.0), [], "lies outside the 640x480 image", id="cy-negative"),
    pytest.param(camera(width=0), [], "width must be a positive whole number", id="width-0"),
    pytest.param(camera(depth_scale=0), [], "depth_scale must be positive", id="scale-0"),
    pytest.param(drop("fx"), [], "it lacks fx", id="fx-missing"),
    pytest.param(
        camera(T_world_from_camera=[[NAN] * 4] * 4),
        [],
        "holds a number that is not finite",
        id="T-nan",
    ),
    pytest.param(
        camera(T_world_from_camera=[[0.0] * 4] * 4), [], "is not a rigid transform", id="T-zero"
    ),
    pytest.param(
        camera(T_world_from_camera=[[2.0 * v for v in r] for r in RIGID] + [[0, 0, 0, 1]]),
        [],
        "is not a rigid transform",
        id="T-scaled",
    ),
    pytest.param(camera(T_world_from_camera=[r[:3] for r in RIGID]), [], "must be 4x4", id="T-3x3"),
    pytest.param(
        camera(T_world_from_camera="eye"), [], "must be a 4x4 array of numbers", id="T-string"
    ),
    pytest.param(image("camera.json", text), [], "is not a valid camera.json", id="camera-text"),
    pytest.param(image("rgb.png", bomb), [], "claims more pixels than an image may", id="bomb"),
    pytest.param(image("rgb.png", big), [], "claims more pixels than an image may", id="big"),
    pytest.param(image("depth.png", bomb), [], "claims more pixels than", id="depth-bomb"),
    pytest.param(
        image("depth.png", eight_bit), [], "must be a 16-bit single-channel image", id="depth-8-bit"
    ),
    pytest.param(
        image("rgb.png", sixteen_bit), [], "must be an 8-bit colour image", id="rgb-16-bit"
    ),
    pytest.param(
        image("rgb.png", small), [], "is 320x240, camera.json says 640x480", id="rgb-small"
    ),
    pytest.param(
        image("depth.png", small), [], "is 320x240, camera.json says 640x480", id="depth-small"
    ),
    pytest.param(
        image("ignore.png", small), [], "is 320x240, camera.json says 640x480", id="ignore-small"
    ),
    pytest.param(image("rgb.png", text), [], "is not a readable image", id="rgb-text"),
    pytest.param(image("depth.png", missing), [], "depth.png is missing", id="depth-missing"),
    pytest.param(image("camera.json", missing), [], "camera.json is missing", id="camera-missing"),
    pytest.param(
        boxes([600.0, 400.0, 700.0, 500.0]),
        ["--proposals", "gt"],
        "box [600.0, 400.0, 700.0, 500.0] lies outside the 640x480 image",
        id="gt-out",
    ),
    pytest.param(
        boxes([-5.0, 10.0, 50.0, 60.0]),
        ["--proposals", "gt"],
        "lies outside the 640x480 image",
        id="gt-negative",
    ),
    pytest.param(
        boxes([50.0, 10.0, 40.0, 60.0]),
        ["--proposals", "gt"],
        "needs x2 > x1, y2 > y1",
        id="gt-flipped",
    ),
    pytest.param(
        boxes([1.0, 2.0, 3.0]), ["--proposals", "gt"], "is not 4 finite numbers", id="gt-three"
    ),
    pytest.param(scene_json("{"), ["--proposals", "gt"], "is not valid JSON", id="gt-json"),
    pytest.param(scene_json("[]"), ["--proposals", "gt"], "must hold a JSON object", id="gt-list"),
    pytest.param(a_file, [], "is a file; a scene is a folder with rgb.png", id="scene-is-a-file"),
    pytest.param(nowhere, [], "does not exist", id="scene-missing"),
]


@pytest.mark.parametrize(("spoil", "extra", "line"), GROUND_CASES)
def test_ground_on_a_bad_scene_folder_gives_one_line(
    spoil: Callable[[Path, Path], Path],
    extra: list[str],
    line: str,
    scene_dir: Path,
    tmp_path_factory: pytest.TempPathFactory,
    capsys: pytest.CaptureFixture[str],
) -> None:
    folder = spoil(scene_dir, tmp_path_factory.getbasetemp())
    code = main(["ground", "--scene", str(folder), "--query", "the red cup", "--json", *extra])
    _one_line(code, capsys, line)


def _one_line(code: int, capsys: pytest.CaptureFixture[str], line: str) -> None:
    out, err = capsys.readouterr()
    assert code == 2, (out, err)
    assert err.count("\n") == 1 and err.startswith("refground: error: "), err
    assert line in err, err
    assert "Traceback" not in err and "weights_only" not in err
    assert out == ""


class _Code:
    """Anything but plain data: weights_only refuses to unpickle it."""


def _pickles(tmp: Path) -> dict[str, Path]:
    paths = {
        "plain.p": tmp / "plain.p",
        "code.pt": tmp / "code.pt",
        "text.pt": tmp / "text.pt",
        "file": tmp / "a-file",
        "folder": tmp / "a-folder",
        "ckpt": tmp / "ckpt",
    }
    with paths["plain.p"].open("wb") as f:
        pickle.dump({"format": 1}, f)
    torch.save({"model": _Code()}, paths["code.pt"])
    paths["text.pt"].write_text("not torch\n")
    paths["file"].write_text("x\n")
    paths["folder"].mkdir(exist_ok=True)
    paths["ckpt"].mkdir(exist_ok=True)
    shutil.copy(paths["plain.p"], paths["ckpt"] / "checkpoint.pt")
    return paths


def _argv(template: list[str], paths: dict[str, Path], scene: Path) -> list[str]:
    table = {f"{{{k}}}": str(v) for k, v in paths.items()} | {"{scene}": str(scene)}
    out = []
    for arg in template:
        for key, value in table.items():
            arg = arg.replace(key, value)
        out.append(arg)
    return out


SEEDED = ["ground", "--seed", str(SEED), "--objects", str(OBJECTS)]
# (arguments, with {names} for files made by _pickles and {scene}; the line that must come back)
COMMAND_CASES = [
    ([*SEEDED, "--query", "   "], "the query is empty"),
    ([*SEEDED, "--query", "!!! ???"], "has no words"),
    ([*SEEDED, "--query", "the cup", "--plot", "{folder}"], "is a folder; give a file name"),
    ([*SEEDED, "--query", "the cup", "--plot", "/proc/1/plot.png"], "that place is not writable"),
    ([*SEEDED, "--query", "the cup", "--plot", "{folder}/no/plot.png"], "does not exist"),
    ([*SEEDED, "--query", "the cup", "--weights", "{plain.p}"], "not a torch file"),
    ([*SEEDED, "--query", "the cup", "--weights", "{code.pt}"], "Python objects besides tensors"),
    ([*SEEDED, "--query", "the cup", "--weights", "{text.pt}"], "is not a refground weights file"),
    ([*SEEDED, "--query", "the cup", "--weights", "{folder}/none.pt"], "is missing"),
    (["ground", "--seed", "1", "--objects", "0", "--query", "the cup"], "number of objects"),
    (["ground", "--seed", "-1", "--query", "the cup"], "seed must be a non-negative integer"),
    (["ground", "--scene", "{scene}"], "--query TEXT is required"),
    (["ground", "--scene", "{scene}", "--objects", "3", "--query", "x"], "goes with --seed"),
    (["transcribe", "{folder}"], "is a folder; give a WAV file"),
    (["transcribe", "{file}", "--objects", "3"], "--objects goes with --seed"),
    (["ground", "--batch", "{folder}/none.jsonl"], "does not exist"),
    (["ground", "--batch", "{folder}"], "is a folder; give a .jsonl file"),
    (["ground", "--batch", "{file}", "--query", "x"], "drop --query"),
    (["ground", "--scene", "{scene}", "--query", "x", "--proposals", "box"], "invalid choice"),
    (["robot", "--seed", "1", "--objects", "3", "--pick", "9"], "--pick 9 is not an object"),
    (["robot", "--seed", "1", "--objects", "3", "--pick", "1", "--place", "0"], "--place 0"),
    (["robot", "--seed", "x", "--pick", "1"], "invalid int value: 'x'"),
    (["bench", "--suite", "robot", "--scenes", "0"], "--scenes: must be at least 1, got 0"),
    (["bench", "--suite", "robot", "--scenes", "-3"], "--scenes: must be at least 1, got -3"),
    (["bench", "--suite", "proposals", "--scenes", "many"], "must be a whole number"),
    (["bench", "--suite", "robot", "--first-seed", "-1"], "--first-seed: must be at least 0"),
    (["train", "--data", "{folder}", "--out", "{file}"], "is a file; give a folder"),
    (["train", "--data", "{folder}", "--out", "{file}/run"], "is a file; give a folder"),
    (
        ["train", "--data", "{folder}", "--out", "{ckpt}", "--resume"],
        "is not a training checkpoint: it is not a torch file",
    ),
    (
        ["data", "generate", "--scenes", "1", "--out", "/proc/1/refground-set"],
        "cannot write the data set to",
    ),
    (["data", "generate", "--scenes", "1", "--out", "{file}"], "already exists"),
    (["data", "generate", "--scenes", "0", "--out", "{folder}/set"], "at least 1"),
    (["eval", "--data", "{folder}", "--quiet"], "refs"),
    (["scene", "--seed", "1", "--out", "{file}"], "exists and is not a folder"),
    (["scene", "--seed", "1", "--width", "5", "--out", "{folder}/s"], "width must be an integer"),
    (["view", "--host", "8.8.8.8"], "is not an address of this machine"),
    (["view", "--port", "70000"], "port must be an integer from 0 to 65535"),
    (["nosuchcommand"], "invalid choice"),
]


@pytest.mark.parametrize(("template", "line"), COMMAND_CASES, ids=lambda v: str(v)[:40])
def test_every_command_answers_bad_input_with_one_line(
    template: list[str],
    line: str,
    scene_dir: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = _argv(template, _pickles(tmp_path), scene_dir)
    before = sorted(tmp_path.rglob("*"))
    code = main(argv)
    _one_line(code, capsys, line)
    assert sorted(tmp_path.rglob("*")) == before  # nothing written where it fails


def _strict(text: str) -> dict:
    def no_nan(token: str) -> float:
        raise AssertionError(f"{token} is not JSON")

    return json.loads(text, parse_constant=no_nan)


def test_a_batch_answers_every_line_whatever_goes_wrong_in_it(
    scene_dir: Path, tmp_path_factory: pytest.TempPathFactory, capsys: pytest.CaptureFixture[str]
) -> None:
    tmp = tmp_path_factory.getbasetemp()
    bad = {
        "fx-nan": camera(fx=NAN)(scene_dir, tmp),
        "fx-zero": camera(fx=0.0)(scene_dir, tmp),
        "T-nan": camera(T_world_from_camera=[[NAN] * 4] * 4)(scene_dir, tmp),
        "bomb": image("rgb.png", bomb)(scene_dir, tmp),
    }
    lines = [json.dumps({"scene": str(bad[k]), "query": "the red cup"}).encode() for k in bad]
    lines += [
        b'{"query": "the cup", "scene": "\xff\xfe"}',  # not UTF-8
        b"not json",
        json.dumps({"seed": SEED, "objects": OBJECTS, "query": "the cup", "fx": 1}).encode(),
        json.dumps({"scene": str(scene_dir), "objects": OBJECTS, "query": "the cup"}).encode(),
        json.dumps({"seed": SEED, "objects": OBJECTS, "query": "the cup"}).encode(),
    ]
    batch = tmp / "bad.jsonl"
    batch.write_bytes(b"\n".join(lines) + b"\n")
    assert main(["ground", "--batch", str(batch)]) == 0
    out, err = capsys.readouterr()
    answers = [_strict(line) for line in out.splitlines()]
    assert err == ""
    expected = [
        "fx must be a finite number",
        "fx must be positive",
        "holds a number that is not finite",
        "claims more pixels",
        "the line is not UTF-8 text",
        "the line is not valid JSON",
        "unknown request field(s) fx",
        '"objects" goes with "seed"',
    ]
    assert len(answers) == len(expected) + 1
    for number, (answer, what) in enumerate(zip(answers, expected, strict=False), start=1):
        assert answer["error"].startswith(f"line {number}: ") and what in answer["error"], answer
    assert "candidates" in answers[-1]


def test_robot_answers_ok_false_for_objects_that_exist(capsys: pytest.CaptureFixture[str]) -> None:
    """Scene 8 with 3 objects: a small ball, a block, a large ball. A place target that cannot
    hold the object is refused before the arm moves (CONTRACT.md): nothing is picked or moved."""
    base = ["robot", "--seed", "8", "--objects", "3", "--json"]
    assert main([*base, "--pick", "2"]) == 0
    alone = json.loads(capsys.readouterr().out)
    assert alone["pick"]["ok"]
    assert main([*base, "--pick", "2", "--place", "3"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["pick"] == {
        "ok": False,
        "grasp": alone["pick"]["grasp"],
        "reason": "not picked: a ball cannot hold anything",
    }
    assert result["place"] == {"ok": False, "reason": "a ball cannot hold anything"}
    assert main([*base, "--pick", "2", "--place", "2"]) == 0
    unmoved = json.loads(capsys.readouterr().out)
    assert unmoved["pick"]["ok"] is False and unmoved["place"]["ok"] is False
    assert "nothing holds itself" in unmoved["place"]["reason"]
    assert unmoved["final"] == result["final"]
    # A plate is too flat for any grasp: the answer still names the kind the rule chooses.
    assert main(["robot", "--seed", "3", "--pick", "1", "--json"]) == 0
    flat = json.loads(capsys.readouterr().out)["pick"]
    assert flat["ok"] is False and flat["grasp"] in ("top-down", "forward")
    assert flat["reason"] == "it is too flat for the gripper"


def test_scene_over_an_existing_scene_writes_all_or_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "s"
    assert main(["scene", "--seed", "1", "--objects", "2", "--out", str(out)]) == 0
    rgb = (out / "rgb.png").read_bytes()
    (out / "scene.json").unlink()
    (out / "scene.json").mkdir()  # the last file cannot be replaced
    code = main(["scene", "--seed", "2", "--objects", "2", "--out", str(out)])
    _one_line(code, capsys, "scene.json is a folder")
    assert (out / "rgb.png").read_bytes() == rgb
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s"]  # no temporary folder left


def _interruptible() -> None:
    # A job started in the background of a shell (as CI may run us) ignores SIGINT, and so
    # would its children: Python installs its KeyboardInterrupt handler only over SIG_DFL.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _refground(*argv: str, stdin: int | None = None) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, "-m", "app.cli", *argv],
        cwd=ROOT,
        env=env,
        stdin=stdin,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        preexec_fn=_interruptible,
    )


@pytest.mark.parametrize(
    ("argv", "codes"),
    [(["robot", "--seed", "1", "--objects", "1", "--pick", "1", "--json"], (141,)),
     (["--help"], (0, 141))],  # argparse itself swallows the error of writing its help
)  # fmt: skip
def test_a_closed_pipe_ends_quietly(argv: list[str], codes: tuple[int, ...]) -> None:
    proc = _refground(*argv)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # as `| head` does once it has what it wants
    err = proc.stderr.read()
    assert proc.wait(timeout=60) in codes
    assert err == b""


@pytest.mark.parametrize("after_s", [0.4, 1.0, 1.8, 2.6])
def test_ctrl_c_during_start_up_is_one_line(after_s: float) -> None:
    # A batch read from a stdin that stays open never ends by itself, so the interrupt always
    # finds it running: amid the imports of numpy, torch or open3d (whose compiled parts once
    # made it an ImportError, a hang or a death by SIGINT), or waiting for a line.
    proc = _refground("ground", "--batch", "-", stdin=subprocess.PIPE)
    time.sleep(after_s)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=60)  # before communicate() closes stdin: that EOF would end the batch
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err == b"refground: interrupted.\n"


# Where a Ctrl-C lands that once went wrong, as a module run with `python -m` (as the tests
# run the CLI) that sends itself the signal there while `main` runs its command.
_INTERRUPTED_AT = {
    # dataclass and namedtuple creation run generated code from a string: an interrupt leaving
    # it made Python end by SIGINT (-2) after our handler had printed its line
    "code run from a string": (
        "def run(argv):\n"
        "    exec('os.kill(os.getpid(), signal.SIGINT)\\nsum(range(10 ** 6))', "
        "{'os': os, 'signal': signal})\n"
    ),
    # class creation wraps what a descriptor's __set_name__ raises (a dataclass field's) in a
    # RuntimeError: a traceback
    "a __set_name__": (
        "class Field:\n"
        "    def __set_name__(self, owner, name):\n"
        "        os.kill(os.getpid(), signal.SIGINT)\n"
        "        sum(range(10 ** 6))\n"
        "def run(argv):\n"
        "    class Owner:\n"
        "        x = Field()\n"
        "    time.sleep(20)\n"
    ),
    # the garbage collector runs finalisers anywhere, and one drops what it raises: the
    # interrupt was lost and a batch reading stdin went on waiting
    "a finaliser": (
        "class Dropped:\n"
        "    def __del__(self):\n"
        "        os.kill(os.getpid(), signal.SIGINT)\n"
        "        sum(range(10 ** 6))\n"
        "def run(argv):\n"
        "    Dropped()\n"
        "    time.sleep(20)\n"
    ),
}


@pytest.mark.parametrize("where", sorted(_INTERRUPTED_AT))
def test_ctrl_c_anywhere_is_one_line_and_130(where: str, tmp_path: Path) -> None:
    (tmp_path / "interrupted.py").write_text(
        "import os, signal, sys, time\nimport app.cli\n"
        + _INTERRUPTED_AT[where]
        + "app.cli._run = run\nsys.exit(app.cli.main([]))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-m", "interrupted"],
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        preexec_fn=_interruptible,
        timeout=60,
    )
    assert (proc.returncode, proc.stderr) == (130, b"refground: interrupted.\n")


def test_refused_weights_give_one_line_without_torchs_advice(tmp_path: Path) -> None:
    weights = tmp_path / "w.pt"
    with weights.open("wb") as f:
        pickle.dump({"format": 1}, f)
    proc = _refground("ground", "--seed", "1", "--objects", "2", "--query", "x", "--weights",
                      str(weights))  # fmt: skip
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2
    assert (
        err.decode()
        == f"refground: error: {weights} is not a refground weights file: it is not a torch file.\n"
    )


def test_a_query_in_another_language_is_answered_with_nothing_fits(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main([*SEEDED, "--query", "红色的杯子", "--json"]) == 0
    result = _strict(capsys.readouterr().out)
    assert result["target"] is None and result["fit"]["unsupported"] == ["红色的杯子"]
    assert main([*SEEDED, "--query", "红色的杯子"]) == 0
    assert "only English is understood" in capsys.readouterr().out
