"""Referring-expression data sets in RefCOCO's layout: ours (`refs.json`) and RefCOCO's own.

Ours (written by `refground data generate`): `instances.json`, `refs.json`, `regions.json`,
`absent.json`, `images/`, `depth/`, `ignore/`. RefCOCO (`lichengunc/refer`, reference/grounding.md
§2): `refs(unc).p` (a pickle of plain dicts) and COCO's `instances.json`, images under `images/`.
Everything is checked before anything is returned, so bad input never loads half-way.

    >>> ds = load_dataset("data/refground")
    >>> ds.refs_for_split("testB")[0]["sentences"][0]["sent"]
"""

from __future__ import annotations

import json
import pickle
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from PIL import Image

from grounding.errors import GroundingError

Record = dict[str, Any]
SPLITS = ("train", "val", "test", "testA", "testB", "testC")


@dataclass
class RefDataset:
    """A loaded data set; images and annotations by id, boxes both COCO `bbox` and XYXY `box`.

    images: id -> record with `path` (and, for ours, `depth_path`, `ignore_path`) as strings;
    annotations: id -> record with `bbox` [x, y, w, h] and `box` [x1, y1, x2, y2], pixels;
    refs: RefCOCO ref dicts, each sentence with `sent`, `tokens`, `raw`, `sent_id`, `kind`
    (None for RefCOCO); regions / absent: our region descriptions and absent expressions.
    """

    root: Path
    images: dict[int, Record]
    annotations: dict[int, Record]
    categories: dict[int, str]
    refs: list[Record]
    regions: list[Record] = field(default_factory=list)
    absent: list[Record] = field(default_factory=list)

    def refs_for_split(self, name: str) -> list[Record]:
        """Refs of split `name`; "test" matches all test splits, "testA" also testAB (refer.py)."""
        if name not in SPLITS:
            raise GroundingError(f"unknown split {name!r}; valid: {', '.join(SPLITS)}.")
        if name == "test":
            return [r for r in self.refs if r["split"].startswith("test")]
        if name.startswith("test"):
            return [
                r for r in self.refs if r["split"].startswith("test") and name[-1] in r["split"]
            ]
        return [r for r in self.refs if r["split"] == name]


class _PlainUnpickler(pickle.Unpickler):
    """Loads only what pickle builds without importing: dicts, lists, tuples, strings, numbers."""

    def find_class(self, module: str, name: str) -> Any:
        raise pickle.UnpicklingError(f"it asks for {module}.{name}, and only plain data may load")


def read_plain_pickle(path: Path) -> Any:
    """Unpickle `path` refusing every class and function (RefCOCO's refs pickles are plain data)."""
    if not path.is_file():
        raise GroundingError(f"{path} is missing.")
    try:
        with path.open("rb") as f:
            return _PlainUnpickler(f, encoding="utf-8", errors="replace").load()
    except Exception as exc:  # untrusted bytes can fail in many ways; every one means a bad file
        raise GroundingError(f"{path} is not a plain-data pickle of refs ({exc}).") from exc


def _read_json(path: Path, default: Any = None) -> Any:
    if not path.is_file():
        if default is not None:
            return default
        raise GroundingError(f"{path} is missing.")
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise GroundingError(f"{path} is not valid JSON ({exc}).") from exc


def _read_list(path: Path) -> list[Record]:
    """A JSON list of dicts; an absent file reads as empty (older sets lack it)."""
    data = _read_json(path, default=[])
    if not isinstance(data, list) or not all(isinstance(r, dict) for r in data):
        raise GroundingError(f"{path} must hold a list of objects.")
    return data


def _check_image(path: Path, size: tuple[int, int] | None, source: Path) -> None:
    """Raise unless `path` is a readable image of `size` (width, height) when given."""
    if not path.is_file():
        raise GroundingError(f"{path} is missing (listed in {source}).")
    try:
        with Image.open(path) as im:
            found = im.size
            im.verify()
    except Exception as exc:  # PIL raises many types for a damaged file
        raise GroundingError(f"{path} is not a readable image ({exc}).") from exc
    if size is not None and found != size:
        raise GroundingError(f"{path} is {found[0]}x{found[1]}, {source} says {size[0]}x{size[1]}.")


