"""The robot's guess on screen: a 3D box around the candidate's points with the question as its
label, the other relevant candidates in a quieter colour, and the same boxes on the 2D image; a set
("Do you mean these three red blocks?") as all its boxes at once; the names people taught ("my
mug") as labels beside their objects.

    box = candidate_box(frame, proposals, (120, 80, 190, 160), (0.5, 0.1, 0.04))
    highlighter.show(box, "Do you mean the red cup?", others=[...])
    highlighter.show_set([box, ...], "Do you mean these three red blocks?")
    names.show({"my mug": (0.52, 0.10, 0.05)})

Boxes come from the proposal the grounder made of the candidate (its mask's pixels, back-projected
to the world and boxed along the proposal's yaw); the table is the bottom of every box. Node names:
`/grounding/target` (one box, or every box of a set), `/grounding/label`, `/grounding/others`, and
`/names/<n>` for the taught names.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import viser

from grounding import Frame, Proposal, box_iou

TARGET_COLOR = (0, 229, 255)  # cyan: no object in the scene has it (sim.objects.COLORS)
OTHER_COLOR = (120, 150, 175)  # quieter: a grey blue
TARGET_PX = 4.0  # line thickness on screen, pixels
OTHER_PX = 2.0
MATCH_IOU = 0.5  # a proposal with this IoU against the highlight's box is the same region
MARGIN = 0.01  # m added around the points on each side
LABEL_RISE = 0.03  # m between the box's top and its label
NAME_RISE = 0.02  # m above the object's centre where its name's label starts (beside it)


@dataclass(frozen=True)
class Box3D:
    """An upright box in the world: center (3,) and dims (dx, dy, dz) metres, yaw rad about z."""

    center: tuple[float, float, float]
    dims: tuple[float, float, float]
    yaw: float = 0.0

    @property
    def top(self) -> np.ndarray:
        """(3,) the middle of its top face."""
        c = np.asarray(self.center)
        return c + np.array([0.0, 0.0, self.dims[2] / 2])

    def edges(self) -> np.ndarray:
        """(12, 2, 3) float32 start and end points of its edges."""
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        corners = signs * np.asarray(self.dims) / 2
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        corners = corners @ rot.T + np.asarray(self.center)
        pairs = [(i, j) for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1]
        return np.stack([corners[[i, j]] for i, j in pairs]).astype(np.float32)


def pixel_points(frame: Frame, mask: np.ndarray) -> np.ndarray:
    """(N, 3) world points (metres) of the masked pixels (H, W) that have a depth reading."""
    if frame.depth is None:
        return np.zeros((0, 3))
    v, u = np.nonzero(mask & (frame.depth > 0))
    z = frame.depth[v, u].astype(np.float64)
    K = np.asarray(frame.K, dtype=np.float64)
    cam = np.stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z], axis=1)
    T = np.asarray(frame.T_world_from_camera, dtype=np.float64)
    return cam @ T[:3, :3].T + T[:3, 3]


def box_around(points: np.ndarray, yaw: float = 0.0) -> Box3D | None:
    """The yaw-aligned box around world points (N, 3), down to the table (z = 0); None if empty."""
    if len(points) == 0:
        return None
    c, s = np.cos(-yaw), np.sin(-yaw)
    xy = points[:, :2] @ np.array([[c, -s], [s, c]]).T
    lo, hi = xy.min(axis=0) - MARGIN, xy.max(axis=0) + MARGIN
    mid = (lo + hi) / 2
    cw, sw = np.cos(yaw), np.sin(yaw)
    center_xy = np.array([[cw, -sw], [sw, cw]]) @ mid
    top = max(float(points[:, 2].max()) + MARGIN, 2 * MARGIN)
    return Box3D(
        center=(float(center_xy[0]), float(center_xy[1]), top / 2),
        dims=(float(hi[0] - lo[0]), float(hi[1] - lo[1]), top),
        yaw=float(yaw),
    )


def candidate_box(
    frame: Frame,
    proposals: Sequence[Proposal],
    box: Sequence[float],
    centroid: Sequence[float] | None,
) -> Box3D | None:
    """The 3D box of a grounded candidate (its XYXY pixel box and world centroid, as in a
    Highlight): from the matching proposal's mask, else from the box's pixels that lie above
    the table within 15 cm of the centroid; None when neither gives any point."""
    if proposals:
        iou = box_iou(np.array([p.box for p in proposals]), np.asarray(box, float))[:, 0]
        best = int(np.argmax(iou))
        if iou[best] >= MATCH_IOU:
            chosen = proposals[best]
            found = box_around(pixel_points(frame, chosen.mask), chosen.yaw or 0.0)
            if found is not None:
                return found
    h, w = frame.rgb.shape[:2]
    x1, y1, x2, y2 = (int(round(v)) for v in box)
    mask = np.zeros((h, w), bool)
    mask[max(0, y1) : min(h, y2), max(0, x1) : min(w, x2)] = True
    if frame.ignore is not None:
        mask &= ~frame.ignore
    points = pixel_points(frame, mask)
    points = points[points[:, 2] > MARGIN / 2]
    if centroid is not None and len(points):
        near = np.linalg.norm(points[:, :2] - np.asarray(centroid, float)[:2], axis=1) < 0.15
        points = points[near]
    return box_around(points)


def draw_boxes(
    rgb: np.ndarray,
    target: Sequence[float] | None,
    others: Sequence[Sequence[float]] = (),
    more: Sequence[Sequence[float]] = (),
) -> np.ndarray:
    """A copy of an (H, W, 3) uint8 image with XYXY pixel boxes outlined: the others 2 px in
    the quieter colour, then the target and `more` targets (a set's members) 3 px in the
    highlight colour."""
    out = np.array(rgb, dtype=np.uint8, copy=True)
    h, w = out.shape[:2]
    boxes = [(b, OTHER_COLOR, 2) for b in others]
    targets = ([] if target is None else [target]) + list(more)
    boxes += [(b, TARGET_COLOR, 3) for b in targets]
    for box, color, t in boxes:
        x1, y1, x2, y2 = (int(round(v)) for v in box)
        x1, x2 = sorted((min(max(x1, 0), w - 1), min(max(x2, 0), w - 1)))
        y1, y2 = sorted((min(max(y1, 0), h - 1), min(max(y2, 0), h - 1)))
        out[y1 : y1 + t, x1 : x2 + 1] = color
        out[max(y2 - t + 1, 0) : y2 + 1, x1 : x2 + 1] = color
        out[y1 : y2 + 1, x1 : x1 + t] = color
        out[y1 : y2 + 1, max(x2 - t + 1, 0) : x2 + 1] = color
    return out


class Highlighter:
    """Owns the highlight nodes of one server; `show` replaces them, `clear` hides them."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.target: Box3D | None = None
        self.caption = ""

    def show(self, target: Box3D | None, caption: str, others: Sequence[Box3D] = ()) -> None:
        """Draws the target box with `caption` above it and the others' boxes, in one update."""
        scene = self.server.scene
        self.target, self.caption = target, caption
        with self.server.atomic():
            if others:
                scene.add_line_segments(
                    "/grounding/others",
                    np.concatenate([b.edges() for b in others]),
                    OTHER_COLOR,
                    thickness=OTHER_PX,
                    thickness_units="screen",
                )
            else:
                scene.remove_by_name("/grounding/others")
            if target is None:
                scene.remove_by_name("/grounding/target")
                scene.remove_by_name("/grounding/label")
                return
            scene.add_line_segments(
                "/grounding/target",
                target.edges(),
                TARGET_COLOR,
                thickness=TARGET_PX,
                thickness_units="screen",
            )
            # A new label each time: the client sizes a label's background from its first text.
            scene.add_label(
                "/grounding/label",
                caption,
                position=tuple(target.top + np.array([0.0, 0.0, LABEL_RISE])),
                anchor="bottom-center",
                font_screen_scale=1.2,
                visible=bool(caption),
            )

    def show_set(self, targets: Sequence[Box3D], caption: str) -> None:
        """Draws every box of a set in the highlight colour at once, `caption` above the
        highest of them (over the set's middle), in one update; no others."""
        if not targets:
            self.clear()
            return
        scene = self.server.scene
        self.target, self.caption = targets[0], caption
        centres = np.array([b.center for b in targets])
        top = max(float(b.top[2]) for b in targets)
        middle = (float(centres[:, 0].mean()), float(centres[:, 1].mean()), top + LABEL_RISE)
        with self.server.atomic():
            scene.remove_by_name("/grounding/others")
            scene.add_line_segments(
                "/grounding/target",
                np.concatenate([b.edges() for b in targets]),
                TARGET_COLOR,
                thickness=TARGET_PX,
                thickness_units="screen",
            )
            scene.add_label(
                "/grounding/label",
                caption,
                position=middle,
                anchor="bottom-center",
                font_screen_scale=1.2,
                visible=bool(caption),
            )

    def clear(self) -> None:
        """Hides every highlight node."""
        self.show(None, "")


class NameLabels:
    """The names people taught ("my mug"), each a label beside its object: `show` puts up the
    given ones where they are and takes down the rest (a name taken back, a new scene).
    `labels`: name -> its label, as shown now."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.labels: dict[str, viser.LabelHandle] = {}
        self._at: dict[str, tuple[float, float, float]] = {}
        self._count = 0

    def show(self, names: Mapping[str, Sequence[float]]) -> None:
        """Labels `names` (name -> world position of its object, metres) in one update."""
        scene = self.server.scene
        with self.server.atomic():
            for name in [n for n in self.labels if n not in names]:
                self.labels.pop(name).remove()
                del self._at[name]
            for name, position in names.items():
                x, y, z = (float(v) for v in position)
                at = (x, y, z + NAME_RISE)
                if self._at.get(name) == at:
                    continue  # unchanged: no message to the browsers
                if name in self.labels:
                    self.labels[name].position = at
                else:
                    self._count += 1
                    self.labels[name] = scene.add_label(
                        f"/names/{self._count}",
                        name,
                        position=at,
                        anchor="center-left",
                        font_screen_scale=1.1,
                    )
                self._at[name] = at

    def clear(self) -> None:
        """Takes every name's label down."""
        self.show({})
