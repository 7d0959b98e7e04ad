"""`refground scene`: the files of CONTRACT.md, byte-identical reruns, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from app.cli import main
from grounding.frame import load_frame


def _refground(*args: str) -> subprocess.CompletedProcess:
    code = "import sys; from app.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120
    )


def test_scene_writes_the_contract_files_that_grounding_reads(tmp_path: Path) -> None:
    out = tmp_path / "scene"
    assert main(["scene", "--seed", "3", "--objects", "9", "--out", str(out)]) == 0
    assert sorted(f.name for f in out.iterdir()) == sorted(
        ["rgb.png", "depth.png", "camera.json", "ignore.png", "scene.json"]
    )
    with Image.open(out / "depth.png") as im:
        assert im.mode.startswith("I;16") or im.mode == "I"
        depth_mm = np.asarray(im)
    assert 500 < np.median(depth_mm[depth_mm > 0]) < 1500
    camera = json.loads((out / "camera.json").read_text())
    assert set(camera) == {
        "width",
        "height",
        "fx",
        "fy",
        "cx",
        "cy",
        "depth_scale",
        "T_world_from_camera",
    }
    assert (camera["width"], camera["height"], camera["depth_scale"]) == (640, 480, 0.001)
    scene = json.loads((out / "scene.json").read_text())
    assert scene["seed"] == 3 and 1 <= len(scene["objects"]) <= 9
    for obj in scene["objects"]:
        assert set(obj) == {
            "id",
            "category",
            "color",
            "size",
            "position",
            "dims",
            "box",
            "visible_fraction",
        }
        x1, y1, x2, y2 = obj["box"]
        assert 0 <= x1 < x2 <= 640 and 0 <= y1 < y2 <= 480
        assert " " not in obj["color"] and obj["size"] in ("small", "medium", "large")
    frame = load_frame(out)
    assert frame.rgb.shape == (480, 640, 3) and frame.ignore is not None and frame.ignore.any()


def test_same_seed_gives_byte_identical_scene_json_across_runs(tmp_path: Path) -> None:
    for name in ("a", "b"):
        done = _refground("scene", "--seed", "21", "--objects", "12", "--out", str(tmp_path / name))
        assert done.returncode == 0, done.stderr
        assert done.stderr == ""
    assert (tmp_path / "a/scene.json").read_bytes() == (tmp_path / "b/scene.json").read_bytes()


def test_width_and_height_scale_the_image_and_focal_length(tmp_path: Path) -> None:
    out = tmp_path / "small"
    assert (
        main(["scene", "--seed", "1", "--out", str(out), "--width", "320", "--height", "240"]) == 0
    )
    camera = json.loads((out / "camera.json").read_text())
    assert (camera["fx"], camera["fy"], camera["cx"], camera["cy"]) == (262.5, 262.5, 160.0, 120.0)
    with Image.open(out / "rgb.png") as im:
        assert im.size == (320, 240)


def test_rerunning_into_an_existing_scene_folder_replaces_its_files(tmp_path: Path) -> None:
    out = tmp_path / "scene"
    assert main(["scene", "--seed", "1", "--objects", "2", "--out", str(out)]) == 0
    (out / "notes.txt").write_text("mine")
    assert main(["scene", "--seed", "2", "--objects", "3", "--out", str(out)]) == 0
    assert json.loads((out / "scene.json").read_text())["seed"] == 2
    assert (out / "notes.txt").read_text() == "mine"
    assert sorted(f.name for f in tmp_path.iterdir()) == ["scene"], "no temporary folder is left"


@pytest.mark.parametrize(
    "args",
    [
        ["--seed", "abc"],
        ["--seed", "1.5"],
        ["--seed", "1", "--objects", "0"],
        ["--seed", "1", "--objects", "31"],
        ["--seed", "1", "--width", "0"],
        ["--seed", "1", "--sensor", "d455"],
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(
    tmp_path: Path, args: list[str]
) -> None:
    done = _refground("scene", *args, "--out", str(tmp_path / "scene"))
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and "error" in done.stderr
    assert list(tmp_path.iterdir()) == []


def test_an_output_folder_that_cannot_be_written_exits_2(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    done = _refground("scene", "--seed", "1", "--out", str(blocker / "scene"))
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and str(blocker) in done.stderr
    done = _refground("scene", "--seed", "1", "--out", str(blocker))
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1
    assert sorted(f.name for f in tmp_path.iterdir()) == ["file"]


def test_a_sensor_scene_has_the_same_truth_and_noisy_depth_with_holes(tmp_path: Path) -> None:
    for sensor in ("clean", "d435"):
        args = ["scene", "--seed", "4", "--objects", "8", "--sensor", sensor]
        assert main([*args, "--out", str(tmp_path / sensor)]) == 0
    clean, d435 = (load_frame(tmp_path / name) for name in ("clean", "d435"))
    assert (tmp_path / "clean" / "scene.json").read_bytes() == (
        tmp_path / "d435" / "scene.json"
    ).read_bytes()
    assert clean.depth is not None and d435.depth is not None
    both = (clean.depth > 0) & (d435.depth > 0)
    error = np.abs(d435.depth[both] - clean.depth[both])
    assert 0.001 < float(np.median(error)) < 0.01
    assert (d435.depth == 0).mean() > (clean.depth == 0).mean() + 0.01
    assert not np.array_equal(clean.rgb, d435.rgb)
    rerun = tmp_path / "again"
    assert main(["scene", "--seed", "4", "--sensor", "d435", "--out", str(rerun)]) == 0
    assert (rerun / "depth.png").read_bytes() == (tmp_path / "d435" / "depth.png").read_bytes()
