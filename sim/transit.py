"""Collision-free ways for the arm between poses: to a goal (straight, gliding, or up, across and
down), to a carry pose after a lift, and back off after letting go. Planning only: every check
poses the arm and puts it back (`sim.motion.Arm.first_collision`); nothing is stepped here.
Positions are world metres, quaternions x y z w, angles rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from sim.mico import HOME, Kinematics, orientation_error
from sim.motion import Arm, Attached
from sim.world import World

# Carry poses (radius from the base axis, height of the EE, m) tried after a lift: high and near
# the base, where the camera (sim/layout.py) sees little or nothing of the held object. Level hands
# cannot be at 0.2-0.3 m radius below about 0.4 m (IK), so forward holds go higher.
CARRY_FORWARD = ((0.2, 0.5), (0.3, 0.45), (0.1, 0.5))
CARRY_TOP_DOWN = ((0.22, 0.40), (0.28, 0.36), (0.2, 0.33))
HELD_SWING = math.radians(30)  # most a held object may tilt on the way beyond its end tilts
CARRY_TILT = math.radians(30)  # most the hand may turn away from its grip orientation on the way
# Shares of the approach distance a forward grip backs off by after letting go, tried in turn: the
# whole way swung the forearm into a bowl beside it (then it goes straight up).
BACK_OFF_SHARES = (1.0, 0.6, 0.35)
# Sideways offsets (m) of the point a way around an obstacle passes, tried in turn.
AROUND = (0.1, -0.1, 0.2, -0.2)
# m the hand rises straight up on its way home, tried in turn where the direct way is not free: an
# arm stretched out low may rise only a little in its IK branch (2 cm over a box 0.5 m out).
HOME_RISES = (0.15, 0.08, 0.04, 0.02)
Path = np.ndarray  # (N, 6) joint angles, rad


@dataclass(frozen=True)
class NoWay:
    """Why no way was found: a clause ("the way is blocked by the red cup"), and the body that
    blocked it, if one did."""

    reason: str
    blocked_by: int | None = None
    at_goal: bool = False  # blocked at the goal pose itself (found by one check, not a search)


def approach_axis(orientation: np.ndarray) -> np.ndarray:
    """The hand's approach direction (its z axis) in the world for an EE orientation."""
    return np.array(p.getMatrixFromQuaternion(list(orientation))).reshape(3, 3)[:, 2]


