"""The Kinova MICO arm (m1n6s200) in pybullet: loading, joint indices, forward and inverse
kinematics.

The URDF (sim/assets/mico.urdf) is written from reference/mico.md. Poses are (position (3,) metres,
quaternion (4,) x y z w) in the world frame; joint vectors are (6,) float64 radians, joints 1..6.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p

URDF_PATH = Path(__file__).parent / "assets" / "mico.urdf"
PREFIX = "m1n6s200_"
ARM_JOINT_NAMES = tuple(f"{PREFIX}joint_{i}" for i in range(1, 7))
FINGER_JOINT_NAMES = (f"{PREFIX}joint_finger_1", f"{PREFIX}joint_finger_2")
TIP_JOINT_NAMES = (f"{PREFIX}joint_finger_tip_1", f"{PREFIX}joint_finger_tip_2")
EE_LINK_NAME = f"{PREFIX}end_effector"

# Joint limits (rad) of joints 1..6: J2 50-310 deg, J3 35-325 deg (reference/mico.md §2); KR
# declares J1, J4, J5, J6 continuous, which we bound to +-2 pi like KR's MoveIt config.
LOWER = np.array([-2 * math.pi, 0.87266, 0.61087, -2 * math.pi, -2 * math.pi, -2 * math.pi])
UPPER = np.array([2 * math.pi, 5.41052, 5.67232, 2 * math.pi, 2 * math.pi, 2 * math.pi])
CONTINUOUS = np.array([True, False, False, True, True, True])
# Velocity limits (rad/s): 36 deg/s for J1-J3, 48 deg/s for J4-J6 (reference/mico.md §2).
MAX_VELOCITY = np.array([0.6283, 0.6283, 0.6283, 0.8378, 0.8378, 0.8378])
# Motor efforts (N m), reference/mico.md §2.
EFFORT = np.array([40.0, 80.0, 40.0, 20.0, 20.0, 20.0])
FINGER_EFFORT = 2.0
FINGER_LIMIT = 1.51  # proximal 0-1.51 rad, reference/mico.md §2
TIP_LIMIT = 2.0  # distal 0-2.0 rad, reference/mico.md §2
FINGER_VELOCITY = 1.0  # rad/s, reference/mico.md §2

# HOME: shoulder facing +x (q1 = pi; J1 points down, reference/mico.md §1), upper arm leaning back,
# forearm folded up, hand turned down: every link frame has x <= 0, elbow to hand above 0.5 m, so
# nothing of the arm is between the camera (at +x, sim/layout.py) and the workspace. The arm reaches
# the workspace from here by swinging J2 forward. Chosen by us (reference/mico.md §4 has no
# factory home).
HOME = np.array([math.pi, 2.6, 1.75, 0.0, 3.0, 0.0])
FINGERS_OPEN = 0.0
# Finger pads: high friction so that closed fingers hold objects by friction alone.
FINGER_FRICTION = 2.0

# Finger geometry in the end-effector frame (reference/mico.md §3): the pivots sit 0.03095 m either
# side of the approach axis and 0.16 - 0.11482 m behind the EE origin; a straight finger is splayed
# 52.8 deg (pi/2 - 0.649262) from the approach axis at q = 0 and turns inwards by q; 0.088 m from
# pivot to tip (derived). The distal pad's inner face is 0.0025 m inside the finger's axis
# (this URDF).
FINGER_PIVOT_LATERAL = 0.03095
FINGER_PIVOT_BACK = 0.16 - 0.11482
FINGER_SPLAY = math.pi / 2 - 0.649262
FINGER_LENGTH = 0.088
FINGER_PAD = 0.0025


def finger_for_width(width: float, along: float = 0.078) -> tuple[float, float]:
    """Where straight fingers touch an object `width` m wide with the pad point `along` m from the
    pivot: (proximal angle q rad, clipped to the joint range; depth of that point beyond the EE
    origin along the approach, m). Wider than the open fingers reach gives q = 0."""
    half = 0.5 * width

    def lateral(theta: float) -> float:
        return FINGER_PIVOT_LATERAL + along * math.sin(theta) - FINGER_PAD * math.cos(theta)

    lo, hi = FINGER_SPLAY - FINGER_LIMIT, FINGER_SPLAY
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if lateral(mid) < half else (lo, mid)
    theta = 0.5 * (lo + hi)
    depth = -FINGER_PIVOT_BACK + along * math.cos(theta) + FINGER_PAD * math.sin(theta)
    return float(np.clip(FINGER_SPLAY - theta, 0.0, FINGER_LIMIT)), depth


def max_finger_width(along: float = 0.078) -> float:
    """Widest object (m) the open fingers' pads can span at `along` m from the pivot."""
    return 2.0 * (
        FINGER_PIVOT_LATERAL + along * math.sin(FINGER_SPLAY) - FINGER_PAD * math.cos(FINGER_SPLAY)
    )


