"""The Kinect-like RGB-D camera: pybullet's TinyRenderer seen through a pinhole model K.

Frames follow the project's conventions: pixels origin top-left (x right, y down); the camera
frame has OpenCV axes (x right, y down, z forward); depth is the z of that frame in metres.
Ground truth comes from the segmentation mask; an object's visible fraction compares its visible
pixels with those it covers when rendered alone (a visual-only copy far from everything).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from sim import layout
from sim.errors import SimError
from sim.objects import MUG_HANDLE_REACH
from sim.world import SOLO_SPACING, World

MAX_FAR = 0.4 * SOLO_SPACING  # the far plane must not reach another object's solo copy
MIN_VISIBLE_FRACTION = 0.3  # objects less visible than this are left out of scene records
_SOLO_PIXELS = 128 * 128  # solo renders larger than this are drawn at a reduced scale
_ID_BITS = (1 << 24) - 1  # ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX: body id in the low 24 bits


def _check_size(value: int, name: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not 16 <= value <= 4096:
        raise SimError(f"image {name} must be an integer from 16 to 4096 pixels, got {value!r}.")


@dataclass(frozen=True)
class CameraConfig:
    """Pose (metres, world), image size (pixels), focal length at 640 px wide (scaled with the
    width and height), clip planes (metres) and light (direction towards it, world frame)."""

    position: tuple[float, float, float] = layout.CAMERA_POSITION
    target: tuple[float, float, float] = layout.CAMERA_TARGET
    width: int = layout.CAMERA_SIZE[0]
    height: int = layout.CAMERA_SIZE[1]
    focal_640: float = layout.CAMERA_FOCAL_640
    near: float = layout.CAMERA_NEAR
    far: float = layout.CAMERA_FAR
    light_direction: tuple[float, float, float] = (0.5, 0.35, 1.0)
    ambient: float = 0.5
    diffuse: float = 0.55
    specular: float = 0.1

    def __post_init__(self) -> None:
        _check_size(self.width, "width")
        _check_size(self.height, "height")
        if not 0.0 < self.near < self.far <= MAX_FAR:
            raise SimError(
                f"camera clip planes must satisfy 0 < near < far <= {MAX_FAR} m, "
                f"got near {self.near}, far {self.far}."
            )
        if np.allclose(self.position, self.target):
            raise SimError("camera position and target must differ.")

    @property
    def K(self) -> np.ndarray:
        """(3, 3) float64 intrinsics: 525 px at 640x480, scaled per axis, centre at the middle."""
        fx = self.focal_640 * self.width / layout.CAMERA_SIZE[0]
        fy = self.focal_640 * self.height / layout.CAMERA_SIZE[1]
        return np.array([[fx, 0.0, self.width / 2], [0.0, fy, self.height / 2], [0.0, 0.0, 1.0]])

    @property
    def T_world_from_camera(self) -> np.ndarray:
        """(4, 4) float64 pose of the OpenCV camera frame in the world (z up)."""
        eye, target = np.asarray(self.position, float), np.asarray(self.target, float)
        z = (target - eye) / np.linalg.norm(target - eye)
        x = np.cross(z, (0.0, 0.0, 1.0))
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
        return T


@dataclass
class RenderedFrame:
    """rgb (H, W, 3) uint8; depth (H, W) float32 metres, 0 = no reading; seg (H, W) int32 scene
    object id, 0 for table/background/robot; ignore (H, W) bool, the robot's pixels; K (3, 3);
    T_world_from_camera (4, 4), OpenCV camera axes; cam, the configuration it was taken with."""

    rgb: np.ndarray
    depth: np.ndarray
    seg: np.ndarray
    ignore: np.ndarray
    K: np.ndarray
    T_world_from_camera: np.ndarray
    cam: CameraConfig = field(default_factory=CameraConfig)


def _projection(K: np.ndarray, width: int, height: int, near: float, far: float) -> list[float]:
    """OpenGL projection (column-major, as pybullet takes it) that images like the pinhole K."""
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    P = np.array(
        [
            [2 * fx / width, 0.0, 1.0 - 2 * cx / width, 0.0],
            [0.0, 2 * fy / height, 2 * cy / height - 1.0, 0.0],
            [0.0, 0.0, -(far + near) / (far - near), -2 * far * near / (far - near)],
            [0.0, 0.0, -1.0, 0.0],
        ]
    )
    return P.T.reshape(-1).tolist()


def _view(eye: np.ndarray, target: np.ndarray) -> list[float]:
    return list(p.computeViewMatrix(eye.tolist(), target.tolist(), [0.0, 0.0, 1.0]))


def _image(
    client: int, cam: CameraConfig, K: np.ndarray, size: tuple[int, int], shift: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """rgba (H, W, 4) uint8, depth buffer (H, W) float32 in [0, 1], raw seg (H, W) int32."""
    w, h = size
    eye, target = np.asarray(cam.position) + shift, np.asarray(cam.target) + shift
    _, _, rgba, zbuf, seg = p.getCameraImage(
        w,
        h,
        viewMatrix=_view(eye, target),
        projectionMatrix=_projection(K, w, h, cam.near, cam.far),
        lightDirection=list(cam.light_direction),
        lightAmbientCoeff=cam.ambient,
        lightDiffuseCoeff=cam.diffuse,
        lightSpecularCoeff=cam.specular,
        shadow=0,
        flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX,
        renderer=p.ER_TINY_RENDERER,
        physicsClientId=client,
    )
    return (
        np.asarray(rgba, np.uint8).reshape(h, w, 4),
        np.asarray(zbuf, np.float32).reshape(h, w),
        np.asarray(seg, np.int32).reshape(h, w),
    )


def render(world: World, cam: CameraConfig | None = None) -> RenderedFrame:
    """One RGB-D frame of the world with its ground-truth object and robot masks."""
    cam = cam or CameraConfig()
    K = cam.K
    rgba, zbuf, raw = _image(world.client, cam, K, (cam.width, cam.height), np.zeros(3))
    body = np.where(raw >= 0, raw & _ID_BITS, -1)
    lut = np.zeros(int(max([body.max(), *world.bodies.values()])) + 2, np.int32)
    for object_id, b in world.bodies.items():
        lut[b] = object_id
    seg = lut[body]  # index -1 is the last entry, which stays 0 (background)
    near, far = cam.near, cam.far
    depth = (far * near / (far - (far - near) * zbuf)).astype(np.float32)
    # The floor 75 cm down (only there to catch what falls) is the room beyond the table, which
    # our renders have always left without a reading; it has no visual shape, so rgb is unchanged.
    depth[(body < 0) | (body == world.floor_body)] = 0.0
    ignore = body == world.robot_body if world.robot_body is not None else np.zeros_like(seg, bool)
    return RenderedFrame(
        rgb=np.ascontiguousarray(rgba[..., :3]),
        depth=depth,
        seg=seg,
        ignore=ignore,
        K=K,
        T_world_from_camera=cam.T_world_from_camera,
        cam=cam,
    )


def _object_corners(world: World, object_id: int) -> np.ndarray:
    """(8, 3) world corners of the object's box (the mug's handle included), metres."""
    spec = next(s for s in world.specs if s.id == object_id)
    dx, dy, dz = spec.dims
    x1 = 0.5 * dx + (MUG_HANDLE_REACH * dz if spec.category == "mug" else 0.0)
    local = np.array(
        [
            [x, y, z]
            for x in (-0.5 * dx, x1)
            for y in (-0.5 * dy, 0.5 * dy)
            for z in (-0.5 * dz, 0.5 * dz)
        ]
    )
    pos, orn = world.object_pose(object_id)
    R = np.array(p.getMatrixFromQuaternion(orn.tolist())).reshape(3, 3)
    return local @ R.T + pos


def unoccluded_pixels(world: World, frame: RenderedFrame, object_id: int) -> float:
    """How many pixels of the frame the object would cover if nothing stood in front of it
    (counted outside the image too), from a render of its solo copy over its projected box."""
    cam, K = frame.cam, frame.K
    T_cam_from_world = np.linalg.inv(frame.T_world_from_camera)
    pts = _object_corners(world, object_id) @ T_cam_from_world[:3, :3].T + T_cam_from_world[:3, 3]
    if np.any(pts[:, 2] <= cam.near):
        return 0.0
    uv = pts[:, :2] / pts[:, 2:] * (K[0, 0], K[1, 1]) + (K[0, 2], K[1, 2])
    u0, v0 = np.floor(uv.min(axis=0)).astype(int) - 2
    u1, v1 = np.ceil(uv.max(axis=0)).astype(int) + 2
    scale = min(1.0, math.sqrt(_SOLO_PIXELS / ((u1 - u0) * (v1 - v0))))
    w, h = max(1, math.ceil((u1 - u0) * scale)), max(1, math.ceil((v1 - v0) * scale))
    K_win = np.diag([scale, scale, 1.0]) @ K
    K_win[:2, 2] -= (u0 * scale, v0 * scale)  # the window's top-left pixel becomes (0, 0)
    copy, offset = world.solo_copy(object_id)
    _, _, raw = _image(world.client, cam, K_win, (w, h), offset)
    return float(np.count_nonzero((raw >= 0) & ((raw & _ID_BITS) == copy))) / scale**2


def scene_record(world: World, frame: RenderedFrame) -> dict:
    """The scene.json dict: seed and, for each object at least MIN_VISIBLE_FRACTION visible, its
    id, category, colour, size, position and dims (metres), visible box (XYXY pixels) and
    visible fraction, floats rounded so the same scene always gives the same text."""
    objects = []
    for spec in world.specs:
        ys, xs = np.nonzero(frame.seg == spec.id)
        if len(xs) == 0:
            continue
        full = unoccluded_pixels(world, frame, spec.id)
        fraction = min(1.0, len(xs) / full) if full > 0 else 0.0
        if fraction < MIN_VISIBLE_FRACTION:
            continue
        objects.append(
            {
                "id": spec.id,
                "category": spec.category,
                "color": spec.color,
                "size": spec.size,
                "position": [round(v, 4) + 0.0 for v in world.object_position(spec.id)],
                "dims": [round(v, 4) + 0.0 for v in spec.dims],
                "box": [float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1)],
                "visible_fraction": round(fraction, 4),
            }
        )
    return {"seed": world.cfg.seed, "objects": objects}