class Transit:
    """Plans the arm's ways in one world. clearance: m kept above nearby objects when rising over
    them; near_radius: m around a point within which objects count as nearby."""

    def __init__(
        self, world: World, arm: Arm, kin: Kinematics, clearance: float, near_radius: float
    ) -> None:
        self.world = world
        self.arm = arm
        self.kin = kin
        self.clearance = clearance
        self.near_radius = near_radius

    def to(
        self,
        q_now: np.ndarray,
        goal: np.ndarray,
        orientation: np.ndarray,
        q_goal: np.ndarray,
        obstacles: list[int],
        attached: Attached | None,
        fingers: tuple[float, float] | None = None,
    ) -> Path | NoWay:
        """A collision-free joint path from q_now to q_goal (at the pose goal), or why there is
        none: where the arm or the held object touches something at q_goal, blocked there
        (`NoWay.at_goal`, no way searched); else straight in joint space, else gliding there,
        else up from where the hand is, across (in joint space or gliding) and down onto the
        goal, as low as is free, else around what stands in the way (through a point beside the
        straight way). A held
        object must not swing more than HELD_SWING beyond its tilt at either end. fingers: as
        they will be on the way (default: as they are)."""
        arm = self.arm
        # Every way ends where the arm and what it holds are at the goal: touching something
        # there, none is free (one pose checked, not the ways searched).
        hit = arm.first_collision(np.array([q_goal]), obstacles, attached, fingers=fingers)
        if hit is not None:
            return NoWay(f"the way is blocked by {self.world.name_of(hit)}", hit, at_goal=True)
        start = self.kin.fk(q_now)
        blocked: list[int] = []

        def free(path: Path | None) -> bool:
            if path is None:
                return False
            if attached is not None and not self.stays_upright(path, attached):
                return False
            hit = arm.first_collision(path, obstacles, attached, fingers=fingers)
            if hit is not None:
                blocked.append(hit)
            return hit is None

        direct = np.array([q_now, q_goal])
        if free(direct):
            return direct
        glide = arm.glide(q_now, start, (goal, orientation))
        if free(glide):
            assert glide is not None
            return glide
        top = max(
            self.world.top_near(goal, self.near_radius),
            self.world.top_near(start[0], self.near_radius),
        )
        heights = (
            goal[2] + 0.08,
            top + self.clearance + 0.06,
            max(start[0][2], goal[2]) + 0.15,
        )
        for z in sorted(heights):
            above = np.array([goal[0], goal[1], max(goal[2], z)])
            q_above = self.kin.ik(above, orientation, seed=q_goal, random_seeds=0)
            down = None if q_above is None else arm.line(q_above, above, goal, orientation)
            if down is None:
                continue
            risen = np.array([start[0][0], start[0][1], max(start[0][2], z)])
            up = arm.line(q_now, start[0], risen, start[1]) if z > start[0][2] + 0.01 else None
            starts = [(np.array([q_now]), start[0])]
            if up is not None:
                starts.insert(0, (up, risen))
            for first, corner in starts:
                across = arm.glide(first[-1], (corner, start[1]), (above, orientation))
                for path in (
                    np.vstack([first, down]),
                    None if across is None else np.vstack([first, across[1:], down[1:]]),
                ):
                    if free(path):
                        assert path is not None
                        return path
        # Around what stands in the way: through a point beside the straight way's middle, at
        # the higher end's height or a little above it, gliding there and on to the goal.
        middle = (start[0] + goal) / 2.0
        along = goal[:2] - start[0][:2]
        side = np.array([-along[1], along[0], 0.0]) / max(1e-9, float(np.linalg.norm(along)))
        turn_half = np.array(p.getQuaternionSlerp(start[1].tolist(), orientation.tolist(), 0.5))
        high = max(start[0][2], goal[2])
        for offset in AROUND:
            for rise in (0.0, 0.05):
                via = np.array([*(middle + offset * side)[:2], high + rise])
                leg1 = arm.glide(q_now, start, (via, turn_half))
                if leg1 is None:
                    continue
                leg2 = arm.glide(leg1[-1], (via, turn_half), (goal, orientation))
                if leg2 is None or np.max(np.abs(leg2[-1] - q_goal)) > 0.05:
                    continue
                path = np.vstack([leg1, leg2[1:]])
                if free(path):
                    return path
        if blocked:
            return NoWay(f"the way is blocked by {self.world.name_of(blocked[0])}", blocked[0])
        return NoWay("no way keeps the held object upright")

    def stays_upright(self, path: Path, held: Attached) -> bool:
        """Whether the held object's tilt along the path stays within HELD_SWING of the larger
        of its tilts at the two ends (so it does not swing in the grip)."""

        def tilt(q: np.ndarray) -> float:
            _, ee_orn = self.kin.fk(q)
            _, orn = p.multiplyTransforms((0, 0, 0), ee_orn, (0, 0, 0), held.orientation)
            return math.acos(min(1.0, abs(p.getMatrixFromQuaternion(orn)[8])))

        dense = self.arm.densify(path)
        limit = max(tilt(dense[0]), tilt(dense[-1])) + HELD_SWING
        return all(tilt(q) <= limit for q in dense[1:-1:2])

    def carry(
        self,
        q_lifted: np.ndarray,
        orientation: np.ndarray,
        held: Attached,
        object_id: int,
        fingers: tuple[float, float],
    ) -> Path | None:
        """A joint path from the lifted pose to a carry pose high and near the base, where the
        held object is (mostly) above the camera's view, keeping the hand's orientation within
        CARRY_TILT on the way (so the object stays upright); None where there is none (the arm
        then stays where it lifted)."""
        pos, _ = self.kin.fk(q_lifted)
        azimuth = math.atan2(pos[1], pos[0])
        poses = CARRY_FORWARD if abs(approach_axis(orientation)[2]) < 0.7 else CARRY_TOP_DOWN
        for radius, height in poses:
            goal = np.array([radius * math.cos(azimuth), radius * math.sin(azimuth), height])
            q = self.kin.ik(goal, orientation, seed=q_lifted, random_seeds=0)
            if q is None:
                continue
            path = np.array([q_lifted, q])
            dense = self.arm.densify(path)
            tilt = max(orientation_error(self.kin.fk(c)[1], orientation) for c in dense[::4])
            if tilt > CARRY_TILT:
                continue
            hit = self.arm.first_collision(
                path, self.world.obstacles(object_id), held, fingers=fingers
            )
            if hit is None:
                return path
        return None

    def back_off(self, distance: float, *exclude: int) -> Path | None:
        """The path away from where the hand is now, after letting go: up from a top-down grip;
        from a forward one back along its approach, less far (BACK_OFF_SHARES) where the arm would
        come near another object on the way, else straight up; where none is free, straight up
        all the same (a rehearsal judges what it touches); None only where IK finds no way. The
        excluded objects (the one let go) are not obstacles."""
        q_now = self.arm.q()
        pos, orn = self.kin.fk(q_now)
        approach = approach_axis(orn)
        up = pos + np.array([0.0, 0.0, distance])
        aways = [up]
        if abs(approach[2]) < 0.7:
            aways = [pos - share * distance * approach for share in BACK_OFF_SHARES] + [up]
        obstacles = self.world.obstacles(*exclude)
        lines = [self.arm.line(q_now, pos, away, orn) for away in aways]
        for back in lines:
            if back is not None and self.arm.first_collision(back, obstacles) is None:
                return back
        return lines[-1]

    def home(
        self, q_now: np.ndarray, obstacles: list[int], attached: Attached | None
    ) -> list[Path] | None:
        """The legs of a way from q_now to HOME: straight in joint space, else straight up by one
        of HOME_RISES and from there on to HOME; None where none is free. Rising, the hand may
        leave what it touches where it starts (what it just let go of, a rim), touching it no
        more after the first step, and from there keep nearer to it than the usual clearance."""
        arm = self.arm
        if arm.first_collision(np.array([q_now, HOME]), obstacles, attached) is None:
            return [np.array([q_now, HOME])]
        touching: list[int] = []
        while (hit := arm.first_collision(np.array([q_now, q_now]), [
                b for b in obstacles if b not in touching], attached)) is not None:  # fmt: skip
            touching.append(hit)
        pos, orn = arm.ee_pose()
        for rise in HOME_RISES:
            up = arm.line(q_now, pos, pos + np.array([0.0, 0.0, rise]), orn)
            if up is None:
                continue
            away = [b for b in obstacles if b not in touching]
            if arm.first_collision(up, away, attached) is not None:
                continue
            # Away from it at once (off a block's top), not sliding along it (fingers round a
            # bottle would drag it up).
            if arm.first_collision(up[1:], touching, attached, 0.0) is not None:
                continue
            # On from there as any way goes (`to`), clear of all but what it is still near, and
            # never into that (a sweep through a bottle just let go knocked it off the plate).
            still = [b for b in touching if arm.first_collision(up[-1:], [b], attached) is not None]
            goal, orn_home = self.kin.fk(HOME)
            away = [b for b in obstacles if b not in still]
            rest = self.to(up[-1], goal, orn_home, HOME, away, attached)
            if (
                isinstance(rest, NoWay)
                or arm.first_collision(rest[1:], still, attached, 0.0) is not None
            ):
                continue
            return [up, rest]
        return None