def _instances(path: Path, image_dir: Path, root: Path) -> tuple[dict, dict, dict]:
    data = _read_json(path)
    try:
        categories = {int(c["id"]): str(c["name"]) for c in data["categories"]}
        images = {}
        for rec in data["images"]:
            image = dict(rec, path=str(image_dir / rec["file_name"]))
            for key in ("depth_file", "ignore_file"):
                if key in rec:
                    image[key.replace("_file", "_path")] = str(root / rec[key])
            images[int(rec["id"])] = image
        annotations = {}
        for rec in data["annotations"]:
            x, y, w, h = (float(v) for v in rec["bbox"])
            annotations[int(rec["id"])] = dict(rec, box=[x, y, x + w, y + h])
    except (KeyError, TypeError, ValueError) as exc:
        raise GroundingError(
            f"{path} is not a COCO-style instances file ({exc!r} missing or bad)."
        ) from exc
    for ann_id, ann in annotations.items():
        if ann["image_id"] not in images:
            raise GroundingError(
                f"{path}: annotation {ann_id} points at image {ann['image_id']}, "
                "which is not among its images."
            )
    return images, annotations, categories


def _normalise_refs(refs: Any, path: Path, images: dict, annotations: dict) -> list[Record]:
    if not isinstance(refs, list) or not all(isinstance(r, dict) for r in refs):
        raise GroundingError(f"{path} must hold a list of ref dicts.")
    out = []
    for ref in refs:
        try:
            ann_id, image_id, split = ref["ann_id"], ref["image_id"], str(ref["split"])
            sentences = [
                dict(
                    s,
                    sent=s.get("sent", s.get("raw")),
                    tokens=list(s.get("tokens", [])),
                    kind=s.get("kind"),
                )
                for s in ref["sentences"]
            ]
        except (KeyError, TypeError, AttributeError) as exc:
            raise GroundingError(f"{path}: ref {ref.get('ref_id')} lacks {exc}.") from exc
        if ann_id not in annotations or image_id not in images:
            raise GroundingError(
                f"{path}: ref {ref.get('ref_id')} points at annotation {ann_id} "
                f"/ image {image_id}, which instances.json lacks."
            )
        out.append(
            dict(
                ref,
                split=split,
                sentences=sentences,
                landmark_ann_ids=list(ref.get("landmark_ann_ids", [])),
            )
        )
    return out


def load_dataset(
    root: str | Path, split_by: str = "unc", image_dir: str | Path | None = None
) -> RefDataset:
    """Load ours (`root/refs.json`) or RefCOCO (`root/refs(<split_by>).p`), checking every file.

    Image files are `image_dir / file_name`; `image_dir` defaults to `root` for ours (file names
    start with `images/`) and to `root/images` for RefCOCO.
    """
    root = Path(root)
    if not root.is_dir():
        raise GroundingError(f"data set folder {root} does not exist.")
    ours = (root / "refs.json").is_file()
    refs_path = root / "refs.json" if ours else root / f"refs({split_by}).p"
    if not ours and not refs_path.is_file():
        raise GroundingError(
            f"{root} holds neither refs.json (ours) nor {refs_path.name} (RefCOCO)."
        )
    instances = root / "instances.json"
    folder = Path(image_dir) if image_dir is not None else (root if ours else root / "images")
    images, annotations, categories = _instances(instances, folder, root)
    raw_refs = _read_json(refs_path) if ours else read_plain_pickle(refs_path)
    refs = _normalise_refs(raw_refs, refs_path, images, annotations)
    regions = _read_list(root / "regions.json") if ours else []
    absent = _read_list(root / "absent.json") if ours else []
    for image in images.values():
        size = (int(image["width"]), int(image["height"])) if "width" in image else None
        for key in ("path", "depth_path", "ignore_path"):
            if key in image:
                _check_image(Path(image[key]), size, instances)
    return RefDataset(root, images, annotations, categories, refs, regions, absent)
