"""How the MICO's gripper can take an object: the paper's grasp rule and candidate grasp poses.

The rule (reference/seed-paper.tex, "Manipulator Experiments"): an object too wide or too short
for the gripper is taken top-down, any other from the front, approaching horizontally from the
robot's side. Candidates are end-effector poses, best first; `sim.skills` checks them by IK and
collision tests. Positions are world metres, quaternions x y z w, angles rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pybullet as p

from sim.mico import FINGER_PIVOT_BACK, FINGER_SPLAY, finger_for_width, max_finger_width
from sim.objects import ROUND, ObjectSpec
from sim.support import leans

TOP_DOWN, FORWARD = "top-down", "forward"
# Bowls are taken by pinching their wall at the rim (our choice: they are wider than the fingers).
RIMMED = frozenset({"bowl"})
RIM_WALL = 0.005  # bowl wall thickness, sim/objects.py (checked by ray casts)
RIM_MARGIN = 0.012  # m opened beyond the wall on each side
RIM_DEPTH = 0.008  # m below the rim where the pads pinch
RIM_SLOPE_STEP = 0.012  # m between the heights at which the wall's slope is measured
RIM_LEAN_MIN = math.radians(1.0)  # a bowl leaning less is pinched as upright (settled: < 0.05 deg)
RIM_SECTOR = 30.0  # deg of a bowl's rim whose pinches are one grip (`Grasp.family`)
# Rays finding a bowl's wall step through other bodies' surfaces (a bowl nested in another):
OWN_HIT_STEP = 0.001  # m past each other surface met
OWN_HIT_TRIES = 40  # surfaces passed at most
MIN_HEIGHT = 0.03  # m: flatter objects (plates) cannot be pinched above the table
FORWARD_MIN_OBJECT = 0.06  # m: a forward grasp's hand needs this height above the table
HAND_HALF = 0.0315  # m, half the hand's height across the finger plane (reference/mico.md §2)
FORWARD_MAX_GRASP_Z = 0.2  # m: tall objects are held at most this high above their base / 2
TOP_GRIP = 0.03  # m below an object's top where top-down pads close, at most
TOP_GRIP_MIN = 0.008  # m below an object's top where top-down pads close, at least
# m below its top where the pads close when every grasp is tried once more, after all others:
# the fingers of a lower grip on a short object far out (a 3.5 cm block) meet the table when the
# hand leans in (on seed 39 all 12 grasps of one did; the rehearsal judges whether this holds).
TOP_PINCH = 0.005
MUG_HANDLE_COS = math.cos(math.radians(50))  # forward grasps: handle within 50 deg of the approach
# Forward grasps close "when the finger joints are in-line with the centroid" (the paper): the
# distal joints lie about 0.001 m behind the EE origin when closed on an object (FK of this URDF);
# the object's back keeps PALM_GAP from the EE origin, the palm being 0.04 m behind it.
FINGER_JOINT_DEPTH = -0.001
PALM_GAP = 0.035
TILTS = (0.0, math.radians(20), math.radians(35))  # top-down approaches lean outwards this much
LEVEL_LEAN = math.radians(45)  # rad off away-from-the-robot a box's top-down hand may lean
LEAN_ACROSS = math.sin(math.radians(30))  # round objects, leaning: open within 30 deg of across
FORWARD_TILTS = (0.0, math.radians(20))  # forward approaches dip this much
FORWARD_OFFSETS = (0.0, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0)  # deg off the radial direction


# What a grasp shares with the same grip turned or flipped (`Grasp.family`).
Family = tuple[str, int, int, int, int]


@dataclass(frozen=True)
class GraspConfig:
    """The rule's thresholds (m): forward grasps take objects at most forward_max_width wide and
    at least forward_min_height tall (about a finger's length, reference/mico.md §3); the fingers
    open preshape_margin beyond the object on each side before closing."""

    forward_max_width: float = 0.10
    forward_min_height: float = 0.088
    preshape_margin: float = 0.012

    def __post_init__(self) -> None:
        if not 0.03 <= self.forward_max_width <= max_finger_width():
            raise ValueError(
                f"forward_max_width {self.forward_max_width} m must be in "
                f"[0.03, {max_finger_width():.3f}], what the fingers span"
            )
        if self.forward_min_height <= 0 or not 0 < self.preshape_margin < 0.05:
            raise ValueError("forward_min_height must be > 0 and preshape_margin in (0, 0.05) m")


@dataclass(frozen=True)
class Grasp:
    """One way to take an object: end-effector pose at the grasp (position (3,), quaternion (4,)),
    the unit approach direction (3,), the finger opening before closing (rad), for a top-down
    grasp of the object's body its width across the fingers (m; 0 for rim and forward grasps,
    whose preshape does not simply open wider), and whether it pinches a bowl's rim."""

    kind: str
    position: np.ndarray
    orientation: np.ndarray
    approach: np.ndarray
    preshape: float
    width: float = 0.0
    rim: bool = False

    def family(self, round_object: bool) -> Family:
        """What this grasp shares with the same grip turned about the object's axis or flipped:
        its kind, its lean from the vertical (5 deg steps), the height of its pose (5 mm steps),
        the width across its fingers (mm) and, unless the object is round (where a turn is the
        same grip), the line its fingers close along (15 deg steps, either way). A pinch of a
        bowl's rim is the grip of its place on the rim (RIM_SECTOR steps): the wall, the
        neighbours and the table are another there."""
        lean = math.degrees(math.acos(max(-1.0, min(1.0, -float(self.approach[2])))))
        x = np.array(p.getMatrixFromQuaternion(self.orientation.tolist())).reshape(3, 3)[:, 0]
        heading = math.degrees(math.atan2(x[1], x[0]))  # the rim pinch's fingers close outwards
        across = 0
        if self.rim:
            across = round(heading % 360.0 / RIM_SECTOR) % round(360.0 / RIM_SECTOR)
        elif not round_object:
            across = round(heading % 180.0 / 15) % 12
        height = round(float(self.position[2]) / 0.005)
        return (self.kind, round(lean / 5), height, round(self.width * 1000), across)

    def opened_wider(self, margin: float) -> Grasp | None:
        """The same pose with the fingers opened `margin` m beyond each side of the object, if
        that is wider than now; None otherwise. The grip's depth was chosen for the narrower
        opening, whose splayed fingers clear the top edge less: it holds for the wider one."""
        if self.width <= 0.0 or self.width + 2 * margin > max_finger_width():
            return None
        preshape, _ = finger_for_width(self.width + 2 * margin)
        return replace(self, preshape=preshape) if preshape < self.preshape else None


