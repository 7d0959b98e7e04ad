"""sim.dataset: a small generated set is complete, unambiguous, split as RefCOCO, and loads back."""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from app.cli import main
from grounding.data import load_dataset
from sim.dataset import DatasetConfig, Meaning, generate_dataset, resolve
from sim.dataset.coco import DATASET, IMAGE_DIR
from sim.dataset.expressions import ISH, NOUNS, SIZE_WORDS, UNKNOWN_NOUNS, render
from sim.dataset.geometry import with_view
from sim.dataset.meaning import KINDS
from sim.dataset.splits import image_split, scene_seed
from sim.errors import SimError
from sim.objects import CATEGORIES, COLORS

SCENES = 6


def _seed_with_every_split() -> int:
    """The first data-set seed whose SCENES images fall in train, val and test alike."""
    return next(
        s
        for s in range(1000)
        if {image_split(scene_seed(s, i)) for i in range(SCENES)} == {"train", "val", "test"}
    )


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("data") / "set"
    cfg = DatasetConfig(scenes=SCENES, out=out, workers=2, seed=_seed_with_every_split())
    generate_dataset(cfg)
    return out


def _json(root: Path, name: str):
    """A JSON file of the set's `refcoco/` folder (REFER's layout, sim/dataset/coco.py)."""
    return json.loads((root / DATASET / name).read_text())


def _scene_objects(root: Path) -> dict[int, list[dict]]:
    """Per image id, the objects rebuilt from instances.json alone (as the resolver reads them)."""
    instances = _json(root, "instances.json")
    names = {c["id"]: c["name"] for c in instances["categories"]}
    out: dict[int, list[dict]] = {}
    for image in instances["images"]:
        cam = image["camera"]
        K = np.array([[cam["fx"], 0, cam["cx"]], [0, cam["fy"], cam["cy"]], [0, 0, 1]])
        anns = [a for a in instances["annotations"] if a["image_id"] == image["id"]]
        objects = [
            {"id": a["object_id"], "category": names[a["category_id"]], "color": a["color"],
             "size": a["size"], "position": a["position"], "dims": a["dims"],
             "box": [a["bbox"][0], a["bbox"][1], a["bbox"][0] + a["bbox"][2],
                     a["bbox"][1] + a["bbox"][3]],
             "visible_fraction": a["visible_fraction"]}
            for a in anns
        ]  # fmt: skip
        out[image["id"]] = with_view(objects, K, np.array(cam["T_world_from_camera"]))
    return out


def test_layout_has_every_file_the_brief_names(dataset: Path) -> None:
    instances = _json(dataset, "instances.json")
    assert len(instances["images"]) == SCENES
    for image in instances["images"]:
        assert image["file_name"] == f"COCO_train2014_{image['id']:012d}.png"
        assert (dataset / IMAGE_DIR / image["file_name"]).is_file()
        for key in ("depth_file", "ignore_file"):
            assert (dataset / image[key]).is_file()
        assert set(image["camera"]) >= {
            "fx",
            "fy",
            "cx",
            "cy",
            "depth_scale",
            "T_world_from_camera",
        }
    for name in ("refs.json", "regions.json", "absent.json"):
        assert _json(dataset, name)
    assert not list(dataset.parent.glob(".set.*")), "the temporary folder was left behind"


def test_no_expression_is_ambiguous_when_read_back(dataset: Path) -> None:
    objects = _scene_objects(dataset)
    refs = _json(dataset, "refs.json")
    assert refs
    for ref in refs:
        target = ref["ann_id"] % 100
        for s in ref["sentences"]:
            found = resolve(Meaning.from_dict(s["meaning"]), objects[ref["image_id"]])
            assert found == [target], s["raw"]


def _named(tokens: list[str]) -> tuple[str | None, str | None]:
    """(category, colour) a sentence's words name, read with the synonym table alone."""
    text = " ".join(tokens)
    category = next(
        (c for c, names in NOUNS.items() for n in names if f" {n} " in f" {text} "), None
    )
    said = set(tokens) | {k for k, v in ISH.items() if v in tokens}
    color = next((c for c in COLORS if c in said or (c == "gray" and "grey" in said)), None)
    return category, color


def test_appearance_expressions_fit_one_visible_object_by_words_alone(dataset: Path) -> None:
    objects = _scene_objects(dataset)
    sizes = {w: size for size, words in SIZE_WORDS.items() for w in words}
    checked = 0
    for ref in _json(dataset, "refs.json"):
        for s in ref["sentences"]:
            if s["kind"] != "appearance":
                continue
            category, color = _named(s["tokens"])
            size = next((sizes[t] for t in s["tokens"] if t in sizes), None)
            fits = [
                o["id"]
                for o in objects[ref["image_id"]]
                if category in (None, o["category"])
                and color in (None, o["color"])
                and (size is None or o["size"] in (size, "medium"))
            ]
            assert fits == [ref["ann_id"] % 100], s["raw"]
            checked += 1
    assert checked > 0


