"""Arm motion in a world: velocity-limited joint trajectories, straight Cartesian lines by IK,
collision checks of planned paths, and execution through pybullet's joint motors (no teleporting).

Paths are (N, 6) float64 arrays of arm joint angles (rad); positions are world metres.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p

from sim.mico import (
    EFFORT,
    FINGER_EFFORT,
    FINGER_LIMIT,
    FINGER_VELOCITY,
    MAX_VELOCITY,
    TIP_LIMIT,
    Kinematics,
    mico_joints,
)

GLIDE_TURN_STEP = 0.05  # rad the hand turns between IK waypoints of a glide


@dataclass(frozen=True)
class MotionConfig:
    """How the arm moves. speed: multiple of the real joint velocity limits (reference/mico.md §2)
    the simulated arm runs at (simulated time); the rest are planning and tracking tolerances."""

    speed: float = 2.0
    line_step: float = 0.01  # m between IK waypoints of a Cartesian line
    max_joint_jump: float = 0.35  # rad between consecutive waypoints of a Cartesian line
    check_step: float = 0.04  # rad, largest joint change between collision-checked configurations
    clearance: float = 0.004  # m kept from obstacles by the collision check
    track_tolerance: float = 0.002  # rad, tracking error at which a move counts as arrived
    settle_steps: int = 120  # most extra steps spent arriving after a trajectory ends
    position_gain: float = 0.3
    velocity_gain: float = 1.0

    def __post_init__(self) -> None:
        if not 0.1 <= self.speed <= 10.0:
            raise ValueError(f"speed {self.speed} must be in [0.1, 10] times the real limits")
        if not 0.001 <= self.line_step <= 0.05:
            raise ValueError(f"line_step {self.line_step} must be in [0.001, 0.05] m")
        if self.check_step <= 0 or self.clearance < 0 or self.track_tolerance <= 0:
            raise ValueError("check_step and track_tolerance must be > 0, clearance >= 0")


@dataclass(frozen=True)
class Attached:
    """A held body and its pose in the end-effector frame (position (3,), quaternion (4,))."""

    body: int
    position: np.ndarray
    orientation: np.ndarray


def smooth_samples(path: np.ndarray, max_velocity: np.ndarray, dt: float) -> np.ndarray:
    """Samples (T, 6) every dt seconds along a path (N, 6), starting and ending at rest.

    Each segment gets the time its slowest joint needs at max_velocity (rad/s); the whole path is
    then retimed by a cubic ease (peak speed 1.5 times the mean), so 1.5 x that time in total.
    """
    path = np.asarray(path, dtype=float)
    seg = np.max(np.abs(np.diff(path, axis=0)) / max_velocity, axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    if arc[-1] <= 0:
        return path[-1:].copy()
    total = 1.5 * arc[-1]
    n = max(2, math.ceil(total / dt) + 1)
    tau = np.linspace(0.0, 1.0, n)
    s = arc[-1] * (3 * tau**2 - 2 * tau**3)
    return np.stack([np.interp(s, arc, path[:, i]) for i in range(path.shape[1])], axis=1)


class Arm:
    """The MICO of one world: reads its state, plans lines, checks paths, moves it by its motors."""

    def __init__(
        self,
        client: int,
        body: int,
        kinematics: Kinematics,
        config: MotionConfig | None = None,
    ) -> None:
        self.client = client
        self.body = body
        self.kin = kinematics
        self.config = config or MotionConfig()
        self.joints = mico_joints(client, body)
        self.dt = float(p.getPhysicsEngineParameters(physicsClientId=client)["fixedTimeStep"])
        self.steps = 0  # simulation steps taken by this arm, for timing
        # The motor commands last given (pybullet keeps them, but a saved state does not):
        # "arm": (q, qd), "fingers": (targets (4,), forces (4,)); see `reissue`.
        self.commands: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    # --- state ---------------------------------------------------------------------------------

    def q(self) -> np.ndarray:
        """Current arm joint angles (6,) rad."""
        states = p.getJointStates(self.body, list(self.joints.arm), physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def fingers(self) -> np.ndarray:
        """Current proximal finger angles (2,) rad (0 open, 1.51 closed)."""
        states = p.getJointStates(self.body, list(self.joints.fingers), physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Actual end-effector pose in the world: (position (3,), quaternion (4,) x y z w)."""
        state = p.getLinkState(
            self.body,
            self.joints.end_effector,
            computeForwardKinematics=True,
            physicsClientId=self.client,
        )
        return np.array(state[4]), np.array(state[5])

    def finger_links(self) -> tuple[set[int], set[int]]:
        """Link indices of finger 1 (proximal, distal) and of finger 2."""
        (f1, f2), (t1, t2) = self.joints.fingers, self.joints.tips
        return {f1, t1}, {f2, t2}

    # --- planning ------------------------------------------------------------------------------

    def line(
        self, q_start: np.ndarray, start: np.ndarray, end: np.ndarray, orientation: np.ndarray
    ) -> np.ndarray | None:
        """Joint path (N, 6) moving the end effector on a straight line at a fixed orientation,
        from q_start (which must be at `start`) to `end`; None where IK fails or the arm flips."""
        orn = np.asarray(orientation, float)
        return self.glide(q_start, (np.asarray(start, float), orn), (np.asarray(end, float), orn))

    def glide(
        self,
        q_start: np.ndarray,
        start: tuple[np.ndarray, np.ndarray],
        end: tuple[np.ndarray, np.ndarray],
        as_far_as_it_goes: bool = False,
    ) -> np.ndarray | None:
        """Joint path (N, 6) moving the end effector from the pose `start` (where q_start is) to
        the pose `end`, (position (3,), quaternion (4,)) each, on a straight line while turning
        evenly (slerp); None where IK fails or the arm flips on the way (as_far_as_it_goes: the
        path up to there, None only where not one step can be made)."""
        (p0, o0), (p1, o1) = start, end
        turn = 2.0 * math.acos(min(1.0, abs(float(np.dot(o0, o1)))))
        n = max(
            1,
            math.ceil(float(np.linalg.norm(p1 - p0)) / self.config.line_step),
            math.ceil(turn / GLIDE_TURN_STEP),
        )
        path = [np.asarray(q_start, float)]
        for t in np.linspace(0.0, 1.0, n + 1)[1:]:
            orn = np.array(p.getQuaternionSlerp(o0.tolist(), o1.tolist(), float(t)))
            q = self.kin.track(p0 + t * (p1 - p0), orn, path[-1])
            if q is None or np.max(np.abs(q - path[-1])) > self.config.max_joint_jump:
                return np.array(path) if as_far_as_it_goes and len(path) > 1 else None
            path.append(q)
        return np.array(path)

    def densify(self, path: np.ndarray) -> np.ndarray:
        """The path (N, 6) with configurations inserted so no joint moves more than check_step."""
        out = [path[0]]
        for a, b in zip(path[:-1], path[1:], strict=True):
            k = max(1, math.ceil(float(np.max(np.abs(b - a))) / self.config.check_step))
            out.extend(a + (b - a) * t for t in np.linspace(0.0, 1.0, k + 1)[1:])
        return np.array(out)

    def first_collision(
        self,
        path: np.ndarray,
        obstacles: Sequence[int],
        attached: Attached | None = None,
        clearance: float | None = None,
        fingers: tuple[float, float] | None = None,
    ) -> int | None:
        """The first obstacle body that the arm (its base aside) or the attached body would come
        within `clearance` (default from the config) of along the path, or None when it is clear.
        An attached body must
        also keep clear of the arm itself, the hand holding it aside (the arm's id is returned).
        fingers: (proximal, distal) angles (rad) the fingers will have along the path, if they
        differ from now.

        The arm is posed by resetting its joints (and the attached body by resetting its pose),
        then everything is put back exactly as it was; no simulation step is taken.
        """
        c, body = self.client, self.body
        gap = self.config.clearance if clearance is None else clearance
        all_joints = list(range(p.getNumJoints(body, physicsClientId=c)))
        saved = p.getJointStates(body, all_joints, physicsClientId=c)
        held = None
        if attached is not None:
            held = (
                p.getBasePositionAndOrientation(attached.body, physicsClientId=c),
                p.getBaseVelocity(attached.body, physicsClientId=c),
            )
        try:
            if fingers is not None:
                for j in self.joints.fingers:
                    p.resetJointState(body, j, fingers[0], physicsClientId=c)
                for j in self.joints.tips:
                    p.resetJointState(body, j, fingers[1], physicsClientId=c)
            for q in self.densify(np.asarray(path, float)):
                for j, v in zip(self.joints.arm, q, strict=True):
                    p.resetJointState(body, j, float(v), physicsClientId=c)
                hit = self._touching(body, obstacles, gap, skip_base=True)
                if hit is None and attached is not None:
                    self._pose_attached(attached)
                    hit = self._touching(attached.body, obstacles, gap, skip_base=False)
                    if hit is None and self._touches_arm(attached.body, gap):
                        hit = body
                if hit is not None:
                    return hit
            return None
        finally:
            for j, s in zip(all_joints, saved, strict=True):
                p.resetJointState(body, j, s[0], s[1], physicsClientId=c)
            if attached is not None and held is not None:
                (pos, orn), (lin, ang) = held
                p.resetBasePositionAndOrientation(attached.body, pos, orn, physicsClientId=c)
                p.resetBaseVelocity(attached.body, lin, ang, physicsClientId=c)

    def _pose_attached(self, attached: Attached) -> None:
        ee_pos, ee_orn = self.ee_pose()
        pos, orn = p.multiplyTransforms(
            ee_pos.tolist(),
            ee_orn.tolist(),
            attached.position.tolist(),
            attached.orientation.tolist(),
        )
        p.resetBasePositionAndOrientation(attached.body, pos, orn, physicsClientId=self.client)

    def _touches_arm(self, held: int, gap: float) -> bool:
        """Whether a held body comes near any arm link but the hand and fingers that hold it."""
        hand = {self.joints.arm[-1], self.joints.end_effector, *self.joints.fingers}
        hand |= set(self.joints.tips)
        points = p.getClosestPoints(held, self.body, gap, physicsClientId=self.client)
        return any(pt[4] not in hand for pt in points)

    def _touching(
        self, body: int, obstacles: Sequence[int], gap: float, skip_base: bool
    ) -> int | None:
        for other in obstacles:
            points = p.getClosestPoints(body, other, gap, physicsClientId=self.client)
            if any(not (skip_base and pt[3] == -1) for pt in points):
                return other
        return None

    # --- execution -----------------------------------------------------------------------------

    def _step(self) -> None:
        p.stepSimulation(physicsClientId=self.client)
        self.steps += 1

    def _command(self, q: np.ndarray, qd: np.ndarray) -> None:
        cfg = self.config
        self.commands["arm"] = (np.array(q, float), np.array(qd, float))
        p.setJointMotorControlArray(
            self.body,
            list(self.joints.arm),
            p.POSITION_CONTROL,
            targetPositions=q.tolist(),
            targetVelocities=qd.tolist(),
            forces=EFFORT.tolist(),
            positionGains=[cfg.position_gain] * 6,
            velocityGains=[cfg.velocity_gain] * 6,
            physicsClientId=self.client,
        )

    def move(self, path: np.ndarray) -> float:
        """Drives the arm along a joint path (N, 6) within the velocity limits times speed, then
        waits (at most settle_steps) to arrive; returns the final largest joint error (rad)."""
        path = np.asarray(path, float)
        samples = smooth_samples(path, MAX_VELOCITY * self.config.speed, self.dt)
        velocities = np.gradient(samples, self.dt, axis=0) if len(samples) > 1 else samples * 0
        for q, qd in zip(samples, velocities, strict=True):
            self._command(q, qd)
            self._step()
        goal = samples[-1]
        zero = np.zeros(6)
        for _ in range(self.config.settle_steps):
            error = float(np.max(np.abs(self.q() - goal)))
            if error < self.config.track_tolerance:
                return error
            self._command(goal, zero)
            self._step()
        return float(np.max(np.abs(self.q() - goal)))

    def move_until(self, path: np.ndarray, stop: Callable[[], bool], speed: float = 1.0) -> bool:
        """Drives the arm along a joint path as `move` does at `speed` times its pace, asking
        `stop()` after every step; the first time it answers True the arm is held where it is.
        Returns whether it stopped so (False: the path's end was reached first)."""
        path = np.asarray(path, float)
        samples = smooth_samples(path, MAX_VELOCITY * self.config.speed * speed, self.dt)
        velocities = np.gradient(samples, self.dt, axis=0) if len(samples) > 1 else samples * 0
        for q, qd in zip(samples, velocities, strict=True):
            self._command(q, qd)
            self._step()
            if stop():
                self._command(self.q(), np.zeros(6))
                return True
        self.move(samples[-1:])
        return stop()

    def hold(self, steps: int) -> None:
        """Keeps the arm where it is commanded for some simulation steps."""
        for _ in range(steps):
            self._step()

    def set_fingers(self, proximal: float, distal: float, force: float = FINGER_EFFORT) -> None:
        """Commands both fingers' proximal and distal joints (rad) with at most `force` N m."""
        proximal = float(np.clip(proximal, 0.0, FINGER_LIMIT))
        distal = float(np.clip(distal, 0.0, TIP_LIMIT))
        self._command_fingers(np.array([proximal, proximal, distal, distal]), force)

    def _command_fingers(self, targets: np.ndarray, force: float) -> None:
        forces = np.full(4, force)
        self.commands["fingers"] = (np.array(targets, float), forces)
        p.setJointMotorControlArray(
            self.body,
            list(self.joints.fingers + self.joints.tips),
            p.POSITION_CONTROL,
            targetPositions=targets.tolist(),
            forces=forces.tolist(),
            physicsClientId=self.client,
        )

    def reissue(self, commands: dict[str, tuple[np.ndarray, np.ndarray]]) -> None:
        """Gives the motors these commands again (after pybullet restores a saved state, which
        keeps the last ones given); `commands` is a copy of `self.commands` from then."""
        if "arm" in commands:
            self._command(*commands["arm"])
        if "fingers" in commands:
            targets, forces = commands["fingers"]
            self._command_fingers(targets, float(forces[0]))
        self.commands.clear()
        self.commands.update(commands)

    def move_fingers(
        self, proximal: float | np.ndarray, distal: float, force: float = FINGER_EFFORT
    ) -> None:
        """Moves the fingers to the given angles at the finger velocity (times speed); proximal:
        one angle for both fingers, or one each (2,)."""
        joints = list(self.joints.fingers + self.joints.tips)
        now = np.array(
            [s[0] for s in p.getJointStates(self.body, joints, physicsClientId=self.client)]
        )
        goal = np.concatenate([np.broadcast_to(np.asarray(proximal, float), (2,)), [distal] * 2])
        rate = FINGER_VELOCITY * self.config.speed * self.dt
        n = max(1, math.ceil(float(np.max(np.abs(goal - now))) / rate))
        for t in np.linspace(0.0, 1.0, n + 1)[1:]:
            target = now + t * (goal - now)
            self._command_fingers(target, force)
            self._step()
        self.hold(int(0.1 / self.dt))

    def close_fingers(
        self, proximal: float, distal: float, force: float, max_time: float = 2.0
    ) -> np.ndarray:
        """Closes towards the given angles with at most `force` N m until the fingers stop (on an
        object or at the goal); returns the proximal angles (2,) where they stopped."""
        joints = list(self.joints.fingers + self.joints.tips)
        rate = FINGER_VELOCITY * self.config.speed
        now = np.array(
            [s[0] for s in p.getJointStates(self.body, joints, physicsClientId=self.client)]
        )
        goal = np.array([proximal, proximal, distal, distal])
        still = 0
        for k in range(int(max_time / self.dt)):
            t = (k + 1) * self.dt * rate
            target = now + np.clip(goal - now, -t, t)
            self._command_fingers(target, force)
            self._step()
            speeds = [
                s[1] for s in p.getJointStates(self.body, joints, physicsClientId=self.client)
            ]
            reached = bool(np.all(np.abs(target - goal) < 1e-9))
            still = still + 1 if reached and max(abs(v) for v in speeds) < 0.05 else 0
            if still >= 10:
                break
        return self.fingers()
