"""grounding.data: our sets and RefCOCO (`refs(unc).p` + `instances.json`) load; bad ones do not."""

from __future__ import annotations

import json
import os
import pickle
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from grounding.data import load_dataset
from grounding.errors import GroundingError

W, H = 64, 48


def _image(path: Path, mode: str = "RGB") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    shape = (H, W, 3) if mode == "RGB" else (H, W)
    Image.fromarray(np.zeros(shape, np.uint8), mode).save(path)


def _refcoco(root: Path) -> Path:
    """A two-image RefCOCO-format fixture: refs(unc).p of plain dicts, instances.json, images/."""
    root.mkdir(parents=True, exist_ok=True)
    names = {1: "COCO_train2014_000000000001.jpg", 2: "COCO_train2014_000000000002.jpg"}
    for name in names.values():
        _image(root / "images" / name)
    instances = {
        "images": [{"id": i, "file_name": n, "width": W, "height": H} for i, n in names.items()],
        "annotations": [
            {"id": 10, "image_id": 1, "category_id": 1, "bbox": [1, 2, 10, 20], "area": 200,
             "iscrowd": 0, "segmentation": [[1, 2, 11, 2, 11, 22]]},
            {"id": 20, "image_id": 2, "category_id": 2, "bbox": [5, 5, 4, 4], "area": 16,
             "iscrowd": 0, "segmentation": [[5, 5, 9, 5, 9, 9]]},
        ],
        "categories": [{"id": 1, "name": "person"}, {"id": 2, "name": "cup"}],
    }  # fmt: skip
    (root / "instances.json").write_text(json.dumps(instances))
    refs = [
        {"ref_id": 0, "ann_id": 10, "image_id": 1, "split": "testA", "category_id": 1,
         "file_name": "COCO_train2014_000000000001_10.jpg", "sent_ids": [0],
         "sentences": [{"tokens": ["man", "on", "left"], "raw": "Man on left",
                        "sent": "man on left", "sent_id": 0}]},
        {"ref_id": 1, "ann_id": 20, "image_id": 2, "split": "testB", "category_id": 2,
         "file_name": "COCO_train2014_000000000002_20.jpg", "sent_ids": [1, 2],
         "sentences": [{"tokens": ["cup"], "raw": "cup", "sent": "cup", "sent_id": 1},
                       {"tokens": ["white", "cup"], "raw": "white cup", "sent": "white cup",
                        "sent_id": 2}]},
    ]  # fmt: skip
    (root / "refs(unc).p").write_bytes(pickle.dumps(refs, protocol=2))
    return root


def _ours(root: Path) -> Path:
    """A one-image set in our layout (as `refground data generate` writes it)."""
    root.mkdir(parents=True, exist_ok=True)
    _image(root / "images/000001.png")
    _image(root / "depth/000001.png", "L")
    _image(root / "ignore/000001.png", "L")
    image = {"id": 1, "file_name": "images/000001.png", "width": W, "height": H,
             "depth_file": "depth/000001.png", "ignore_file": "ignore/000001.png",
             "camera": {}, "seed": 7, "split": "train"}  # fmt: skip
    ann = {"id": 101, "image_id": 1, "category_id": 1, "bbox": [2, 3, 4, 5], "area": 20,
           "iscrowd": 0, "color": "red", "size": "small"}  # fmt: skip
    (root / "instances.json").write_text(
        json.dumps(
            {"images": [image], "annotations": [ann], "categories": [{"id": 1, "name": "cup"}]}
        )  # fmt: skip
    )
    sentence = {"raw": "the red cup", "sent": "the red cup", "tokens": ["the", "red", "cup"],
                "sent_id": 0, "kind": "appearance"}  # fmt: skip
    ref = {"ref_id": 0, "ann_id": 101, "image_id": 1, "split": "train", "category_id": 1,
           "sent_ids": [0], "sentences": [sentence], "landmark_ann_ids": []}  # fmt: skip
    (root / "refs.json").write_text(json.dumps([ref]))
    regions = [{"ann_id": 101, "image_id": 1, "descriptions": ["small red cup", "red cup"]}]
    (root / "regions.json").write_text(json.dumps(regions))
    absent = [{"image_id": 1, "split": "train", "sentences": ["the laptop"]}]
    (root / "absent.json").write_text(json.dumps(absent))
    return root


def test_refcoco_fixture_loads_with_xyxy_boxes(tmp_path: Path) -> None:
    ds = load_dataset(_refcoco(tmp_path / "refcoco"))
    assert ds.annotations[10]["bbox"] == [1, 2, 10, 20]
    assert ds.annotations[10]["box"] == [1.0, 2.0, 11.0, 22.0]
    assert ds.categories == {1: "person", 2: "cup"}
    assert Path(ds.images[2]["path"]) == tmp_path / "refcoco/images/COCO_train2014_000000000002.jpg"
    assert [s["sent"] for s in ds.refs[1]["sentences"]] == ["cup", "white cup"]
    assert ds.refs[0]["sentences"][0]["kind"] is None