def test_leftmost_and_rightmost_pick_the_extreme_object_of_their_kind(dataset: Path) -> None:
    objects = _scene_objects(dataset)
    checked = 0
    for ref in _json(dataset, "refs.json"):
        for s in ref["sentences"]:
            side = {"leftmost": min, "rightmost": max}.get(s["meaning"].get("extreme", ""))
            if side is None:
                continue
            category, color = _named(s["tokens"])
            size = s["meaning"].get("size")
            group = [
                o
                for o in objects[ref["image_id"]]
                if category in (None, o["category"])
                and color in (None, o["color"])
                and (size is None or o["size"] in (size, "medium"))
            ]
            assert side(group, key=lambda o: o["u"])["id"] == ref["ann_id"] % 100, s["raw"]
            checked += 1
    assert checked > 0


def test_every_ref_has_at_least_three_expressions_and_all_kinds_occur(dataset: Path) -> None:
    refs = _json(dataset, "refs.json")
    kinds = set()
    for ref in refs:
        assert len(ref["sentences"]) >= 3
        assert ref["sent_ids"] == [s["sent_id"] for s in ref["sentences"]]
        assert len({s["sent"] for s in ref["sentences"]}) == len(ref["sentences"])
        kinds |= {s["kind"] for s in ref["sentences"]}
    assert kinds == set(KINDS)


def test_relational_refs_name_their_landmarks(dataset: Path) -> None:
    for ref in _json(dataset, "refs.json"):
        has_relation = any(s["meaning"].get("landmark") for s in ref["sentences"])
        assert bool(ref["landmark_ann_ids"]) == has_relation
        assert ref["ann_id"] not in ref["landmark_ann_ids"]


def test_test_refs_are_split_into_appearance_and_spatial_halves(dataset: Path) -> None:
    instances = _json(dataset, "instances.json")
    splits = {image["id"]: image["split"] for image in instances["images"]}
    assert set(splits.values()) == {"train", "val", "test"}
    anns = {a["id"]: a for a in instances["annotations"]}
    for ref in _json(dataset, "refs.json"):
        image_split_name = splits[ref["image_id"]]
        if image_split_name != "test":
            assert ref["split"] == image_split_name
            continue
        target = anns[ref["ann_id"]]
        twins = [
            a
            for a in instances["annotations"]
            if a["image_id"] == ref["image_id"]
            and (a["category_id"], a["color"]) == (target["category_id"], target["color"])
        ]
        assert ref["split"] == ("testA" if len(twins) == 1 else "testB")


def test_absent_expressions_name_nothing_in_their_image(dataset: Path) -> None:
    objects = _scene_objects(dataset)
    kinds = set()
    for entry in _json(dataset, "absent.json"):
        assert entry["sentences"] and len(entry["meanings"]) == len(entry["sentences"])
        for sentence, meaning in zip(entry["sentences"], entry["meanings"], strict=True):
            if meaning is None:
                assert any(noun in sentence for noun in UNKNOWN_NOUNS), sentence
                kinds.add("unknown")
                continue
            m = Meaning.from_dict(meaning)
            assert resolve(m, objects[entry["image_id"]]) == [], sentence
            named = [m.category, *(lm.category for lm in m.landmarks)]
            assert all(c in CATEGORIES for c in named), sentence
            kinds.add(m.kind)
    assert kinds >= {"unknown", "appearance", "relation"}


def test_regions_describe_appearance_most_specific_first(dataset: Path) -> None:
    anns = {a["id"]: a for a in _json(dataset, "instances.json")["annotations"]}
    regions = _json(dataset, "regions.json")
    assert regions
    for region in regions:
        ann = anns[region["ann_id"]]
        first = region["descriptions"][0]
        assert (
            ann["color"] in first and first.split()[-1] in NOUNS[CATEGORIES[ann["category_id"] - 1]]
        )
        assert len(region["descriptions"]) >= 2


def test_images_show_the_arm_and_mask_it(dataset: Path) -> None:
    for image in _json(dataset, "instances.json")["images"]:
        ignore = np.asarray(Image.open(dataset / image["ignore_file"]))
        assert ignore.any()


def test_loader_reads_the_generated_set_back(dataset: Path) -> None:
    ds = load_dataset(dataset)
    refs = _json(dataset, "refs.json")
    assert len(ds.images) == SCENES and len(ds.refs) == len(refs)
    ann = next(iter(ds.annotations.values()))
    x, y, w, h = ann["bbox"]
    assert ann["box"] == [x, y, x + w, y + h]
    test = ds.refs_for_split("test")
    assert len(test) == len(ds.refs_for_split("testA")) + len(ds.refs_for_split("testB")) > 0
    assert {s["kind"] for r in ds.refs for s in r["sentences"]} >= {"appearance", "relation"}


