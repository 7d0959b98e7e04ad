"""`refground eval --phrasings heldout`: the split's meanings re-worded by the held-out phrasing
generator (sim/dataset/heldout.py, which no training code imports), grounded, tallied by family.

    probes = heldout_probes(load_dataset("data/eval"), "test")
    print(format_probe_table(evaluate_probes(ds, probes), "Held-out phrasings"))

grounding/ knows nothing of sim/ (DESIGN.md), so the glue lives here: the scene objects are read
back from the data set's instances.json (as the generator saw them), each ref's sentences give
its meanings, and the probes carry only text, truth box and family to grounding.probes.
"""

from __future__ import annotations

import random
from collections import defaultdict
from pathlib import Path

import numpy as np

from app.errors import AppError
from grounding import DEFAULT_WEIGHTS
from grounding.data import Record, RefDataset
from grounding.evaluate import PROPOSAL_SOURCES, FrameSource
from grounding.probes import Probe, ProbeReport, evaluate_probes
from sim.dataset.geometry import Obj, with_view
from sim.dataset.heldout import ABSENT_KINDS, FAMILIES
from sim.dataset.heldout_scene import scene_phrases
from sim.dataset.heldout_support import SUPPORT_ABSENT, SUPPORT_FAMILIES, support_phrases
from sim.dataset.meaning import Meaning

HELDOUT_SEED = 0  # the held-out sentences of an image depend on this, the image id and nothing else
OBJECT_KEYS = ("object_id", "color", "size", "position", "dims", "visible_fraction")


def scene_objects(ds: RefDataset, annotations: list[Record], image: Record) -> list[Obj]:
    """The scene.json objects of one image (with `u` and `depth`), from its annotations."""
    cam = image.get("camera")
    if not cam or any(k not in a for a in annotations for k in OBJECT_KEYS):
        raise AppError(
            f"{ds.root} lacks the object records of a generated set (camera, colour, size, "
            "position); --phrasings heldout needs a set written by `refground data generate`."
        )
    K = np.array([[cam["fx"], 0.0, cam["cx"]], [0.0, cam["fy"], cam["cy"]], [0.0, 0.0, 1.0]])
    objects = [
        {
            "id": int(a["object_id"]),
            "category": ds.categories[int(a["category_id"])],
            "color": a["color"],
            "size": a["size"],
            "position": a["position"],
            "dims": a["dims"],
            "box": a["box"],
            "visible_fraction": a["visible_fraction"],
            **({"rests_on": a["rests_on"]} if "rests_on" in a else {}),
        }
        for a in annotations
    ]
    return with_view(objects, K, np.asarray(cam["T_world_from_camera"], dtype=float))


def annotations_by_image(ds: RefDataset) -> dict[int, list[Record]]:
    """The data set's instances.json annotations, grouped by image id."""
    out: dict[int, list[Record]] = defaultdict(list)
    for ann in ds.annotations.values():
        out[int(ann["image_id"])].append(ann)
    return out


def heldout_probes(ds: RefDataset, split: str, seed: int = HELDOUT_SEED) -> list[Probe]:
    """Held-out sentences for every ref of `split` ("test" = testA + testB, "all" = every
    split): its meanings re-worded, the meanings of the kinds it lacks, and per image the
    absent expressions, each with its truth box (None for the absent ones)."""
    refs = ds.refs if split == "all" else ds.refs_for_split(split)
    if not refs:
        raise AppError(f"{ds.root} has no expressions in split {split!r}.")
    annotations = annotations_by_image(ds)
    meanings: dict[int, dict[int, list[Meaning]]] = defaultdict(lambda: defaultdict(list))
    for ref in refs:
        said = [s.get("meaning") for s in ref["sentences"]]
        if not all(isinstance(m, dict) for m in said):
            raise AppError(
                f"the sentences of {ds.root} carry no meaning; --phrasings heldout needs a set "
                "written by `refground data generate`."
            )
        target = int(ds.annotations[ref["ann_id"]]["object_id"])
        try:
            meanings[int(ref["image_id"])][target] += [Meaning.from_dict(m) for m in said]
        except (TypeError, ValueError) as exc:
            raise AppError(
                f"{ds.root}: ref {ref.get('ref_id')} has a bad meaning ({exc})."
            ) from exc
    probes = []
    for image_id in sorted(meanings):
        objects = scene_objects(ds, annotations[image_id], ds.images[image_id])
        boxes = {o["id"]: tuple(o["box"]) for o in objects}
        rng = random.Random(f"refground-heldout:{seed}:{image_id}")
        eye = ds.images[image_id]["camera"]["T_world_from_camera"]
        at = (float(eye[0][3]), float(eye[1][3]))
        for phrase in scene_phrases(objects, dict(meanings[image_id]), rng, eye=at):
            truth = None if phrase.target_id is None else boxes[phrase.target_id]
            rest = (phrase.family, tuple(boxes[i] for i in phrase.excluded), phrase.read_as)
            probes.append(Probe(image_id, phrase.text, truth, *rest))  # type: ignore[arg-type]
    return probes


def evaluate_heldout(
    ds: RefDataset,
    split: str = "test",
    proposals: tuple[str, ...] = PROPOSAL_SOURCES,
    weights: Path = DEFAULT_WEIGHTS,
    depth: bool = True,
    combine: str | None = None,
    progress: bool = False,
    frames: FrameSource | None = None,
) -> ProbeReport:
    """Ground the held-out sentences of `split` with each proposal source on the images as
    `frames` reads them (default: as stored) and tally them."""
    probes = heldout_probes(ds, split)
    order = (*FAMILIES, *ABSENT_KINDS)
    return evaluate_probes(
        ds, probes, proposals, None, weights, order, depth, combine, progress, frames
    )


def support_probes(ds: RefDataset, seed: int = HELDOUT_SEED) -> list[Probe]:
    """The support sentences (`sim.dataset.heldout_support`) of every image of a set made with
    stacks (`refground eval` makes one: `app.commands.eval.support_data`), with their truth."""
    annotations = annotations_by_image(ds)
    if not any("rests_on" in a for anns in annotations.values() for a in anns):
        raise AppError(f"{ds.root} has no objects resting on others; it was made without stacks.")
    probes = []
    for image_id in sorted(annotations):
        objects = scene_objects(ds, annotations[image_id], ds.images[image_id])
        boxes = {o["id"]: tuple(o["box"]) for o in objects}
        rng = random.Random(f"refground-support:{seed}:{image_id}")
        for phrase in support_phrases(objects, rng):
            truth = None if phrase.target_id is None else boxes[phrase.target_id]
            excluded = tuple(boxes[i] for i in phrase.excluded)
            probes.append(Probe(image_id, phrase.text, truth, phrase.family, excluded))  # type: ignore[arg-type]
    return probes


def evaluate_support(
    ds: RefDataset,
    proposals: tuple[str, ...] = PROPOSAL_SOURCES,
    weights: Path = DEFAULT_WEIGHTS,
    combine: str | None = None,
    progress: bool = False,
) -> ProbeReport:
    """Ground the support sentences of every image of the stacked set `ds` and tally them."""
    order = (*SUPPORT_FAMILIES, *SUPPORT_ABSENT)
    return evaluate_probes(ds, support_probes(ds), proposals, None, weights, order, True, combine,
                           progress)  # fmt: skip