def frame(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Quaternion (x y z w) of the frame with axes x and z (made orthonormal, x adjusted)."""
    z = z / np.linalg.norm(z)
    x = x - np.dot(x, z) * z
    x = x / np.linalg.norm(x)
    m = np.column_stack([x, np.cross(z, x), z])
    # Rotation matrix to quaternion (Shepperd's method on the largest diagonal term).
    t = np.trace(m)
    if t > 0:
        s = 2.0 * math.sqrt(t + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
        q[i] = s / 4
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
    return np.array(q)


def horizontal(angle: float) -> np.ndarray:
    """Unit vector (3,) in the table plane at `angle` rad from world +x."""
    return np.array([math.cos(angle), math.sin(angle), 0.0])


def downwards(azimuth: float, tilt: float) -> np.ndarray:
    """Approach (3,) pointing down, leaning `tilt` rad away from the robot towards `azimuth`."""
    s = math.sin(tilt)
    return np.array([math.cos(azimuth) * s, math.sin(azimuth) * s, -math.cos(tilt)])


def grasp_kind(spec: ObjectSpec, cfg: GraspConfig) -> str:
    """The paper's rule: too wide or too short for the gripper: top-down; else forward."""
    width = min(spec.dims[0], spec.dims[1])
    if width > cfg.forward_max_width or spec.dims[2] < cfg.forward_min_height:
        return TOP_DOWN
    return FORWARD


def fits(spec: ObjectSpec, kind: str, cfg: GraspConfig) -> bool:
    """Whether the object's shape allows a grasp of this kind at all."""
    width = min(spec.dims[0], spec.dims[1])
    if spec.dims[2] < MIN_HEIGHT:
        return False
    if kind == FORWARD:
        return width <= cfg.forward_max_width and spec.dims[2] >= FORWARD_MIN_OBJECT
    return spec.category in RIMMED or width + 2 * cfg.preshape_margin <= max_finger_width()


def candidates(
    client: int, body: int, spec: ObjectSpec, kind: str, cfg: GraspConfig
) -> list[Grasp]:
    """Candidate grasps of one kind for the object's body where it stands now, best first."""
    pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=client)
    position = np.array(pos)
    yaw = p.getEulerFromQuaternion(orn)[2]
    if kind == FORWARD:
        return forward_grasps(spec, position, yaw, cfg)
    if spec.category in RIMMED:
        return rim_grasps(client, body, spec, position, np.array(orn))
    return top_down_grasps(spec, position, yaw, cfg)


