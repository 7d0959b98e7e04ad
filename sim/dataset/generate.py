"""`refground data generate`: many rendered scenes and their expressions, in RefCOCO's layout.

    generate_dataset(DatasetConfig(scenes=2000, out=Path("data/refground"), workers=2))

The set is a REFER data root (sim/dataset/coco.py): `REFER(out, "refcoco", "unc")` loads it.

    out/refcoco/refs(unc).p        the refs, a protocol-2 pickle of plain dicts (REFER reads it)
    out/refcoco/refs.json          the same refs as JSON; sentences carry `kind` and `meaning`
    out/refcoco/instances.json     COCO images (with `camera`), annotations (polygons), categories
    out/refcoco/regions.json       region descriptions (stage 1), absent.json (nothing fits)
    out/images/mscoco/images/train2014/COCO_train2014_<12-digit id>.png, and beside it
    out/images/mscoco/depth/train2014/ (16-bit mm) and out/images/mscoco/ignore/train2014/

Scenes are made in worker processes (each with its own pybullet clients) and merged in scene
order; the set is built in a temporary folder beside `out` and renamed into place at the end.
"""

from __future__ import annotations

import json
import multiprocessing
import pickle
import shutil
import tempfile
import time
from collections import Counter
from collections.abc import Generator
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from sim.dataset.coco import (
    DATASET,
    DEPTH_DIR,
    IGNORE_DIR,
    IMAGE_DIR,
    PICKLE_PROTOCOL,
    REFS_PICKLE,
    SUPERCATEGORY,
    ref_name,
)
from sim.dataset.expressions import tokenize
from sim.dataset.scenes import SceneJob, make_scene
from sim.dataset.splits import object_count, scene_seed
from sim.dataset.stacked import STACKS
from sim.errors import SimError
from sim.objects import CATEGORIES
from sim.scene import MAX_OBJECTS

ANN_IDS_PER_IMAGE = 100  # annotation id = image id * 100 + scene object id (at most 30)


@dataclass(frozen=True)
class DatasetConfig:
    """scenes: how many images; out: the folder to create; workers: processes; seed: the set's
    seed (scene i uses a seed derived from it and i); objects per scene vary in min..max; stacks:
    objects set in or on others per scene at most (`sim.dataset.stacked`, for evaluating support
    relations; 0, the default, lays every scene out as always); stacked_every: with N > 0, every
    Nth scene (indices N-1, 2N-1, ...) has up to `sim.dataset.stacked.STACKS` such objects, the
    others none (training data with stacks among ordinary scenes; `stacks` wins where set)."""

    scenes: int = 2000
    out: Path = Path("data/refground")
    workers: int = 2
    seed: int = 0
    min_objects: int = 3
    max_objects: int = 14
    progress: bool = True
    stacks: int = 0
    stacked_every: int = 0

    def __post_init__(self) -> None:
        for name in (
            "scenes",
            "workers",
            "seed",
            "min_objects",
            "max_objects",
            "stacks",
            "stacked_every",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise SimError(f"{name} must be an integer, got {value!r}.")
        if self.scenes < 1 or self.workers < 1:
            raise SimError(
                f"scenes and workers must be at least 1, got {self.scenes}, {self.workers}."
            )
        if self.seed < 0 or self.stacks < 0 or self.stacked_every < 0:
            raise SimError(
                "seed, stacks and stacked_every must be non-negative integers, got "
                f"{self.seed}, {self.stacks}, {self.stacked_every}."
            )
        if not 1 <= self.min_objects <= self.max_objects <= MAX_OBJECTS:
            raise SimError(
                f"objects per scene must satisfy 1 <= min <= max <= {MAX_OBJECTS}, "
                f"got {self.min_objects}..{self.max_objects}."
            )

    def stacks_of(self, index: int) -> int:
        """Objects set in or on others at most in scene `index`."""
        every = self.stacked_every
        if self.stacks or not every:
            return self.stacks
        return STACKS if index % every == every - 1 else 0


@dataclass
class DatasetSummary:
    """What was written: counts per split and per expression kind, and the time it took (s)."""

    out: Path
    images: Counter = field(default_factory=Counter)
    refs: Counter = field(default_factory=Counter)
    sentences: Counter = field(default_factory=Counter)
    absent: int = 0
    seconds: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "out": str(self.out),
            "images": dict(self.images),
            "refs": dict(self.refs),
            "sentences": dict(self.sentences),
            "absent": self.absent,
            "seconds": round(self.seconds, 1),
        }


def _jobs(cfg: DatasetConfig, folder: Path) -> list[SceneJob]:
    return [
        SceneJob(
            i,
            scene_seed(cfg.seed, i),
            object_count(cfg.seed, i, cfg.min_objects, cfg.max_objects),
            folder,
            cfg.stacks_of(i),
        )
        for i in range(cfg.scenes)
    ]


def _scenes(cfg: DatasetConfig, jobs: list[SceneJob]) -> Generator[dict[str, Any], None, None]:
    """Scene payloads in job order, made by cfg.workers processes (in-process for one)."""
    bar = tqdm(total=len(jobs), desc="scenes", unit="scene", disable=not cfg.progress)
    with bar:
        if cfg.workers == 1:
            for job in jobs:
                yield make_scene(job)
                bar.update()
            return
        with multiprocessing.get_context("spawn").Pool(min(cfg.workers, len(jobs))) as pool:
            for payload in pool.imap(make_scene, jobs, chunksize=2):
                yield payload
                bar.update()


