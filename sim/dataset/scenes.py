"""One data-set scene, as a worker process makes it: render, write its images, describe its objects.

The result is plain data with scene-local ids; the parent process numbers annotations, refs and
sentences in scene order, so the set does not depend on how many workers there are.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from sim.camera import RenderedFrame, render, scene_record, unoccluded_pixels
from sim.dataset.coco import DEPTH_DIR, IGNORE_DIR, IMAGE_DIR, image_name, mask_polygons
from sim.dataset.describe import MIN_VISIBLE, describe_scene
from sim.dataset.expressions import absent_sentences, region_descriptions
from sim.dataset.geometry import Obj, with_view
from sim.dataset.splits import image_split, ref_split
from sim.dataset.stacked import stacked_world, with_support
from sim.objects import CATEGORIES, COLORS
from sim.scene import SceneConfig
from sim.world import World

DEPTH_SCALE = 0.001  # metres per depth-PNG unit, as camera.json's depth_scale (CONTRACT.md)
MIN_PIXELS = 20  # objects showing fewer pixels than this are not in the image at all
PNG_COMPRESSION = 3  # zlib level: files about as small as level 6, written twice as fast


@dataclass(frozen=True)
class SceneJob:
    """Scene `index` (0-based; image id index + 1) from simulator `seed` with `objects` objects,
    its images written under `folder` (the data set being built); `stacks` objects set in or on
    others at most (`sim.dataset.stacked`; 0: the scene as laid out)."""

    index: int
    seed: int
    objects: int
    folder: Path
    stacks: int = 0

    @property
    def image_id(self) -> int:
        return self.index + 1


def camera_dict(frame: RenderedFrame) -> dict[str, Any]:
    """camera.json's dict (CONTRACT.md) for a frame."""
    K = frame.K
    return {
        "width": int(frame.rgb.shape[1]),
        "height": int(frame.rgb.shape[0]),
        "fx": float(K[0, 0]),
        "fy": float(K[1, 1]),
        "cx": float(K[0, 2]),
        "cy": float(K[1, 2]),
        "depth_scale": DEPTH_SCALE,
        "T_world_from_camera": [[float(v) for v in row] for row in frame.T_world_from_camera],
    }


def _objects(world: World, frame: RenderedFrame) -> list[Obj]:
    """Every object the image shows: scene_record's, plus the barely visible ones it leaves out
    (they still make an expression ambiguous), each with its visible pixel `area` and the COCO
    `segmentation` polygons of its visible pixels."""
    listed = {o["id"]: o for o in scene_record(world, frame)["objects"]}
    areas = np.bincount(frame.seg.ravel(), minlength=len(world.specs) + 1)
    out = []
    for spec in world.specs:
        area = int(areas[spec.id])
        if area < MIN_PIXELS:
            continue
        obj = listed.get(spec.id)
        if obj is None:
            ys, xs = np.nonzero(frame.seg == spec.id)
            full = unoccluded_pixels(world, frame, spec.id)
            obj = {
                "id": spec.id,
                "category": spec.category,
                "color": spec.color,
                "size": spec.size,
                "position": [round(v, 4) for v in world.object_position(spec.id)],
                "dims": [round(v, 4) for v in spec.dims],
                "box": [float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1)],
                "visible_fraction": round(min(1.0, area / full), 4) if full > 0 else 0.0,
            }
        out.append({**obj, "area": area, "segmentation": mask_polygons(frame.seg == spec.id)})
    return out


def _write_images(job: SceneJob, frame: RenderedFrame) -> dict[str, str]:
    """Writes the scene's three PNGs; `file_name` is relative to REFER's image folder, the
    depth and robot-mask files to the data root (sim/dataset/coco.py)."""
    name = image_name(job.image_id)
    files = {
        "file_name": name,
        "depth_file": f"{DEPTH_DIR}/{name}",
        "ignore_file": f"{IGNORE_DIR}/{name}",
    }
    folders = {"file_name": IMAGE_DIR, "depth_file": DEPTH_DIR, "ignore_file": IGNORE_DIR}
    depth_mm = np.clip(np.round(frame.depth / DEPTH_SCALE), 0, 65535).astype(np.uint16)
    arrays = {
        "file_name": frame.rgb,
        "depth_file": depth_mm,
        "ignore_file": frame.ignore.astype(np.uint8) * 255,
    }
    for key, array in arrays.items():
        path = job.folder / folders[key] / name
        Image.fromarray(array).save(path, compress_level=PNG_COMPRESSION)
    return files


def make_scene(job: SceneJob) -> dict[str, Any]:
    """Render scene `job` with the arm in view, write its three PNGs, and describe it.

    Returns {"image": instances.json image record, "objects": [object dicts with `u`, `depth`,
    `area`, and with `stacks` the id each `rests_on`], "referrals": [{"target", "split",
    "sentences": [{"text", "kind", "meaning", "landmark"}]}], "regions": [{"id",
    "descriptions"}], "absent": [str]} with scene ids.
    """
    if job.stacks:
        world = stacked_world(job.seed, job.objects, job.stacks)[0]
    else:
        world = World(SceneConfig(seed=job.seed, objects=job.objects), robot=True)
    with world:
        frame = render(world)
        objects = with_view(_objects(world, frame), frame.K, frame.T_world_from_camera)
        if job.stacks:
            with_support({"objects": objects}, world)
    split = image_split(job.seed)
    image = {
        "id": job.image_id,
        **_write_images(job, frame),
        "width": int(frame.rgb.shape[1]),
        "height": int(frame.rgb.shape[0]),
        "camera": camera_dict(frame),
        "seed": job.seed,
        "split": split,
    }
    rng = random.Random(job.seed)
    by_id = {o["id"]: o for o in objects}
    referrals = [
        {
            "target": r.target_id,
            "split": ref_split(split, by_id[r.target_id], objects),
            "sentences": [
                {
                    "text": s.text,
                    "kind": s.meaning.kind,
                    "meaning": s.meaning.to_dict(),
                    "landmark": s.landmark_id,
                    "landmark2": s.landmark2_id,
                }
                for s in r.sentences
            ],
        }
        for r in describe_scene(objects, rng)
    ]
    regions = [
        {"id": o["id"], "descriptions": region_descriptions(o["category"], o["color"], o["size"])}
        for o in objects
        if o["visible_fraction"] >= MIN_VISIBLE
    ]
    present = {(o["category"], o["color"]) for o in objects}
    absent = absent_sentences(present, list(CATEGORIES), list(COLORS), rng)
    absent_meanings = [None if m is None else m.to_dict() for _, m in absent]
    return {
        "image": image,
        "objects": objects,
        "referrals": referrals,
        "regions": regions,
        "absent": [text for text, _ in absent],
        "absent_meanings": absent_meanings,
    }
