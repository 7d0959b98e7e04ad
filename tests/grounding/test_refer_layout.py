"""RefCOCO's own layout (a REFER data root) from the CLI, RGB images without depth, and generated
sets that REFER's loader reads as it reads RefCOCO.

The REFER-like reader below does what `lichengunc/refer`'s `REFER.__init__` / `createIndex` /
`getMask` do (reference/grounding.md §2) without importing any of REFER's code.
"""

from __future__ import annotations

import contextlib
import json
import os
import pickle
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image, ImageDraw
from pycocotools import mask as coco_mask

from app.cli import main
from grounding.build import build_models
from grounding.data import load_dataset
from grounding.errors import GroundingError
from grounding.evaluate import OUR_TEST_SPLITS, REFCOCO_TEST_SPLITS, frame_of
from grounding.frame import Frame
from grounding.grounder import Grounder
from grounding.perception import proposals_from_boxes, propose
from grounding.train import WEIGHTS
from sim.dataset import DatasetConfig, generate_dataset

# pycocotools 2.0.11 warns about numpy 2's copy keyword inside its own decode.
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning:pycocotools")

W, H = 96, 72
# COCO's category ids for the three the fixture uses.
CATEGORIES = [
    {"id": 1, "name": "person", "supercategory": "person"},
    {"id": 47, "name": "cup", "supercategory": "kitchen"},
    {"id": 51, "name": "bowl", "supercategory": "kitchen"},
]
COLOURS = {"red": (200, 30, 30), "blue": (30, 60, 210), "green": (30, 160, 50)}
# Per image: its split and objects (category id, colour, box x1, y1, x2, y2). Ids are large, as
# COCO's are, so that the 12-digit names matter.
IMAGES = {
    391895: ("train", [(47, "red", 6, 30, 26, 60), (51, "blue", 40, 40, 80, 62)]),
    522418: ("train", [(1, "green", 10, 8, 30, 66), (47, "blue", 50, 34, 66, 58)]),
    184613: ("train", [(51, "red", 8, 44, 48, 66), (47, "green", 60, 30, 78, 58)]),
    318219: ("train", [(1, "blue", 60, 6, 84, 68), (51, "green", 6, 42, 46, 64)]),
    554625: ("val", [(47, "red", 60, 30, 80, 60), (1, "green", 8, 6, 30, 68)]),
    574769: ("testA", [(1, "red", 30, 6, 54, 68), (47, "blue", 70, 36, 88, 62)]),
    60623: ("testB", [(47, "green", 10, 30, 30, 60), (51, "red", 44, 42, 90, 64)]),
}
# Python 2 kept `str` as bytes: one sentence in UTF-8 and one in Latin-1 (RefCOCO has both
# kinds of non-ASCII bytes in its raw sentences), one as Python 2 `unicode`.
SENTENCES: dict[tuple[int, int], list[bytes | str]] = {
    (391895, 0): [b"red cup on the left", "the café cup".encode()],
    (554625, 0): [b"red cup", "naïve red cup".encode("latin-1")],
    (574769, 0): [b"man in red", "the person in the middle"],
}


def _py2(obj: Any) -> bytes:
    """`obj` as Python 2's cPickle writes it with protocol 2: bytes as `str` (SHORT_BINSTRING /
    BINSTRING), str as `unicode` (BINUNICODE), ints, lists and dicts, no memo."""
    if isinstance(obj, bytes):
        if len(obj) < 256:
            return b"U" + bytes([len(obj)]) + obj
        return b"T" + struct.pack("<i", len(obj)) + obj
    if isinstance(obj, str):
        data = obj.encode("utf-8")
        return b"X" + struct.pack("<I", len(data)) + data
    if isinstance(obj, int):
        return b"J" + struct.pack("<i", obj)
    if isinstance(obj, list):
        return b"]" + (b"(" + b"".join(_py2(v) for v in obj) + b"e" if obj else b"")
    if isinstance(obj, dict):
        items = b"".join(_py2(k) + _py2(v) for k, v in obj.items())
        return b"}" + (b"(" + items + b"u" if obj else b"")
    raise TypeError(type(obj))


def py2_pickle(obj: Any) -> bytes:
    return b"\x80\x02" + _py2(obj) + b"."


def _text(sentence: bytes | str) -> str:
    if isinstance(sentence, str):
        return sentence
    try:
        return sentence.decode("utf-8")
    except UnicodeDecodeError:
        return sentence.decode("latin-1")