def test_test_split_matches_test_a_and_test_b_as_refer_does(tmp_path: Path) -> None:
    ds = load_dataset(_refcoco(tmp_path / "refcoco"))
    assert [r["ref_id"] for r in ds.refs_for_split("test")] == [0, 1]
    assert [r["ref_id"] for r in ds.refs_for_split("testA")] == [0]
    assert [r["ref_id"] for r in ds.refs_for_split("testB")] == [1]
    assert ds.refs_for_split("train") == []


def test_unknown_split_names_the_valid_ones(tmp_path: Path) -> None:
    ds = load_dataset(_refcoco(tmp_path / "refcoco"))
    with pytest.raises(GroundingError, match="testB"):
        ds.refs_for_split("testing")


class _Exploit:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple:
        return (os.system, (f"touch {self.marker}",))


def test_pickle_that_would_call_os_system_is_refused(tmp_path: Path) -> None:
    root = _refcoco(tmp_path / "refcoco")
    marker = tmp_path / "pwned"
    (root / "refs(unc).p").write_bytes(pickle.dumps([{"ref_id": 0, "x": _Exploit(marker)}]))
    with pytest.raises(GroundingError, match=r"refs\(unc\)\.p"):
        load_dataset(root)
    assert not marker.exists()


def test_pickle_of_something_but_a_list_of_refs_is_refused(tmp_path: Path) -> None:
    root = _refcoco(tmp_path / "refcoco")
    (root / "refs(unc).p").write_bytes(pickle.dumps({"not": "a list"}))
    with pytest.raises(GroundingError, match=r"refs\(unc\)\.p"):
        load_dataset(root)


def test_our_layout_loads_depth_ignore_regions_and_absent(tmp_path: Path) -> None:
    root = _ours(tmp_path / "ours")
    ds = load_dataset(root)
    image = ds.images[1]
    assert Path(image["path"]) == root / "images/000001.png"
    assert Path(image["depth_path"]) == root / "depth/000001.png"
    assert Path(image["ignore_path"]) == root / "ignore/000001.png"
    assert ds.annotations[101]["box"] == [2.0, 3.0, 6.0, 8.0]
    assert ds.refs[0]["sentences"][0]["kind"] == "appearance"
    assert ds.regions[0]["descriptions"][0] == "small red cup"
    assert ds.absent[0]["sentences"] == ["the laptop"]


def test_missing_image_is_named(tmp_path: Path) -> None:
    root = _ours(tmp_path / "ours")
    (root / "depth/000001.png").unlink()
    with pytest.raises(GroundingError, match="depth/000001.png is missing"):
        load_dataset(root)


def test_corrupt_image_is_named(tmp_path: Path) -> None:
    root = _refcoco(tmp_path / "refcoco")
    (root / "images/COCO_train2014_000000000002.jpg").write_bytes(b"not a jpeg at all")
    with pytest.raises(GroundingError, match="COCO_train2014_000000000002.jpg is not a readable"):
        load_dataset(root)


def test_image_of_the_wrong_size_is_named(tmp_path: Path) -> None:
    root = _ours(tmp_path / "ours")
    Image.new("RGB", (W + 1, H)).save(root / "images/000001.png")
    with pytest.raises(GroundingError, match="000001.png is 65x48"):
        load_dataset(root)


def test_annotation_pointing_at_missing_image_is_named(tmp_path: Path) -> None:
    root = _ours(tmp_path / "ours")
    data = json.loads((root / "instances.json").read_text())
    data["annotations"][0]["image_id"] = 99
    (root / "instances.json").write_text(json.dumps(data))
    with pytest.raises(GroundingError, match=r"instances.json: annotation 101 .* image 99"):
        load_dataset(root)


def test_ref_pointing_at_missing_annotation_is_named(tmp_path: Path) -> None:
    root = _ours(tmp_path / "ours")
    refs = json.loads((root / "refs.json").read_text())
    refs[0]["ann_id"] = 555
    (root / "refs.json").write_text(json.dumps(refs))
    with pytest.raises(GroundingError, match=r"refs.json: ref 0 points at annotation 555"):
        load_dataset(root)


def test_corrupt_json_is_named(tmp_path: Path) -> None:
    root = _ours(tmp_path / "ours")
    (root / "regions.json").write_text("[{")
    with pytest.raises(GroundingError, match="regions.json is not valid JSON"):
        load_dataset(root)


def test_folder_without_refs_says_what_it_needs(tmp_path: Path) -> None:
    with pytest.raises(GroundingError, match=r"neither refs.json .* refs\(unc\)\.p"):
        load_dataset(tmp_path)