def test_same_set_whatever_the_number_of_workers(tmp_path: Path) -> None:
    one = generate_dataset(DatasetConfig(scenes=3, out=tmp_path / "w1", workers=1, seed=5))
    two = generate_dataset(DatasetConfig(scenes=3, out=tmp_path / "w2", workers=2, seed=5))
    for name in ("refcoco/instances.json", "refcoco/refs.json", "refcoco/refs(unc).p",
                 "refcoco/regions.json", "refcoco/absent.json",
                 f"{IMAGE_DIR}/COCO_train2014_000000000003.png",
                 "images/mscoco/depth/train2014/COCO_train2014_000000000002.png"):  # fmt: skip
        assert (one.out / name).read_bytes() == (two.out / name).read_bytes(), name


def test_render_varies_words_for_one_meaning() -> None:
    m = Meaning(category="cup", color="red", relation="left_of", landmark=Meaning(category="bowl"))
    texts = {render(m, random.Random(i)) for i in range(40)}
    assert len(texts) >= 5
    assert any("glass" in t or "tumbler" in t for t in texts)
    assert all("bowl" in t for t in texts)


def _obj(i: int, u: float, y: float, depth: float = 1.0, **kw) -> dict:
    base = {"id": i, "category": "cup", "color": "red", "size": "medium",
            "position": [0.3, y, 0.04], "dims": [0.07, 0.07, 0.09],
            "box": [u - 20, 200, u + 20, 250], "visible_fraction": 1.0, "u": u,
            "depth": depth}  # fmt: skip
    return {**base, **kw}


def test_left_of_needs_a_clear_gap() -> None:
    bowl = _obj(3, 300, 0.0, category="bowl")
    clear = [_obj(1, 200, -0.1), bowl]
    touching = [_obj(1, 270, -0.04), bowl]
    m = Meaning(category="cup", relation="left_of", landmark=Meaning(category="bowl"))
    assert resolve(m, clear) == [1]
    assert resolve(m, touching) == []


def test_on_your_left_means_image_right() -> None:
    objects = [_obj(1, 150, -0.2), _obj(2, 500, 0.2)]
    assert resolve(Meaning(category="cup", robot_side="left"), objects) == [2]
    assert resolve(Meaning(category="cup", robot_side="right"), objects) == [1]


def test_ordinals_count_from_the_named_side_and_refuse_near_ties() -> None:
    objects = [_obj(1, 100, -0.2), _obj(2, 300, 0.0), _obj(3, 500, 0.2)]
    assert resolve(Meaning(category="cup", ordinal=2, side="left"), objects) == [2]
    assert resolve(Meaning(category="cup", ordinal=1, side="right"), objects) == [3]
    tied = [_obj(1, 100, -0.2), _obj(2, 300, 0.0), _obj(3, 310, 0.01)]
    assert resolve(Meaning(category="cup", ordinal=2, side="left"), tied) == [2, 3]


def test_a_medium_object_makes_small_ambiguous() -> None:
    objects = [_obj(1, 100, -0.2, size="small"), _obj(2, 300, 0.0, size="medium")]
    assert resolve(Meaning(category="cup", size="small"), objects) == [1, 2]
    objects[1]["size"] = "large"
    assert resolve(Meaning(category="cup", size="small"), objects) == [1]


def test_behind_needs_depth_and_being_in_line() -> None:
    bowl = _obj(3, 300, 0.0, depth=0.9, category="bowl")
    m = Meaning(category="cup", relation="behind", landmark=Meaning(category="bowl"))
    assert resolve(m, [_obj(1, 305, 0.0, depth=1.05), bowl]) == [1]
    assert resolve(m, [_obj(1, 420, 0.15, depth=1.05), bowl]) == []
    assert resolve(m, [_obj(1, 305, 0.0, depth=0.93), bowl]) == []


def test_existing_folder_is_refused_and_left_alone(tmp_path: Path) -> None:
    (tmp_path / "keep.txt").write_text("mine")
    with pytest.raises(SimError, match="not an empty folder"):
        generate_dataset(DatasetConfig(scenes=1, out=tmp_path, workers=1))
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]


@pytest.mark.parametrize(
    "kwargs", [{"scenes": 0}, {"workers": 0}, {"seed": -1}, {"min_objects": 9, "max_objects": 3}]
)
def test_bad_config_says_what_is_valid(kwargs: dict) -> None:
    with pytest.raises(SimError):
        DatasetConfig(**kwargs)


def test_cli_reports_bad_input_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["data", "generate", "--scenes", "0", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("refground: error:") and "\n" not in err
    assert not (tmp_path / "x").exists()
