"""`refground eval --sensor`: a generated set's images as a sensor model gives them (seeded per
image), grounded with the shipped weights; on a tiny generated set."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.bridge.frames import sensor_frames
from app.cli import main
from grounding.data import Record, load_dataset
from grounding.evaluate import EvalConfig, FrameSource, evaluate, frame_of
from grounding.frame import Frame
from sim.dataset import DatasetConfig, generate_dataset


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sensor") / "set"
    generate_dataset(
        DatasetConfig(
            scenes=1, out=out, workers=1, seed=3, min_objects=4, max_objects=5, progress=False
        )
    )
    return out


def test_sensor_frames_are_noisy_with_holes_and_the_same_every_run(data: Path) -> None:
    ds = load_dataset(data)
    first = ds.images[min(ds.images)]
    second = dict(first, id=int(first["id"]) + 1)  # the same image under another id
    stored, clean = frame_of(first), sensor_frames("clean").read(first, True)
    assert stored.depth is not None and clean.depth is not None
    assert np.array_equal(clean.depth, stored.depth) and np.array_equal(clean.rgb, stored.rgb)
    d435 = sensor_frames("d435")
    noisy = d435.read(first, True)
    assert d435.name == "d435" and noisy.depth is not None
    seen = (stored.depth > 0) & (noisy.depth > 0)
    # Noise of millimetres on the table a metre away, readings lost at borders and in holes.
    assert 0.5e-3 < np.median(np.abs(noisy.depth[seen] - stored.depth[seen])) < 10e-3
    assert (noisy.depth == 0).mean() > (stored.depth == 0).mean() + 0.01
    assert np.abs(noisy.rgb.astype(int) - stored.rgb).mean() > 1.0
    other = d435.read(second, True)  # seeded by the image id, not by the order of reading
    assert other.depth is not None and not np.array_equal(other.depth, noisy.depth)
    again = d435.read(first, True)
    assert again.depth is not None
    assert np.array_equal(again.depth, noisy.depth) and np.array_equal(again.rgb, noisy.rgb)
    kinect = sensor_frames("kinect").read(first, True)
    assert kinect.depth is not None and not np.array_equal(kinect.depth, noisy.depth)
    assert d435.read(first, False).depth is None  # --no-depth: RGB only, as sensor gives it


def test_evaluate_grounds_the_frames_the_source_reads(data: Path) -> None:
    ds = load_dataset(data)
    d435 = sensor_frames("d435")
    read: list[int] = []

    def spy(image: Record, depth: bool) -> Frame:
        read.append(int(image["id"]))
        return d435.read(image, depth)

    cfg = EvalConfig(data=data, split="all", proposals=("segment",), combines=("noisy-or",))
    report = evaluate(cfg, ds=ds, frames=FrameSource("d435", spy))
    assert sorted(read) == sorted({int(r["image_id"]) for r in ds.refs})
    assert report.sensor == "d435" and report.to_json()["sensor"] == "d435"
    assert report.cell("all", "ours/noisy-or", "segment").total > 0


def _eval(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["eval", "--quiet", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_eval_and_heldout_say_the_sensor(data: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ("--data", str(data), "--split", "all", "--proposals", "segment")
    code, out, _ = _eval(capsys, *args, "--sensor", "kinect", "--combine", "noisy-or")
    assert code == 0 and "as sensor kinect gives them" in out
    code, out, _ = _eval(capsys, *args, "--sensor", "d435", "--phrasings", "heldout", "--json")
    assert code == 0
    report = json.loads(out)
    assert report["sensor"] == "d435" and report["proposals"]["segment"]["total"] > 0


def test_sensor_with_calibrate_is_refused_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "none"
    code, _, err = _eval(capsys, "--data", str(missing), "--sensor", "d435", "--calibrate")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--sensor" in err
    assert not missing.exists()
