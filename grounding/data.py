"""Referring-expression data sets in RefCOCO's layout: ours (`refs.json`) and RefCOCO's own.

Two layouts load, each with our refs (`refs.json`, sentences with `kind` and `meaning`, beside
`regions.json` and `absent.json`) or RefCOCO's (`refs(<split by>).p`, a pickle of plain dicts):
- a REFER data root, as `lichengunc/refer`'s refer.py reads it (reference/grounding.md §2):
  `ROOT/<dataset>/refs(<split by>).p`, `ROOT/<dataset>/instances.json`, images in
  `ROOT/images/mscoco/images/train2014/` by `file_name`. `refground data generate` writes this.
- a flat folder: `instances.json` and the refs side by side, images under `images/` (our older
  sets name them `images/...` relative to the folder itself).
Our depth and robot masks (`depth_file`, `ignore_file`) are named relative to the root.
Everything is checked before anything is returned, so bad input never loads half-way.

    >>> ds = load_dataset("data/refground")                        # refcoco, unc
    >>> ds = load_dataset("data/refer", dataset="refcocog", split_by="umd")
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
# The data sets refer.py serves from COCO's train2014 images, and the ways their refs are split.
DATASETS = ("refcoco", "refcoco+", "refcocog")
SPLIT_BYS = ("unc", "google", "umd")
REFER_IMAGES = Path("images/mscoco/images/train2014")  # refer.py's IMAGE_DIR for DATASETS


@dataclass
class RefDataset:
    """A loaded data set; images and annotations by id, boxes both COCO `bbox` and XYXY `box`.

    images: id -> record with `path` (and, for ours, `depth_path`, `ignore_path`) as strings;
    annotations: id -> record with `bbox` [x, y, w, h] and `box` [x1, y1, x2, y2], pixels;
    refs: RefCOCO ref dicts, each sentence with `sent`, `tokens`, `raw`, `sent_id`, `kind`
    (None for RefCOCO); regions / absent: our region descriptions and absent expressions;
    generated: whether the refs are ours (`refs.json`, from `refground data generate`);
    dataset: the REFER data set name it was loaded as.
    """

    root: Path
    images: dict[int, Record]
    annotations: dict[int, Record]
    categories: dict[int, str]
    refs: list[Record]
    regions: list[Record] = field(default_factory=list)
    absent: list[Record] = field(default_factory=list)
    generated: bool = False
    dataset: str = DATASETS[0]

    @property
    def has_depth(self) -> bool:
        """Whether every image has a depth image (ours do; RefCOCO's photographs do not)."""
        return bool(self.images) and all("depth_path" in i for i in self.images.values())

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


def _text(data: Any) -> Any:
    """`data` with every bytes value (a Python 2 `str`) as text: UTF-8 where it decodes,
    else Latin-1, which decodes any bytes."""
    if isinstance(data, bytes):
        try:
            return data.decode("utf-8")
        except UnicodeDecodeError:
            return data.decode("latin-1")
    if isinstance(data, dict):
        return {_text(k): _text(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return type(data)(_text(v) for v in data)
    return data


def read_plain_pickle(path: Path) -> Any:
    """Unpickle `path` refusing every class and function (RefCOCO's refs pickles are plain data).

    RefCOCO's pickles come from Python 2, whose byte strings are read as bytes and then decoded
    (`_text`), so non-ASCII sentences load whatever their encoding."""
    if not path.is_file():
        raise GroundingError(f"{path} is missing.")
    try:
        with path.open("rb") as f:
            return _text(_PlainUnpickler(f, encoding="bytes").load())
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
    """Images (with `path`, and `depth_path` / `ignore_path` relative to `root`), annotations
    (with `box`) and category names of a COCO instances file."""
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


@dataclass(frozen=True)
class _Layout:
    """Where a data set's files are: its refs, instances.json, the folder image `file_name`s
    are relative to, and the root the depth / mask files and (ours) regions are found from."""

    refs: Path
    instances: Path
    images: Path
    root: Path

    @property
    def ours(self) -> bool:
        return self.refs.name == "refs.json"


def _layout(root: Path, dataset: str, split_by: str) -> _Layout:
    """The layout of `root`: a REFER data root when it holds `<dataset>/`, else a flat folder."""
    if dataset not in DATASETS:
        raise GroundingError(f"unknown data set {dataset!r}; valid: {', '.join(DATASETS)}.")
    if split_by not in SPLIT_BYS:
        raise GroundingError(f"unknown split-by {split_by!r}; valid: {', '.join(SPLIT_BYS)}.")
    refer = (root / dataset).is_dir()
    folder = root / dataset if refer else root
    pickled = folder / f"refs({split_by}).p"
    ours = folder / "refs.json"
    refs = ours if split_by == "unc" and ours.is_file() else pickled
    if not refs.is_file():
        found = sorted(p.name for p in folder.glob("refs*") if p.is_file())
        where = (
            f"{folder} (REFER data root {root}, data set {dataset})"
            if refer
            else f"{root}, which has no {dataset}/ folder either,"
        )
        raise GroundingError(
            f"{where} holds neither refs.json (ours) nor {pickled.name} (RefCOCO); "
            + (f"it has {', '.join(found)}." if found else "it has no refs file.")
        )
    # Our flat sets name images `images/...` relative to the folder; a flat RefCOCO copy keeps
    # REFER's bare names in `images/`.
    flat = root if refs == ours else root / "images"
    images = root / REFER_IMAGES if refer else flat
    return _Layout(refs, folder / "instances.json", images, root)


def load_dataset(
    root: str | Path,
    split_by: str = "unc",
    image_dir: str | Path | None = None,
    dataset: str = DATASETS[0],
) -> RefDataset:
    """Load a REFER data root (`root/<dataset>/`) or a flat folder, ours (`refs.json`, used for
    the unc split) or RefCOCO's (`refs(<split_by>).p`), checking every file.

    Image files are `image_dir / file_name`; `image_dir` defaults to REFER's
    `root/images/mscoco/images/train2014` for a data root, and for a flat folder to `root`
    for ours (file names start with `images/`) and `root/images` for RefCOCO.
    """
    root = Path(root)
    if not root.is_dir():
        raise GroundingError(f"data set folder {root} does not exist.")
    layout = _layout(root, dataset, split_by)
    folder = Path(image_dir) if image_dir is not None else layout.images
    images, annotations, categories = _instances(layout.instances, folder, layout.root)
    raw_refs = _read_json(layout.refs) if layout.ours else read_plain_pickle(layout.refs)
    refs = _normalise_refs(raw_refs, layout.refs, images, annotations)
    extras = layout.instances.parent
    regions = _read_list(extras / "regions.json") if layout.ours else []
    absent = _read_list(extras / "absent.json") if layout.ours else []
    for image in images.values():
        size = (int(image["width"]), int(image["height"])) if "width" in image else None
        for key in ("path", "depth_path", "ignore_path"):
            if key in image:
                _check_image(Path(image[key]), size, layout.instances)
    return RefDataset(
        root, images, annotations, categories, refs, regions, absent, layout.ours, dataset
    )