def top_down_grasps(spec: ObjectSpec, pos: np.ndarray, yaw: float, cfg: GraspConfig) -> list[Grasp]:
    """Fingers from above closing across the object (across its narrow side first for boxes,
    across the body away from the handle for mugs); a leaning hand leans along the faces a box's
    pads close on where it can (`_lean`)."""
    azimuth = math.atan2(pos[1], pos[0])
    if spec.category == "mug":  # the handle sticks out along the mug's local +x
        sides = [(spec.dims[1], yaw + math.pi / 2 + k * math.pi / 6) for k in (0, 1, -1)]
    elif spec.category in ROUND:
        sides = [(spec.dims[0], azimuth + math.pi / 2 + k * math.pi / 4) for k in range(4)]
    else:
        across_x, across_y = (spec.dims[0], yaw), (spec.dims[1], yaw + math.pi / 2)
        sides = sorted([across_x, across_y], key=lambda s: s[0])
    height = spec.dims[2]
    bottom = pos[2] - 0.5 * height
    out = []
    for pinch in (False, True) if spec.category != "ball" else (False,):
        out += _top_down(spec, pos, azimuth, sides, bottom, cfg, pinch)
    return out


def _top_down(
    spec: ObjectSpec, pos: np.ndarray, azimuth: float, sides: list[tuple[float, float]],
    bottom: float, cfg: GraspConfig, pinch: bool,
) -> list[Grasp]:  # fmt: skip
    """`top_down_grasps` at one height: the usual grip, or (pinch) TOP_PINCH below the top, only
    where that is higher than the usual one."""
    height = spec.dims[2]
    out = []
    for tilt in TILTS:
        for width, angle in sides:
            approach = downwards(_lean(spec, azimuth, angle), tilt)
            if width + 2 * cfg.preshape_margin > max_finger_width():
                continue
            _, depth = finger_for_width(width)
            preshape, _ = finger_for_width(width + 2 * cfg.preshape_margin)
            # Pads at mid-height on short objects and balls, else near the top: no deeper than
            # where the open fingers, splayed outwards, still clear the object's top edge.
            splay = FINGER_SPLAY - preshape
            below_top = TOP_GRIP
            if splay > 0:
                below_top = min(TOP_GRIP, (cfg.preshape_margin - 0.003) / math.tan(splay))
            grip = 0.5 * height
            if spec.category != "ball":
                grip = max(grip, height - max(below_top, TOP_GRIP_MIN))
            if pinch:
                if height - TOP_PINCH <= grip + 0.001:
                    continue
                grip = height - TOP_PINCH
            contact = np.array([pos[0], pos[1], bottom + grip])
            for flip in (0.0, math.pi):
                x = horizontal(angle + flip)
                if abs(float(np.dot(x, approach))) > 0.5:
                    continue
                # A leaning hand takes round objects across the lean, both pads at one height
                # (along it, the higher pad meets the top and tips the object over); mugs are
                # taken where their handle allows.
                across = abs(float(np.dot(x, horizontal(azimuth)))) <= LEAN_ACROSS
                if tilt > 0 and spec.category in ROUND - {"mug"} and not across:
                    continue
                ee = contact - depth * approach
                out.append(Grasp(TOP_DOWN, ee, frame(x, approach), approach, preshape, width))
    return out


def _lean(spec: ObjectSpec, azimuth: float, angle: float) -> float:
    """rad: the azimuth a top-down hand leans towards, closing its fingers along `angle`: away
    from the robot (`azimuth`), or for a box or block, along the faces the pads close on, where
    that is within LEVEL_LEAN of it, so that the pads stay flat on them (leant across them, the
    higher pad caught only the top edge: bench --beyond seed 55, a 4.5 cm block fell out on the
    way in every rehearsal)."""
    if spec.category in ROUND:
        return azimuth
    for lean in (angle + math.pi / 2, angle - math.pi / 2):
        off = math.remainder(lean - azimuth, 2 * math.pi)
        if abs(off) <= LEVEL_LEAN:
            return azimuth + off
    return azimuth