@dataclass(frozen=True)
class MicoJoints:
    """pybullet joint indices of one loaded arm; the link index of a joint equals its child link."""

    arm: tuple[int, ...]
    fingers: tuple[int, int]
    tips: tuple[int, int]
    end_effector: int


def mico_joints(client_id: int, body: int) -> MicoJoints:
    """Looks the MICO's joints up by name in a loaded body."""
    by_name = {
        p.getJointInfo(body, j, physicsClientId=client_id)[1].decode(): j
        for j in range(p.getNumJoints(body, physicsClientId=client_id))
    }
    return MicoJoints(
        arm=tuple(by_name[n] for n in ARM_JOINT_NAMES),
        fingers=(by_name[FINGER_JOINT_NAMES[0]], by_name[FINGER_JOINT_NAMES[1]]),
        tips=(by_name[TIP_JOINT_NAMES[0]], by_name[TIP_JOINT_NAMES[1]]),
        end_effector=by_name[f"{PREFIX}joint_end_effector"],
    )


def load_mico(client_id: int) -> int:
    """Loads the arm with its base at the world origin on the table (z = 0), holding HOME, open."""
    body = p.loadURDF(
        str(URDF_PATH),
        basePosition=(0.0, 0.0, 0.0),
        useFixedBase=True,
        flags=p.URDF_USE_INERTIA_FROM_FILE,
        physicsClientId=client_id,
    )
    joints = mico_joints(client_id, body)
    for j, q in zip(joints.arm, HOME, strict=True):
        p.resetJointState(body, j, float(q), physicsClientId=client_id)
    for j in joints.fingers + joints.tips:
        p.resetJointState(body, j, FINGERS_OPEN, physicsClientId=client_id)
        p.changeDynamics(
            body,
            j,
            lateralFriction=FINGER_FRICTION,
            spinningFriction=0.05,
            frictionAnchor=True,
            physicsClientId=client_id,
        )
    p.setJointMotorControlArray(
        body,
        list(joints.arm),
        p.POSITION_CONTROL,
        targetPositions=HOME.tolist(),
        forces=EFFORT.tolist(),
        physicsClientId=client_id,
    )
    fingers = list(joints.fingers + joints.tips)
    p.setJointMotorControlArray(
        body,
        fingers,
        p.POSITION_CONTROL,
        targetPositions=[FINGERS_OPEN] * 4,
        forces=[FINGER_EFFORT] * 4,
        physicsClientId=client_id,
    )
    return body


def orientation_error(q_a: np.ndarray, q_b: np.ndarray) -> float:
    """Angle (rad) of the rotation between two quaternions (x y z w)."""
    d = abs(float(np.dot(q_a, q_b))) / float(np.linalg.norm(q_a) * np.linalg.norm(q_b))
    return 2.0 * math.acos(min(1.0, d))


