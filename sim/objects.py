"""The object library: everyday tabletop objects, their sizes, colours, masses and pybullet bodies.

Each body's origin is the centre of its main part (for the mug: the cup without its handle) at
half its height, so a body standing on the table rests with its origin at z = dz / 2.
Visuals are smooth triangle meshes (surfaces of revolution, boxes, a swept handle); collisions
are compounds of primitives shaped like them: cups, mugs and bowls are hollow (a base disc and a
ring of wall boxes), so other objects can be put in them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from sim.errors import SimError

CATEGORIES: tuple[str, ...] = (
    "cup",
    "mug",
    "bottle",
    "can",
    "bowl",
    "box",
    "ball",
    "plate",
    "block",
)

# One-word colour names and the diffuse RGB (0..1) they are drawn with; white and black are kept
# off the extremes so the renderer's shading still shows their shape.
COLORS: dict[str, tuple[float, float, float]] = {
    "red": (0.82, 0.08, 0.08),
    "orange": (0.98, 0.48, 0.05),
    "yellow": (0.95, 0.85, 0.10),
    "green": (0.10, 0.62, 0.18),
    "blue": (0.10, 0.28, 0.85),
    "purple": (0.48, 0.18, 0.68),
    "pink": (0.98, 0.50, 0.72),
    "white": (0.90, 0.90, 0.90),
    "black": (0.15, 0.15, 0.15),
    "gray": (0.50, 0.50, 0.52),
}

SIZES: tuple[str, ...] = ("small", "medium", "large")

# Outer extents (dx, dy, dz) in metres per size (small, medium, large): typical everyday sizes.
# cup: paper/plastic cup, top diameter x height (a 12 oz cup is about 90 x 110 mm);
# mug: the body without its handle (a standard 11 oz mug is about 82 x 95 mm);
# can: a 330 ml soda can is 66 x 115-122 mm; ball: golf 43 mm, tennis 65-69 mm (ITF), softball;
# plate: side, salad and dinner plates; block: wooden toy cubes; box: small cardboard boxes.
DIMS: dict[str, tuple[tuple[float, float, float], ...]] = {
    "cup": ((0.062, 0.062, 0.075), (0.072, 0.072, 0.090), (0.084, 0.084, 0.110)),
    "mug": ((0.070, 0.070, 0.082), (0.080, 0.080, 0.095), (0.090, 0.090, 0.108)),
    "bottle": ((0.055, 0.055, 0.160), (0.065, 0.065, 0.210), (0.075, 0.075, 0.250)),
    "can": ((0.058, 0.058, 0.090), (0.066, 0.066, 0.122), (0.074, 0.074, 0.150)),
    "bowl": ((0.110, 0.110, 0.045), (0.140, 0.140, 0.058), (0.170, 0.170, 0.070)),
    "box": ((0.080, 0.060, 0.050), (0.120, 0.080, 0.065), (0.150, 0.100, 0.080)),
    "ball": ((0.045, 0.045, 0.045), (0.066, 0.066, 0.066), (0.090, 0.090, 0.090)),
    "plate": ((0.150, 0.150, 0.016), (0.190, 0.190, 0.019), (0.230, 0.230, 0.022)),
    "block": ((0.035, 0.035, 0.035), (0.045, 0.045, 0.045), (0.055, 0.055, 0.055)),
}

# Masses (kg) per size: plastic cups, ceramic mugs, bowls and plates, part-full bottles, full
# cans, golf/tennis/soft balls (45.9 g, 58 g, 180 g), boxes with contents, wood (650 kg/m^3) cubes.
MASSES: dict[str, tuple[float, float, float]] = {
    "cup": (0.030, 0.045, 0.060),
    "mug": (0.250, 0.320, 0.400),
    "bottle": (0.200, 0.350, 0.500),
    "can": (0.200, 0.350, 0.450),
    "bowl": (0.150, 0.250, 0.350),
    "box": (0.080, 0.150, 0.250),
    "ball": (0.046, 0.058, 0.180),
    "plate": (0.250, 0.400, 0.550),
    "block": (0.028, 0.059, 0.108),
}

ROUND = frozenset({"cup", "mug", "bottle", "can", "bowl", "ball", "plate"})

# Friction: high lateral friction so two fingers hold an object by friction (pybullet multiplies
# the two bodies' coefficients); rolling and spinning friction so balls and cans stay put.
LATERAL_FRICTION = 1.0
SPINNING_FRICTION = 0.002
ROLLING_FRICTION = 0.0005
BALL_ROLLING_FRICTION = 0.01

# How far the mug's handle reaches out beyond its body along the object's +x, as a fraction of dz.
MUG_HANDLE_REACH = 0.30

# Hollow vessels' collision shells: (bottom radius / top radius, wall and base thickness in m).
# The walls run straight from the bottom radius at the base's top to the full radius at the rim.
VESSELS: dict[str, tuple[float, float, float]] = {
    "cup": (0.74, 0.004, 0.006),
    "mug": (1.0, 0.005, 0.008),
    "bowl": (0.5, 0.005, 0.005),
}

_SEGMENTS = 32  # facets around a visual surface of revolution
_WALLS = 12  # wall boxes in a hollow object's collision ring


@dataclass(frozen=True)
class ObjectSpec:
    """One object to put on the table: scene id (1..K), category, colour and size names,
    position (x, y) metres and yaw radians of its origin, outer extents dims (dx, dy, dz) metres
    of its main part (the mug's handle sticks out by MUG_HANDLE_REACH * dz along its +x)."""

    id: int
    category: str
    color: str
    size: str
    x: float
    y: float
    yaw: float
    dims: tuple[float, float, float]

    def __post_init__(self) -> None:
        if self.category not in CATEGORIES:
            raise SimError(f"unknown category {self.category!r}; valid: {', '.join(CATEGORIES)}.")
        if self.color not in COLORS:
            raise SimError(f"unknown colour {self.color!r}; valid: {', '.join(COLORS)}.")
        if self.size not in SIZES:
            raise SimError(f"unknown size {self.size!r}; valid: {', '.join(SIZES)}.")
        if len(self.dims) != 3 or min(self.dims) <= 0:
            raise SimError(f"dims must be three positive lengths in metres, got {self.dims}.")

    @property
    def mass(self) -> float:
        """kg, from MASSES by category and size."""
        return MASSES[self.category][SIZES.index(self.size)]

    @property
    def rgba(self) -> tuple[float, float, float, float]:
        return (*COLORS[self.color], 1.0)


def footprint(spec: ObjectSpec) -> tuple[float, float, float]:
    """(cx, cy, radius) metres: a circle on the table that holds the object's whole outline."""
    dx, dy, _ = spec.dims
    if spec.category == "mug":
        reach = MUG_HANDLE_REACH * spec.dims[2]
        cx = spec.x + 0.5 * reach * math.cos(spec.yaw)
        cy = spec.y + 0.5 * reach * math.sin(spec.yaw)
        return cx, cy, 0.5 * (dx + reach)
    if spec.category in ROUND:
        return spec.x, spec.y, 0.5 * dx
    return spec.x, spec.y, 0.5 * math.hypot(dx, dy)


def local_corners(spec: ObjectSpec) -> np.ndarray:
    """(8, 3) metres: the corners of a box round the object in its own frame (origin at its
    centre), the mug's handle included; unlike its world AABB, it does not grow as it tilts."""
    dx, dy, dz = spec.dims
    x_hi = 0.5 * dx + (MUG_HANDLE_REACH * dz if spec.category == "mug" else 0.0)
    return np.array(
        [
            [x, y, z]
            for x in (-0.5 * dx, x_hi)
            for y in (-0.5 * dy, 0.5 * dy)
            for z in (-0.5 * dz, 0.5 * dz)
        ]
    )


# --- visual meshes -----------------------------------------------------------------------------


@dataclass
class _Mesh:
    """Triangle mesh: vertices (N, 3) and normals (N, 3) float64 metres, indices (M,) int."""

    vertices: np.ndarray
    normals: np.ndarray
    indices: np.ndarray

    @staticmethod
    def join(parts: list[_Mesh]) -> _Mesh:
        offsets = np.cumsum([0] + [len(m.vertices) for m in parts[:-1]])
        return _Mesh(
            np.concatenate([m.vertices for m in parts]),
            np.concatenate([m.normals for m in parts]),
            np.concatenate([m.indices + o for m, o in zip(parts, offsets, strict=True)]),
        )


def _grid_indices(rows: int, cols: int, wrap: bool) -> np.ndarray:
    """Two triangles per cell of a rows x cols vertex grid (columns wrap around when wrap)."""
    i, j = np.meshgrid(np.arange(rows - 1), np.arange(cols if wrap else cols - 1), indexing="ij")
    j2 = (j + 1) % cols
    a, b, c, d = i * cols + j, i * cols + j2, (i + 1) * cols + j2, (i + 1) * cols + j
    return np.stack([a, b, c, a, c, d], axis=-1).reshape(-1)


def _lathe(strips: list[list[tuple[float, float]]], z0: float, n: int = _SEGMENTS) -> _Mesh:
    """Surface of revolution about z of profile strips, each (r, z) points going anticlockwise
    round the solid's cross-section (normals smooth along a strip, sharp between strips)."""
    angles = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    ca, sa = np.cos(angles), np.sin(angles)
    meshes = []
    for strip in strips:
        prof = np.asarray(strip, float)
        tangent = np.gradient(prof, axis=0)
        normal = np.stack([tangent[:, 1], -tangent[:, 0]], axis=1)
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        verts = np.stack(
            [prof[:, :1] * ca, prof[:, :1] * sa, np.repeat(prof[:, 1:] - z0, n, 1)], axis=-1
        )
        norms = np.stack(
            [normal[:, :1] * ca, normal[:, :1] * sa, np.repeat(normal[:, 1:], n, 1)], -1
        )
        meshes.append(
            _Mesh(verts.reshape(-1, 3), norms.reshape(-1, 3), _grid_indices(len(prof), n, True))
        )
    return _Mesh.join(meshes)


def _arc(r0: float, r1: float, z0: float, z1: float, bulge: float, k: int = 8) -> list:
    """k + 1 points from (r0, z0) to (r1, z1) on a curve bowing `bulge` metres out of the solid
    (to the right of the direction of travel; negative bows in)."""
    t = np.linspace(0.0, 1.0, k + 1)
    dr, dz = r1 - r0, z1 - z0
    out = bulge * np.sin(math.pi * t) / math.hypot(dr, dz)  # along the chord's outward normal
    r = r0 + dr * t + out * dz
    z = z0 + dz * t - out * dr
    return list(zip(r.tolist(), z.tolist(), strict=True))


def _box_mesh(half: tuple[float, float, float], centre: tuple[float, float, float]) -> _Mesh:
    """Axis-aligned box with flat faces (4 vertices per face)."""
    verts, norms, idx = [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            u, v = (axis + 1) % 3, (axis + 2) % 3
            n = np.zeros(3)
            n[axis] = sign
            for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                q = np.zeros(3)
                q[axis], q[u], q[v] = sign * half[axis], su * half[u], sv * half[v]
                verts.append(q + centre)
                norms.append(n)
            base = len(verts) - 4
            quad = [base, base + 1, base + 2, base, base + 2, base + 3]
            idx.extend(quad if sign > 0 else quad[::-1])
    return _Mesh(np.array(verts), np.array(norms), np.array(idx))


def _handle_mesh(x0: float, z_mid: float, span: float, tube: float, k: int = 12) -> _Mesh:
    """Half-ring mug handle in the x-z plane, ends on the line x = x0, bowing out to +x."""
    phi = np.linspace(-math.pi / 2, math.pi / 2, k + 1)
    theta = np.linspace(0.0, 2.0 * math.pi, 12, endpoint=False)
    radial = np.stack([np.cos(phi), np.zeros_like(phi), np.sin(phi)], axis=-1)  # (k+1, 3)
    centre = np.array([x0, 0.0, z_mid]) + span * radial
    y = np.array([0.0, 1.0, 0.0])
    normals = np.cos(theta)[None, :, None] * radial[:, None, :] + np.sin(theta)[None, :, None] * y
    verts = centre[:, None, :] + tube * normals
    return _Mesh(verts.reshape(-1, 3), normals.reshape(-1, 3), _grid_indices(k + 1, 12, True))


def visual_mesh(category: str, dims: tuple[float, float, float]) -> _Mesh:
    """The visual triangle mesh of a category at the given extents, origin at the body centre."""
    dx, dy, h = dims
    r = 0.5 * dx
    z0 = 0.5 * h
    if category == "cup":  # tapered, thin wall, open top
        rb, w, base = 0.74 * r, 0.003, 0.006
        rb_in = rb + (r - rb) * base / h - w
        return _lathe(
            [[(0, 0), (rb, 0)], [(rb, 0), (r, h)], [(r, h), (r - w, h)],
             [(r - w, h), (rb_in, base)], [(rb_in, base), (0, base)]],
            z0,
        )  # fmt: skip
    if category == "mug":  # straight thick wall and a handle
        w, base = 0.005, 0.008
        body = _lathe(
            [[(0, 0), (r - 0.003, 0)], [(r - 0.003, 0), (r, 0.003), (r, h)], [(r, h), (r - w, h)],
             [(r - w, h), (r - w, base)], [(r - w, base), (0, base)]],
            z0,
        )  # fmt: skip
        tube = 0.07 * h
        span = MUG_HANDLE_REACH * h - tube
        return _Mesh.join([body, _handle_mesh(r - 0.5 * tube, 0.03 * h, span, tube)])
    if category == "bottle":  # body, rounded shoulder, neck and cap
        neck, cap = 0.34 * r, 0.40 * r
        shoulder = [(r, 0.60 * h)] + _arc(r, neck, 0.62 * h, 0.82 * h, 0.25 * r)[1:]
        return _lathe(
            [[(0, 0), (0.9 * r, 0)], [(0.9 * r, 0), (r, 0.03 * h), (r, 0.60 * h)], shoulder,
             [(neck, 0.82 * h), (neck, 0.90 * h)], [(neck, 0.90 * h), (cap, 0.90 * h)],
             [(cap, 0.90 * h), (cap, h)], [(cap, h), (0, h)]],
            z0,
        )  # fmt: skip
    if category == "can":  # straight wall, rolled rims, recessed lid
        return _lathe(
            [[(0, 0), (0.86 * r, 0)], [(0.86 * r, 0), (r, 0.05 * h)],
             [(r, 0.05 * h), (r, 0.92 * h)], [(r, 0.92 * h), (0.88 * r, 0.985 * h)],
             [(0.88 * r, 0.985 * h), (0.88 * r, h)],
             [(0.88 * r, h), (0.82 * r, h)], [(0.82 * r, h), (0.82 * r, 0.97 * h)],
             [(0.82 * r, 0.97 * h), (0, 0.97 * h)]],
            z0,
        )  # fmt: skip
    if category == "bowl":  # foot, curved flaring wall, open top
        rf, w = 0.5 * r, 0.005
        outer = _arc(rf, r, 0.0, h, 0.12 * r)
        inner = _arc(r - w, rf - 0.3 * w, h, w, -0.10 * r)
        return _lathe(
            [[(0, 0), (rf, 0)], outer, [(r, h), (r - w, h)], inner, [(rf - 0.3 * w, w), (0, w)]],
            z0,
        )
    if category == "plate":  # foot ring, slanted rim, shallow well
        return _lathe(
            [[(0, 0), (0.6 * r, 0)], [(0.6 * r, 0), (0.66 * r, 0.35 * h), (r, 0.8 * h)],
             [(r, 0.8 * h), (r, h)], [(r, h), (0.96 * r, h)],
             [(0.96 * r, h), (0.66 * r, 0.55 * h)], [(0.66 * r, 0.55 * h), (0, 0.55 * h)]],
            z0,
        )  # fmt: skip
    if category == "ball":
        t = np.linspace(-math.pi / 2, math.pi / 2, 13)
        pts = list(zip((r * np.cos(t)).tolist(), (r + r * np.sin(t)).tolist(), strict=True))
        return _lathe([pts], z0, n=24)
    if category == "box":  # body with a slightly wider lid
        lip, lid = 0.002, 0.18 * h
        body = _box_mesh((0.5 * dx - lip, 0.5 * dy - lip, 0.5 * (h - lid)), (0, 0, -0.5 * lid))
        top = _box_mesh((0.5 * dx, 0.5 * dy, 0.5 * lid), (0, 0, 0.5 * (h - lid)))
        return _Mesh.join([body, top])
    return _box_mesh((0.5 * dx, 0.5 * dy, 0.5 * h), (0.0, 0.0, 0.0))  # block


# --- collision compounds -----------------------------------------------------------------------


@dataclass(frozen=True)
class _Part:
    """One collision primitive: pybullet geometry type, its size (box half extents; cylinder
    (radius, length); sphere (radius,)), and its pose in the body frame."""

    kind: int
    size: tuple[float, ...]
    pos: tuple[float, float, float]
    orn: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)


def _shell(
    r_bottom: float, r_top: float, h: float, wall: float, base: float, rings: int = 1
) -> list[_Part]:
    """A hollow open-topped vessel: base disc plus `rings` stacked rings of tilted wall boxes
    running from radius r_bottom at the base to r_top at the rim (z from -h/2 to h/2)."""
    parts = [_Part(p.GEOM_CYLINDER, (r_bottom, base), (0.0, 0.0, -0.5 * h + 0.5 * base))]
    z_edges = np.linspace(-0.5 * h + base, 0.5 * h, rings + 1)
    r_edges = r_bottom + (r_top - r_bottom) * (z_edges - z_edges[0]) / (z_edges[-1] - z_edges[0])
    for k in range(rings):
        dz, dr = z_edges[k + 1] - z_edges[k], r_edges[k + 1] - r_edges[k]
        length, tilt = math.hypot(dz, dr), math.atan2(dr, dz)
        rm, zm = (
            0.5 * (r_edges[k] + r_edges[k + 1]) - 0.5 * wall,
            0.5 * (z_edges[k] + z_edges[k + 1]),
        )
        width = 2.2 * r_edges[k + 1] * math.tan(math.pi / _WALLS)
        for j in range(_WALLS):
            a = 2.0 * math.pi * j / _WALLS
            orn = p.getQuaternionFromEuler((0.0, tilt, a))
            pos = (rm * math.cos(a), rm * math.sin(a), float(zm))
            parts.append(_Part(p.GEOM_BOX, (0.5 * wall, 0.5 * width, 0.5 * length), pos, orn))
    return parts


def collision_parts(category: str, dims: tuple[float, float, float]) -> list[_Part]:
    """The collision compound of a category at the given extents, origin at the body centre."""
    dx, dy, h = dims
    r = 0.5 * dx
    if category in VESSELS:
        bottom, wall, base = VESSELS[category]
        shell = _shell(bottom * r, r, h, wall, base)  # bowls: one ring (pybullet keeps 16 parts)
        if category != "mug":
            return shell
        reach = MUG_HANDLE_REACH * h
        handle = _Part(
            p.GEOM_BOX, (0.5 * reach, 0.05 * h, 0.3 * h), (r + 0.5 * reach, 0.0, 0.03 * h)
        )
        return [*shell, handle]
    if category == "bottle":
        body = _Part(p.GEOM_CYLINDER, (r, 0.72 * h), (0.0, 0.0, -0.5 * h + 0.36 * h))
        neck = _Part(p.GEOM_CYLINDER, (0.4 * r, 0.28 * h), (0.0, 0.0, 0.5 * h - 0.14 * h))
        return [body, neck]
    if category == "can":
        return [_Part(p.GEOM_CYLINDER, (r, h), (0.0, 0.0, 0.0))]
    if category == "plate":  # the rim is left out: things put on a plate rest on its well
        return [_Part(p.GEOM_CYLINDER, (r, 0.55 * h), (0.0, 0.0, -0.5 * h + 0.275 * h))]
    if category == "ball":
        return [_Part(p.GEOM_SPHERE, (r,), (0.0, 0.0, 0.0))]
    return [_Part(p.GEOM_BOX, (0.5 * dx, 0.5 * dy, 0.5 * h), (0.0, 0.0, 0.0))]  # box, block


def _collision_shape(client_id: int, parts: list[_Part]) -> int:
    kw: dict[str, list] = {"radii": [], "halfExtents": [], "lengths": []}
    for part in parts:
        kw["radii"].append(part.size[0] if part.kind != p.GEOM_BOX else 0.0)
        kw["halfExtents"].append(list(part.size) if part.kind == p.GEOM_BOX else [0.0, 0.0, 0.0])
        kw["lengths"].append(part.size[1] if part.kind == p.GEOM_CYLINDER else 0.0)
    return p.createCollisionShapeArray(
        [part.kind for part in parts],
        collisionFramePositions=[list(part.pos) for part in parts],
        collisionFrameOrientations=[list(part.orn) for part in parts],
        physicsClientId=client_id,
        **kw,
    )


def create_body(client_id: int, spec: ObjectSpec, visual_only: bool = False) -> int:
    """Builds the object's pybullet body standing on the table (z = dz / 2), returns its body id.

    visual_only: a massless copy without collision shape (seen by the camera, not by physics).
    """
    mesh = visual_mesh(spec.category, spec.dims)
    visual = p.createVisualShape(
        p.GEOM_MESH,
        vertices=mesh.vertices.tolist(),
        normals=mesh.normals.tolist(),
        indices=mesh.indices.astype(int).tolist(),
        rgbaColor=spec.rgba,
        physicsClientId=client_id,
    )
    collision = (
        -1
        if visual_only
        else _collision_shape(client_id, collision_parts(spec.category, spec.dims))
    )
    body = p.createMultiBody(
        baseMass=0.0 if visual_only else spec.mass,
        baseCollisionShapeIndex=collision,
        baseVisualShapeIndex=visual,
        basePosition=(spec.x, spec.y, 0.5 * spec.dims[2]),
        baseOrientation=p.getQuaternionFromEuler((0.0, 0.0, spec.yaw)),
        physicsClientId=client_id,
    )
    if not visual_only:
        p.changeDynamics(
            body,
            -1,
            lateralFriction=LATERAL_FRICTION,
            spinningFriction=SPINNING_FRICTION,
            rollingFriction=BALL_ROLLING_FRICTION if spec.category == "ball" else ROLLING_FRICTION,
            restitution=0.0,
            frictionAnchor=True,
            physicsClientId=client_id,
        )
    return body
