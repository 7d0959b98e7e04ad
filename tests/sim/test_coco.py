"""sim.dataset.coco: masks become COCO polygons that COCO's own mask API decodes back."""

from __future__ import annotations

import numpy as np
import pytest
from pycocotools import mask as coco_mask

from sim.dataset.coco import image_name, mask_polygons, ref_name

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning:pycocotools")


def _decode(polygons: list[list[int]], shape: tuple[int, int]) -> np.ndarray:
    rle = coco_mask.frPyObjects(polygons, *shape)
    return coco_mask.decode(rle).sum(axis=2) > 0


def test_unsimplified_outlines_decode_to_the_same_pixels() -> None:
    m = np.zeros((12, 14), bool)
    m[2:5, 3:7] = True
    m[5, 7] = True  # touches the block only at a corner
    m[6:10, 0:3] = True
    m[7, 2] = False  # a notch on the image's left edge
    m[11, 13] = True  # the bottom-right pixel
    polygons = mask_polygons(m, tolerance=0.0)
    assert len(polygons) == 4 and all(len(p) >= 6 and len(p) % 2 == 0 for p in polygons)
    assert (_decode(polygons, m.shape) == m).all()
    assert polygons[0][:4] == [0, 6, 3, 6]  # leftmost part first, pixel-corner coordinates


def test_holes_are_filled_and_outlines_simplified() -> None:
    yy, xx = np.mgrid[:120, :160]
    r2 = (xx - 80) ** 2 + (yy - 60) ** 2
    ring = (r2 < 40**2) & (r2 >= 12**2)
    exact = mask_polygons(ring, tolerance=0.0)
    simple = mask_polygons(ring)
    assert len(exact) == len(simple) == 1  # the hole's outline is left out
    assert len(simple[0]) < len(exact[0]) / 2
    decoded = _decode(simple, ring.shape)
    disk = r2 < 40**2
    assert (decoded & disk).sum() / (decoded | disk).sum() > 0.98


def test_empty_mask_has_no_polygons_and_names_follow_coco() -> None:
    assert mask_polygons(np.zeros((4, 4), bool)) == []
    assert image_name(581857) == "COCO_train2014_000000581857.png"
    assert ref_name(581857, 58185704) == "COCO_train2014_000000581857_58185704.png"