def wrap_near(q: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Shifts q's continuous joints by multiples of 2 pi to lie nearest reference, within limits."""
    out = q.copy()
    for i in np.flatnonzero(CONTINUOUS):
        out[i] = reference[i] + math.remainder(q[i] - reference[i], 2 * math.pi)
        if out[i] > UPPER[i]:
            out[i] -= 2 * math.pi
        if out[i] < LOWER[i]:
            out[i] += 2 * math.pi
    return out


@dataclass(frozen=True)
class IKConfig:
    """IK tolerances: the position (m) and orientation (rad) errors a solution must meet (by FK)."""

    position_tolerance: float = 0.005
    orientation_tolerance: float = math.radians(3.0)
    refinements: int = 8
    iterations: int = 100
    random_seeds: int = 24

    def __post_init__(self) -> None:
        if not 0 < self.position_tolerance < 0.01:
            raise ValueError(
                f"position_tolerance {self.position_tolerance} must be in (0, 0.01) metres"
            )
        if not 0 < self.orientation_tolerance < 0.2:
            raise ValueError(
                f"orientation_tolerance {self.orientation_tolerance} must be in (0, 0.2) rad"
            )
        if self.refinements < 1 or self.iterations < 1 or self.random_seeds < 0:
            raise ValueError("refinements and iterations must be >= 1 and random_seeds >= 0")


# Extra IK seeds, tried after the caller's: arm bodies (q2..q6) leaning towards the target, the
# shoulder turned to face it (q1 = pi - azimuth: J1 points down, reference/mico.md §1).
SEED_BODIES = (
    np.array([3.8, 1.3, 0.0, 2.2, 0.0]),
    np.array([4.2, 1.6, 0.0, 2.5, 0.0]),
    np.array([4.4, 2.0, 0.0, 2.0, 0.0]),
    np.array([4.0, 1.2, 3.14, 4.0, 0.0]),
)


# Random IK seeds are drawn in these bounds (continuous joints over one turn).
SEED_LOWER = np.array([-math.pi, LOWER[1], LOWER[2], -math.pi, -math.pi, -math.pi])
SEED_UPPER = np.array([math.pi, UPPER[1], UPPER[2], math.pi, math.pi, math.pi])


def seeds_towards(position: np.ndarray) -> list[np.ndarray]:
    """IK seeds with the shoulder facing the target position (3,)."""
    q1 = math.pi - math.atan2(float(position[1]), float(position[0]))
    return [np.concatenate([[q1], body]) for body in SEED_BODIES]


class Kinematics:
    """FK and IK of the MICO in a private pybullet client, so queries never disturb the world."""

    def __init__(self, config: IKConfig | None = None) -> None:
        self.config = config or IKConfig()
        self._client = p.connect(p.DIRECT)
        self._body = p.loadURDF(str(URDF_PATH), useFixedBase=True, physicsClientId=self._client)
        self.joints = mico_joints(self._client, self._body)
        movable = [
            j
            for j in range(p.getNumJoints(self._body, physicsClientId=self._client))
            if p.getJointInfo(self._body, j, physicsClientId=self._client)[2] != p.JOINT_FIXED
        ]
        # Arm joints come first in the URDF, so the IK vectors are arm (6) then fingers/tips (4).
        if tuple(movable[:6]) != self.joints.arm:
            raise RuntimeError(f"{URDF_PATH} has its arm joints out of order: {movable}")
        self._n_movable = len(movable)
        self._finger_joints = movable[6:]

    def close(self) -> None:
        """Disconnects the private client."""
        if p.isConnected(self._client):
            p.disconnect(self._client)

    def _set(self, q: np.ndarray) -> None:
        for j, v in zip(self.joints.arm, q, strict=True):
            p.resetJointState(self._body, j, float(v), physicsClientId=self._client)

    def fk(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End-effector pose for joint angles q (6,): (position (3,), quaternion (4,) x y z w)."""
        self._set(np.asarray(q, dtype=float))
        state = p.getLinkState(
            self._body,
            self.joints.end_effector,
            computeForwardKinematics=True,
            physicsClientId=self._client,
        )
        return np.array(state[4]), np.array(state[5])

    def link_positions(self, q: np.ndarray) -> np.ndarray:
        """World positions (L, 3) of every link frame for joint angles q (for clearance checks)."""
        self._set(np.asarray(q, dtype=float))
        n = p.getNumJoints(self._body, physicsClientId=self._client)
        states = p.getLinkStates(
            self._body, list(range(n)), computeForwardKinematics=True, physicsClientId=self._client
        )
        return np.array([s[4] for s in states])

    def pose_error(
        self, q: np.ndarray, position: np.ndarray, orientation: np.ndarray
    ) -> tuple[float, float]:
        """Position (m) and orientation (rad) error of FK(q) against a target pose."""
        pos, orn = self.fk(q)
        return float(np.linalg.norm(pos - position)), orientation_error(orn, orientation)

    def ik(
        self,
        position: np.ndarray,
        orientation: np.ndarray,
        seed: np.ndarray | None = None,
        random_seeds: int | None = None,
    ) -> np.ndarray | None:
        """Joint angles (6,) reaching the pose within the tolerances, near the seed; None if none.

        pybullet's IK from the seed first (which keeps paths continuous); failing that, from seeds
        with the shoulder facing the target, then from `random_seeds` random seeds (default from
        the config; a fixed generator, so answers are deterministic), keeping the one nearest
        the seed.
        """
        position = np.asarray(position, dtype=float)
        orientation = np.asarray(orientation, dtype=float)
        start = HOME if seed is None else np.asarray(seed, dtype=float)
        q = self._solve_from(position, orientation, start)
        if q is not None:
            return q
        rng = np.random.default_rng(0)
        found: list[np.ndarray] = []
        facing = seeds_towards(position)
        n_random = self.config.random_seeds if random_seeds is None else random_seeds
        for i in range(len(facing) + n_random):
            s = facing[i] if i < len(facing) else rng.uniform(SEED_LOWER, SEED_UPPER)
            q = self._solve_from(position, orientation, s)
            if q is not None:
                found.append(wrap_near(q, start))
                if len(found) >= 3:
                    break
        if not found:
            return None
        return min(found, key=lambda c: float(np.abs(c - start).sum()))

    def track(
        self, position: np.ndarray, orientation: np.ndarray, seed: np.ndarray
    ) -> np.ndarray | None:
        """Joint angles (6,) for a pose close to the seed's (a step along a path), by plain
        damped least squares from the seed and checked by FK; None if that does not converge."""
        return self._refine(np.asarray(position, float), np.asarray(orientation, float), seed, seed)

    def _solve_from(
        self, position: np.ndarray, orientation: np.ndarray, seed: np.ndarray
    ) -> np.ndarray | None:
        n_extra = self._n_movable - 6
        lower = list(LOWER) + [0.0] * n_extra
        upper = list(UPPER) + [FINGER_LIMIT, TIP_LIMIT, FINGER_LIMIT, TIP_LIMIT]
        self._set(seed)
        # First a solution near the seed (null space: joint limits, seed as rest pose), then
        # plain damped least squares from there until FK meets the tolerances.
        sol = p.calculateInverseKinematics(
            self._body,
            self.joints.end_effector,
            position.tolist(),
            orientation.tolist(),
            lowerLimits=lower,
            upperLimits=upper,
            jointRanges=[u - lo for u, lo in zip(upper, lower, strict=True)],
            restPoses=list(seed) + [0.0] * n_extra,
            maxNumIterations=self.config.iterations,
            residualThreshold=1e-5,
            physicsClientId=self._client,
        )
        return self._refine(position, orientation, np.array(sol[:6]), seed)

    def _refine(
        self, position: np.ndarray, orientation: np.ndarray, start: np.ndarray, seed: np.ndarray
    ) -> np.ndarray | None:
        cfg = self.config
        q = np.asarray(start, float)
        for _ in range(cfg.refinements):
            self._set(q)
            sol = p.calculateInverseKinematics(
                self._body,
                self.joints.end_effector,
                position.tolist(),
                orientation.tolist(),
                maxNumIterations=cfg.iterations,
                residualThreshold=1e-6,
                physicsClientId=self._client,
            )
            q = wrap_near(np.array(sol[:6]), seed)
            pos_err, orn_err = self.pose_error(q, position, orientation)
            if pos_err < cfg.position_tolerance and orn_err < cfg.orientation_tolerance:
                within = bool(np.all(q >= LOWER) and np.all(q <= UPPER))
                return q if within else None
        return None