def write_refcoco(root: Path) -> Path:
    """A REFER data root as RefCOCO ships it: refcoco/refs(unc).p (a Python 2 protocol-2
    pickle, byte-string keys), refcoco/instances.json (polygons), RGB jpgs without depth."""
    images_dir = root / "images/mscoco/images/train2014"
    images_dir.mkdir(parents=True)
    (root / "refcoco").mkdir()
    images, annotations, refs = [], [], []
    sent_id = 0
    names = {c["id"]: c["name"] for c in CATEGORIES}
    for image_id, (split, objects) in IMAGES.items():
        name = f"COCO_train2014_{image_id:012d}.jpg"
        im = Image.new("RGB", (W, H), (120, 110, 100))
        draw = ImageDraw.Draw(im)
        for k, (category, colour, x1, y1, x2, y2) in enumerate(objects):
            draw.rectangle((x1, y1, x2 - 1, y2 - 1), fill=COLOURS[colour])
            ann_id = image_id * 10 + k
            annotations.append({
                "id": ann_id, "image_id": image_id, "category_id": category,
                "bbox": [float(x1), float(y1), float(x2 - x1), float(y2 - y1)],
                "area": float((x2 - x1) * (y2 - y1)), "iscrowd": 0,
                "segmentation": [[x1, y1, x2, y1, x2, y2, x1, y2]],
            })  # fmt: skip
            default = [f"{colour} {names[category]}".encode(), f"the {colour} one".encode()]
            sentences = []
            for raw in SENTENCES.get((image_id, k), default):
                text = _text(raw)
                tokens = [t.encode("utf-8") if isinstance(raw, bytes) else t
                          for t in text.lower().split()]  # fmt: skip
                sentences.append(
                    {b"tokens": tokens, b"raw": raw, b"sent": raw, b"sent_id": sent_id}
                )
                sent_id += 1
            refs.append({
                b"ref_id": len(refs), b"ann_id": ann_id, b"image_id": image_id,
                b"split": split.encode(), b"category_id": category,
                b"file_name": f"COCO_train2014_{image_id:012d}_{ann_id}.jpg".encode(),
                b"sent_ids": [s[b"sent_id"] for s in sentences], b"sentences": sentences,
            })  # fmt: skip
        im.save(images_dir / name, quality=95)
        images.append({"id": image_id, "file_name": name, "width": W, "height": H})
    instances = {"images": images, "annotations": annotations, "categories": CATEGORIES}
    (root / "refcoco/instances.json").write_text(json.dumps(instances))
    (root / "refcoco/refs(unc).p").write_bytes(py2_pickle(refs))
    return root