class _Merger:
    """Numbers annotations, refs and sentences across scenes and builds the JSON files."""

    def __init__(self) -> None:
        self.images: list[dict] = []
        self.annotations: list[dict] = []
        self.refs: list[dict] = []
        self.regions: list[dict] = []
        self.absent: list[dict] = []
        self.sent_id = 0

    def add(self, scene: dict[str, Any], summary: DatasetSummary) -> None:
        image = scene["image"]
        image_id = image["id"]

        def ann_id(object_id: int) -> int:
            return image_id * ANN_IDS_PER_IMAGE + object_id

        self.images.append(image)
        summary.images[image["split"]] += 1
        for o in scene["objects"]:
            x1, y1, x2, y2 = o["box"]
            self.annotations.append(
                {
                    "id": ann_id(o["id"]),
                    "image_id": image_id,
                    "object_id": o["id"],
                    "category_id": CATEGORIES.index(o["category"]) + 1,
                    "bbox": [x1, y1, x2 - x1, y2 - y1],
                    "segmentation": o["segmentation"],
                    "area": float(o["area"]),
                    "iscrowd": 0,
                    "color": o["color"],
                    "size": o["size"],
                    "position": o["position"],
                    "dims": o["dims"],
                    "visible_fraction": o["visible_fraction"],
                    **({"rests_on": o["rests_on"]} if "rests_on" in o else {}),
                }
            )
        categories = {o["id"]: CATEGORIES.index(o["category"]) + 1 for o in scene["objects"]}
        for referral in scene["referrals"]:
            sentences = []
            for s in referral["sentences"]:
                tokens = tokenize(s["text"])
                sentences.append(
                    {
                        "raw": s["text"],
                        "sent": " ".join(tokens),
                        "tokens": tokens,
                        "sent_id": self.sent_id,
                        "kind": s["kind"],
                        "meaning": s["meaning"],
                    }
                )
                self.sent_id += 1
                summary.sentences[s["kind"]] += 1
            landmarks = sorted(
                {
                    i
                    for s in referral["sentences"]
                    for i in (s["landmark"], s.get("landmark2"))
                    if i is not None
                }
            )
            self.refs.append(
                {
                    "ref_id": len(self.refs),
                    "ann_id": ann_id(referral["target"]),
                    "image_id": image_id,
                    "split": referral["split"],
                    "category_id": categories[referral["target"]],
                    "file_name": ref_name(image_id, ann_id(referral["target"])),
                    "sent_ids": [s["sent_id"] for s in sentences],
                    "sentences": sentences,
                    "landmark_ann_ids": [ann_id(i) for i in landmarks],
                }
            )
            summary.refs[referral["split"]] += 1
        self.regions += [
            {"ann_id": ann_id(r["id"]), "image_id": image_id, "descriptions": r["descriptions"]}
            for r in scene["regions"]
        ]
        self.absent.append(
            {
                "image_id": image_id,
                "split": image["split"],
                "sentences": scene["absent"],
                "meanings": scene["absent_meanings"],
            }
        )
        summary.absent += len(scene["absent"])

    def write(self, folder: Path) -> None:
        """The JSON files and the refs pickle into `folder` (the data set's `refcoco/`)."""
        categories = [
            {"id": i + 1, "name": name, "supercategory": SUPERCATEGORY.get(name, "object")}
            for i, name in enumerate(CATEGORIES)
        ]
        files = {
            "instances.json": {
                "images": self.images,
                "annotations": self.annotations,
                "categories": categories,
            },
            "refs.json": self.refs,
            "regions.json": self.regions,
            "absent.json": self.absent,
        }
        for name, data in files.items():
            (folder / name).write_text(json.dumps(data, separators=(",", ":")))
        # The pickle holds refs.json read back: the same data, and the same bytes whatever the
        # workers (pickle shares repeated objects, and which strings are one object depends on
        # the process that made them; json.loads shares by text alone).
        refs = json.loads((folder / "refs.json").read_text())
        with (folder / REFS_PICKLE).open("wb") as f:
            pickle.dump(refs, f, protocol=PICKLE_PROTOCOL)


def generate_dataset(cfg: DatasetConfig) -> DatasetSummary:
    """Render cfg.scenes scenes and write the data set to cfg.out (which must not hold files)."""
    out = Path(cfg.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise SimError(f"{out} already exists and is not an empty folder; name a new one.")
    out.parent.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    summary = DatasetSummary(out)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        for sub in (DATASET, IMAGE_DIR, DEPTH_DIR, IGNORE_DIR):
            (tmp / sub).mkdir(parents=True)
        merger = _Merger()
        with closing(_scenes(cfg, _jobs(cfg, tmp))) as scenes:  # stops the workers on error
            for scene in scenes:
                merger.add(scene, summary)
        merger.write(tmp / DATASET)
        if out.exists():
            out.rmdir()
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    summary.seconds = time.perf_counter() - start
    return summary