def rim_grasps(
    client: int, body: int, spec: ObjectSpec, pos: np.ndarray, orn: np.ndarray
) -> list[Grasp]:
    """Fingers pinching the wall of a bowl just below its rim, one inside, one outside, the hand
    leaning in along the wall's slope; rim points nearest the robot first. The rim is the bowl's
    own, as it stands (`orn`: a bowl leaning in a wider one has one side higher than the other),
    and the wall is found by casting rays at the body's collision shape, so the pads close on
    wall that is really there."""
    rot = np.array(p.getMatrixFromQuaternion(list(orn))).reshape(3, 3)
    rim_centre = np.asarray(pos) + (0.5 * spec.dims[2] - RIM_DEPTH) * rot[:, 2]
    if leans(np.asarray(orn, float)) <= RIM_LEAN_MIN:  # upright, as bowls settle on a flat top
        rot = np.eye(3)
        rim_centre = np.array([pos[0], pos[1], pos[2] + 0.5 * spec.dims[2] - RIM_DEPTH])
    axis = rot[:, 2]
    _, depth = finger_for_width(RIM_WALL)
    preshape, _ = finger_for_width(RIM_WALL + 2 * RIM_MARGIN)
    to_robot = -np.asarray(pos, dtype=float) @ rot  # in the bowl's frame
    towards_robot = math.atan2(to_robot[1], to_robot[0])
    out = []
    for k in (0, 1, -1, 2, -2, 3, -3, 4, -4, 5, -5, 6):
        around = towards_robot + k * math.pi / 12
        outwards = rot @ horizontal(around)
        radius = wall_radius(client, body, rim_centre, outwards, spec.dims[0])
        below = rim_centre - RIM_SLOPE_STEP * axis
        lower = wall_radius(client, body, below, outwards, spec.dims[0])
        if radius is None or lower is None:
            continue
        # Along the wall, downwards: it narrows by (radius - lower) over RIM_SLOPE_STEP.
        along_wall = -RIM_SLOPE_STEP * axis - (radius - lower) * outwards
        along_wall /= np.linalg.norm(along_wall)
        if along_wall[2] >= 0.0:  # the wall's top faces sideways or down: no way in from above
            continue
        rim = rim_centre + radius * outwards
        orientation = frame(outwards, along_wall)
        pose = (rim - depth * along_wall, orientation)
        out.append(Grasp(TOP_DOWN, *pose, along_wall, preshape, rim=True))
    return out


def own_hit(client: int, body: int, start: np.ndarray, end: np.ndarray) -> float | None:
    """Fraction along start -> end where the ray first meets `body` itself, passing through any
    other body on the way (a bowl nested in another, a ball lying in it); None: it misses."""
    begin = 0.0
    for _ in range(OWN_HIT_TRIES):
        a = start + begin * (end - start)
        hit = p.rayTest(a.tolist(), end.tolist(), physicsClientId=client)[0]
        if hit[0] < 0:
            return None
        at = begin + (1.0 - begin) * hit[2]
        if hit[0] == body:
            return at
        # Past the other body's surface: the next cast starts just beyond its far side or gap.
        begin = at + OWN_HIT_STEP / max(float(np.linalg.norm(end - start)), 1e-9)
        if begin >= 1.0:
            return None
    return None


def wall_radius(
    client: int, body: int, axis_point: np.ndarray, outwards: np.ndarray, diameter: float
) -> float | None:
    """Distance (m) from a vessel's axis (at `axis_point`) to the middle of its wall in the unit
    direction `outwards` (across the axis), from rays cast inwards and outwards; None where
    there is no wall there."""
    outside = axis_point + diameter * outwards
    inward = own_hit(client, body, outside, axis_point)
    outward = own_hit(client, body, axis_point, outside)
    if inward is None or outward is None:
        return None
    outer = diameter * (1.0 - inward)
    inner = diameter * outward
    if not 0.0 < outer - inner < 3 * RIM_WALL:
        return None
    return 0.5 * (outer + inner)


def forward_grasps(spec: ObjectSpec, pos: np.ndarray, yaw: float, cfg: GraspConfig) -> list[Grasp]:
    """Fingers approaching horizontally from the robot's side, closing around the object at its
    centroid's height (lower on tall objects, higher where the hand would meet the table)."""
    azimuth = math.atan2(pos[1], pos[0])
    width = spec.dims[0]
    centre_depth = max(FINGER_JOINT_DEPTH, 0.5 * width - PALM_GAP)
    # Open enough where the object is widest: at its centre, between the proximal phalanges.
    preshape, _ = finger_for_width(
        width + 2 * cfg.preshape_margin, FINGER_PIVOT_BACK + centre_depth
    )
    bottom = pos[2] - 0.5 * spec.dims[2]
    grasp_z = bottom + max(0.5 * min(spec.dims[2], FORWARD_MAX_GRASP_Z), HAND_HALF + 0.012)
    centre = np.array([pos[0], pos[1], grasp_z])
    out = []
    # Level approaches first: a tilted hand holds upright objects at a slant and they creep.
    for tilt in FORWARD_TILTS:
        for offset in FORWARD_OFFSETS:
            heading = azimuth + math.radians(offset)
            # A mug's handle may only point away from the palm, where no finger meets it.
            if spec.category == "mug" and math.cos(yaw - heading) < MUG_HANDLE_COS:
                continue
            c, s = math.cos(tilt), math.sin(tilt)
            approach = np.array([math.cos(heading) * c, math.sin(heading) * c, -s])
            ee = centre - centre_depth * approach
            for side in (1.0, -1.0):
                x = side * horizontal(heading + math.pi / 2)
                out.append(Grasp(FORWARD, ee, frame(x, approach), approach, preshape))
    return out