@pytest.fixture(scope="module")
def refcoco(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_refcoco(tmp_path_factory.mktemp("refer") / "data")


@pytest.fixture(scope="module")
def trained(refcoco: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """Weights trained on the fixture for one epoch from the CLI, and what train printed."""
    out = tmp_path_factory.mktemp("run")
    capture = out / "stdout.txt"
    with capture.open("w") as f, contextlib.redirect_stdout(f):
        code = main(["train", "--data", str(refcoco), "--dataset", "refcoco", "--split-by", "unc",
                     "--out", str(out), "--epochs", "1", "--threads", "1", "--quiet"])  # fmt: skip
    assert code == 0
    return out / WEIGHTS, capture.read_text()


def refer_index(data_root: Path, dataset: str = "refcoco", split_by: str = "unc") -> dict:
    """What REFER's __init__ and createIndex build, read the way refer.py reads it."""
    data_dir = data_root / dataset
    image_dir = data_root / "images/mscoco/images/train2014"
    with (data_dir / f"refs({split_by}).p").open("rb") as f:
        refs = pickle.load(f)
    with (data_dir / "instances.json").open() as f:
        instances = json.load(f)
    anns = {a["id"]: a for a in instances["annotations"]}
    imgs = {i["id"]: i for i in instances["images"]}
    cats = {c["id"]: c["name"] for c in instances["categories"]}
    img_to_anns: dict[int, list] = {}
    for ann in instances["annotations"]:
        img_to_anns.setdefault(ann["image_id"], []).append(ann)
    sents, ref_to_ann, cat_to_refs = {}, {}, {}
    for ref in refs:
        ref_to_ann[ref["ref_id"]] = anns[ref["ann_id"]]
        cat_to_refs.setdefault(ref["category_id"], []).append(ref)
        assert ref["image_id"] in imgs
        for sent in ref["sentences"]:
            sents[sent["sent_id"]] = (sent["sent"], sent["tokens"])
    return {"refs": refs, "anns": anns, "imgs": imgs, "cats": cats, "image_dir": image_dir,
            "ref_to_ann": ref_to_ann, "sents": sents, "img_to_anns": img_to_anns}  # fmt: skip


def get_mask(index: dict, ref: dict) -> tuple[np.ndarray, float]:
    """REFER's getMask: the polygons of the ref's annotation decoded by COCO's mask API."""
    ann = index["ref_to_ann"][ref["ref_id"]]
    image = index["imgs"][ref["image_id"]]
    assert type(ann["segmentation"][0]) is list  # refer.py's test for polygons
    rle = coco_mask.frPyObjects(ann["segmentation"], image["height"], image["width"])
    m = np.sum(coco_mask.decode(rle), axis=2).astype(np.uint8)
    return m, float(sum(coco_mask.area(rle)))


def test_python2_pickle_with_non_ascii_sentences_loads(refcoco: Path) -> None:
    ds = load_dataset(refcoco)
    assert ds.dataset == "refcoco" and not ds.generated and not ds.has_depth
    image = ds.images[391895]
    assert Path(image["path"]) == (
        refcoco / "images/mscoco/images/train2014/COCO_train2014_000000391895.jpg"
    )
    said = {s["sent"] for r in ds.refs for s in r["sentences"]}
    assert {"the café cup", "naïve red cup", "the person in the middle"} <= said
    assert all(isinstance(k, str) for r in ds.refs for k in r)
    assert {s["kind"] for r in ds.refs for s in r["sentences"]} == {None}


def test_refer_root_asks_for_the_split_by_it_lacks_by_name(refcoco: Path) -> None:
    with pytest.raises(GroundingError, match=r"refs\(umd\)\.p.*it has refs\(unc\)\.p"):
        load_dataset(refcoco, "umd", dataset="refcoco")
    with pytest.raises(GroundingError, match="valid: refcoco, refcoco"):
        load_dataset(refcoco, dataset="refclef")


def test_pickle_holding_an_object_is_refused(tmp_path: Path) -> None:
    root = write_refcoco(tmp_path / "data")
    marker = tmp_path / "pwned"

    class Exploit:
        def __reduce__(self) -> tuple:
            return (os.system, (f"touch {marker}",))

    refs = root / "refcoco/refs(unc).p"
    for payload in (
        pickle.dumps([{"ref_id": 0, "x": Exploit()}], protocol=2),
        # Python 2's own spelling: GLOBAL __builtin__.eval, then REDUCE.
        b"\x80\x02c__builtin__\neval\nU\x05'1+1'\x85R.",
    ):
        refs.write_bytes(payload)
        with pytest.raises(GroundingError, match=r"refs\(unc\)\.p is not a plain-data pickle"):
            load_dataset(root)
    assert main(["train", "--data", str(root), "--out", str(tmp_path / "out")]) == 2
    assert not marker.exists() and not (tmp_path / "out").exists()


def test_refcoco_layout_trains_without_nan_and_evaluates_from_the_cli(
    refcoco: Path, trained: tuple[Path, str], capsys: pytest.CaptureFixture
) -> None:
    weights, printed = trained
    assert weights.is_file()
    assert "nan" not in printed and "stage-1 argmin" in printed and "(all)" in printed
    code = main(["eval", "--data", str(refcoco), "--weights", str(weights), "--quiet"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert REFCOCO_TEST_SPLITS in out.splitlines()
    assert "GT proposals" in out and "Segmented proposals" not in out
    assert "Per kind: none" in out
    assert main(["eval", "--data", str(refcoco), "--weights", str(weights), "--json",
                 "--quiet"]) == 0  # fmt: skip
    report = json.loads(capsys.readouterr().out)
    cells = report["prec@1"]
    assert cells["testA|ours/noisy-or|gt"]["total"] == 4  # 2 objects x 2 sentences
    assert cells["testB|ours/noisy-or|gt"]["total"] == 4
    assert all(0.0 <= c["prec"] <= 1.0 for c in cells.values())


def test_segmented_proposals_without_depth_are_refused_in_one_line(
    refcoco: Path, trained: tuple[Path, str], capsys: pytest.CaptureFixture
) -> None:
    code = main(["eval", "--data", str(refcoco), "--weights", str(trained[0]), "--proposals",
                 "segment", "--quiet"])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err
    assert "segmented proposals need depth images" in err and "--proposals gt" in err


def test_rgb_only_frame_grounds_from_given_boxes(refcoco: Path, trained: tuple[Path, str]) -> None:
    ds = load_dataset(refcoco)
    frame = frame_of(ds.images[574769])
    assert frame.depth is None
    boxes = [a["box"] for a in ds.annotations.values() if a["image_id"] == 574769]
    proposals = proposals_from_boxes(frame, boxes)
    assert [list(p.box) for p in proposals] == boxes
    assert all(p.centroid is None and p.extent is None and not p.mask.any() for p in proposals)
    zero = Frame(frame.rgb, np.zeros(frame.rgb.shape[:2], np.float32), frame.K, np.eye(4))
    assert [p.box for p in proposals_from_boxes(zero, boxes)] == [p.box for p in proposals]
    with pytest.raises(GroundingError, match=r"^objects can only be segmented from a depth"):
        propose(frame)
    grounder = Grounder(build_models(trained[0]))
    grounder.load(frame, boxes)
    result = grounder.query("the man in red")
    assert len(result.candidates) == 2
    assert all(c.centroid is None for c in result.candidates)


@pytest.fixture(scope="module")
def generated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("gen") / "set"
    generate_dataset(DatasetConfig(scenes=3, out=out, workers=1, seed=5, min_objects=3,
                                   max_objects=6, progress=False))  # fmt: skip
    return out


def test_generated_set_loads_as_refer_loads_refcoco(generated: Path) -> None:
    index = refer_index(generated, "refcoco", "unc")
    refs = index["refs"]
    assert isinstance(refs, list) and refs and all(type(r) is dict for r in refs)
    assert refs == json.loads((generated / "refcoco/refs.json").read_text())
    assert (generated / "refcoco/refs(unc).p").read_bytes()[:2] == b"\x80\x02"
    assert set(index["cats"].values()) >= {"cup", "bowl"}
    for ref in refs:
        image = index["imgs"][ref["image_id"]]
        ann = index["ref_to_ann"][ref["ref_id"]]
        assert image["file_name"] == f"COCO_train2014_{ref['image_id']:012d}.png"
        assert (index["image_dir"] / image["file_name"]).is_file()
        stem, ext = ref["file_name"].rsplit(".", 1)
        assert f"{stem.rsplit('_', 1)[0]}.{ext}" == image["file_name"]
        assert stem.rsplit("_", 1)[1] == str(ref["ann_id"])
        assert isinstance(ann["area"], float)
        m, area = get_mask(index, ref)
        assert m.shape == (image["height"], image["width"])
        assert abs(area - ann["area"]) <= 0.05 * ann["area"] + 4
        ys, xs = np.nonzero(m)
        x, y, w, h = ann["bbox"]
        assert abs(xs.min() - x) <= 1 and abs(xs.max() + 1 - (x + w)) <= 1
        assert abs(ys.min() - y) <= 1 and abs(ys.max() + 1 - (y + h)) <= 1
    instances = json.loads((generated / "refcoco/instances.json").read_text())
    assert all(c["supercategory"] for c in instances["categories"])


def test_generated_set_keeps_our_fields_depth_and_regions(generated: Path) -> None:
    ds = load_dataset(generated)
    assert ds.generated and ds.has_depth and ds.regions and ds.absent
    for image in ds.images.values():
        assert Path(image["depth_path"]).is_file() and Path(image["ignore_path"]).is_file()
        assert Path(image["depth_path"]).parent == generated / "images/mscoco/depth/train2014"
    assert {s["kind"] for r in ds.refs for s in r["sentences"]} >= {"appearance"}
    assert all("meaning" in s for r in ds.refs for s in r["sentences"])


def test_eval_without_depth_says_so_and_what_test_a_and_b_are(
    generated: Path, trained: tuple[Path, str], capsys: pytest.CaptureFixture
) -> None:
    code = main(["eval", "--data", str(generated), "--weights", str(trained[0]), "--no-depth",
                 "--quiet"])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0, out
    lines = out.splitlines()
    assert "RGB only (depth removed)" in lines[0] and lines[1] == OUR_TEST_SPLITS
    assert "Segmented proposals" not in out
    code = main(["eval", "--data", str(generated), "--weights", str(trained[0]), "--no-depth",
                 "--proposals", "segment", "--quiet"])  # fmt: skip
    assert code == 2 and "--no-depth removes them" in capsys.readouterr().err
