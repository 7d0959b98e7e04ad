"""`refground ground` as CONTRACT.md states it: single requests, batches, and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from app.cli import main
from sim.io import save_scene
from sim.scene import SceneConfig

SEED, OBJECTS = 81, 6
CANDIDATE_KEYS = {"box", "centroid", "score", "caption", "relevant"}


@pytest.fixture(scope="module")
def scene_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("scene") / "s81"
    save_scene(folder, SceneConfig(seed=SEED, objects=OBJECTS))
    return folder


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["ground", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_seed_query_prints_contract_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(
        capsys, "--seed", str(SEED), "--objects", str(OBJECTS), "--query", "the red cup", "--json"
    )
    assert code == 0
    result = json.loads(out)
    assert set(result) == {"query", "target", "candidates", "fit", "read_as", "timing_ms"}
    assert result["read_as"] == {}
    fit = result["fit"]
    assert set(fit) == {"ok", "score", "unsupported"} and fit["ok"] is True
    assert 0.0 < fit["score"] <= 1.0 and fit["unsupported"] == []
    assert set(result["target"]) == CANDIDATE_KEYS - {"relevant"}
    assert all(set(c) == CANDIDATE_KEYS for c in result["candidates"])
    assert result["target"]["box"] == result["candidates"][0]["box"]


def test_scene_folder_with_gt_proposals_uses_its_boxes(
    capsys: pytest.CaptureFixture[str], scene_dir: Path
) -> None:
    code, out, _ = _run(
        capsys, "--scene", str(scene_dir), "--query", "the red bowl", "--proposals", "gt", "--json"
    )
    assert code == 0
    boxes = [o["box"] for o in json.loads((scene_dir / "scene.json").read_text())["objects"]]
    assert sorted(c["box"] for c in json.loads(out)["candidates"]) == sorted(boxes)


def test_plain_answer_and_plot(
    capsys: pytest.CaptureFixture[str], scene_dir: Path, tmp_path: Path
) -> None:
    plot = tmp_path / "cluster.png"
    code, out, _ = _run(
        capsys, "--scene", str(scene_dir), "--query", "the red cup", "--plot", str(plot)
    )
    assert code == 0 and out.startswith('"the red cup":') and len(out.splitlines()) == 1
    with Image.open(plot) as im:
        assert im.format == "PNG" and im.size[0] > 300


@pytest.mark.parametrize("query", ["", "   ", "cup " * 201])
def test_bad_query_exits_2_with_one_line(capsys: pytest.CaptureFixture[str], query: str) -> None:
    code, out, err = _run(capsys, "--seed", "1", "--query", query)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "query" in err


def _broken_copy(scene_dir: Path, tmp_path: Path, name: str) -> Path:
    folder = tmp_path / "broken"
    folder.mkdir()
    for f in ("rgb.png", "depth.png", "camera.json"):
        (folder / f).write_bytes((scene_dir / f).read_bytes())
    if name == "rgb":
        (folder / "rgb.png").write_bytes(b"not a png")
    else:
        Image.fromarray(np.zeros((10, 10), np.uint16)).save(folder / "depth.png")
    return folder


@pytest.mark.parametrize("name", ["rgb", "depth"])
def test_bad_images_exit_2_with_one_line(
    capsys: pytest.CaptureFixture[str], scene_dir: Path, tmp_path: Path, name: str
) -> None:
    folder = _broken_copy(scene_dir, tmp_path, name)
    code, out, err = _run(capsys, "--scene", str(folder), "--query", "the cup")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and name in err


def test_batch_answers_every_line_in_order_despite_a_broken_one(
    capsys: pytest.CaptureFixture[str], scene_dir: Path, tmp_path: Path
) -> None:
    lines = [
        json.dumps({"scene": str(scene_dir), "query": "the red cup"}),
        '{"scene": "broken',
        json.dumps({"scene": str(scene_dir), "query": "the red cup", "combine": "max"}),
        json.dumps({"seed": SEED, "objects": OBJECTS, "query": "  "}),
        json.dumps({"scene": str(scene_dir), "query": "the cup", "exclude": [[0, 0, 1, 1]]}),
    ]
    batch = tmp_path / "requests.jsonl"
    batch.write_text("\n".join(lines) + "\n")
    code, out, _ = _run(capsys, "--batch", str(batch))
    assert code == 0
    answers = [json.loads(line) for line in out.splitlines()]
    assert len(answers) == 5
    assert [("error" in a) for a in answers] == [False, True, False, True, False]
    assert answers[0]["timing_ms"]["load"] == answers[2]["timing_ms"]["load"]  # loaded once
    assert answers[0]["target"]["box"] == answers[2]["target"]["box"]


def test_json_timing_says_when_perception_reached_a_cap(
    capsys: pytest.CaptureFixture[str],
    caplog: pytest.LogCaptureFixture,
    scene_dir: Path,
    tmp_path: Path,
) -> None:
    # The top third of the real scene's depth made 4x4-pixel tiles at their own depths (0.6 to
    # 1 m, in front of the far table): about 2,000 parts, where sensor frames have under 500.
    capped_dir = tmp_path / "tiles"
    capped_dir.mkdir()
    for name in ("rgb.png", "camera.json", "ignore.png"):
        (capped_dir / name).write_bytes((scene_dir / name).read_bytes())
    with Image.open(scene_dir / "depth.png") as im:
        depth = np.asarray(im).astype(np.uint16)
    h, w = depth.shape
    rng = np.random.default_rng(1)
    tiles = rng.integers(600, 1000, (h // 4, w // 4)).repeat(4, 0).repeat(4, 1)
    top = depth[: h // 3]
    depth[: h // 3] = np.where(top > 0, np.minimum(top, tiles[: h // 3]), tiles[: h // 3])
    Image.fromarray(depth).save(capped_dir / "depth.png")
    code, out, _ = _run(capsys, "--scene", str(scene_dir), "--query", "the red cup", "--json")
    assert code == 0 and set(json.loads(out)["timing_ms"]) == {"load", "query"}
    with caplog.at_level("WARNING", logger="grounding.perception.proposals"):
        code, out, _ = _run(capsys, "--scene", str(capped_dir), "--query", "the red cup", "--json")
    assert code == 0
    timing = json.loads(out)["timing_ms"]
    assert "max_parts" in timing["capped"], timing
    assert any("proposals capped" in r.getMessage() for r in caplog.records)
    code, out, _ = _run(capsys, "--scene", str(capped_dir), "--query", "the red cup")
    assert code == 0 and "Proposals capped:" in out and "max_parts" in out
