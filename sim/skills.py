"""Robot skills over a `sim.world.World`: pick, place, point at, go home, each checked physically.

    with World(SceneConfig(seed=3)) as world:
        robot = Robot(world)
        print(robot.pick(2), robot.place(5))

Grasps follow the paper's rule (reference/seed-paper.tex, "Manipulator Experiments"): an object
too wide or too short for the gripper is taken top-down, any other from the front (approaching
horizontally from the robot's side). Fingers hold by friction alone: no constraint, no teleport.
Every motion is planned whole (IK and collision checks) before the arm moves, so a skill that
cannot be done leaves the arm where it was.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from sim.errors import SimError
from sim.grasps import (
    FORWARD,
    MIN_HEIGHT,
    RIM_WALL,
    RIMMED,
    TOP_DOWN,
    Grasp,
    GraspConfig,
    candidates,
    downwards,
    fits,
    frame,
    grasp_kind,
    horizontal,
    wall_radius,
)
from sim.mico import FINGER_EFFORT, FINGER_LIMIT, HOME, Kinematics, orientation_error
from sim.motion import Arm, Attached, MotionConfig
from sim.objects import ObjectSpec, local_corners
from sim.scene import SceneConfig
from sim.support import (
    IN,
    ON,
    STANDING,
    check_support,
    outline_radius,
    place_relation,
    poses,
    refusal,
)
from sim.world import World

TARGET_CLEARANCE = 0.001  # m the open fingers keep from the object on their way in
PUSHES = "the open fingers would push the object"
WIDER_MARGIN = 0.02  # m per side a top-down grasp opens to when its usual preshape would push
# Carry poses (radius from the base axis, height of the EE, m) tried after a lift: high and near
# the base, where the camera (sim/layout.py) sees little or nothing of the held object. Level hands
# cannot be at 0.2-0.3 m radius below about 0.4 m (IK), so forward holds go higher.
CARRY_FORWARD = ((0.2, 0.5), (0.3, 0.45), (0.1, 0.5))
CARRY_TOP_DOWN = ((0.22, 0.40), (0.28, 0.36), (0.2, 0.33))
HELD_SWING = math.radians(30)  # most a held object may tilt on the way beyond its end tilts
CARRY_TILT = math.radians(30)  # most the hand may turn away from its grip orientation on the way
# Turns (rad) about the vertical tried for the held object when placing, after the one that keeps
# the grip facing the same way relative to the robot.
PLACE_TURNS = (0.0, 0.3, -0.3, 0.6, -0.6, 1.0, -1.0, 1.5, -1.5, math.pi)
PLACE_LEANS = (0.0, 0.3, 0.55)  # rad the hand-and-object may lean outwards to reach far targets
TALL = 1.5  # objects that stand, taller than this times their width, go into containers unleaned
# Off-centre release points on a wide flat top (a plate, a big box), tried when the centre cannot
# be reached or the way there is blocked: SPOT_DIRECTIONS around it, leaving SPOT_MARGIN (m)
# between the held object's outline and the top's edge; each upright, unleaned, with two turns.
SPOT_DIRECTIONS = 6
SPOT_MARGIN = 0.012
SPOT_MIN = 0.01  # m of slack below which only the centre is tried
SPOT_TURNS = (0.0, math.pi)
# Pointing: the hand hovers this far (m) above the object's top along its axis, fingers closed to
# POINT_FINGERS rad, higher by POINT_HOLDING when it holds something; far objects get a lean.
POINT_HEIGHT = 0.15
POINT_HOLDING = 0.25
POINT_FINGERS = 1.2
POINT_TILTS = (0.0, 0.35, 0.6)
BOWL_MARGIN = 0.008  # m kept between a held object and a bowl's wall when lowering it in
RELEASE_OPEN = 0.35  # rad the fingers open by at most to let go
RELEASE_STEPS = 3  # steps of it inside a bowl, until the fingers no longer touch the object
RELEASE_WAIT = 0.3  # s waited after letting go, so the object settles before the hand backs off
# Ways to a release pose found blocked after which one inside a bowl is given up for one above
# its rim (every turn and lean of the hand holding a small ball met the bowl's wall: 52 tries).
LEVEL_TRIES = 12
# Ways found blocked after which a place gives up: the later options turn and lean the hand
# ever more (on 80 bench scenes every place that worked met at most 12 blocked ways; a bottle
# that met 47 fell over on its plate, after 10 s of planning).
PLACE_TRIES = 24
# Shares of approach_distance a forward grip backs off by after letting go, tried in turn: the
# whole way swung the forearm into a bowl beside it (then it goes straight up).
BACK_OFF_SHARES = (1.0, 0.6, 0.35)


@dataclass(frozen=True)
class SkillResult:
    """What a skill did: ok, the grasp used (pick only), why it failed, the object it acted on."""

    ok: bool
    grasp: str | None = None
    reason: str | None = None
    object_id: int | None = None


@dataclass(frozen=True)
class RobotConfig:
    """How the arm moves, how grasps are chosen, and the skills' distances (metres); the defaults
    are the embedded demo."""

    motion: MotionConfig = field(default_factory=MotionConfig)
    grasp: GraspConfig = field(default_factory=GraspConfig)
    grip_force: float = FINGER_EFFORT  # N m per finger joint, the KR effort limit
    distal_close: float = 0.9  # rad the distal joints are driven to when closing
    approach_distance: float = 0.08  # m backed off along the approach before the final move
    lift_height: float = 0.12  # m lifted straight up after grasping
    min_lift: float = 0.05  # m the object must rise for a pick to count
    clearance: float = 0.05  # m kept above nearby objects when moving over them
    release_gap: float = 0.006  # m between the held object's bottom and the target's top
    near_radius: float = 0.18  # m around a path point within which objects count as nearby
    pick_at_distance: float = 0.06  # m beyond an object's footprint that pick_at still accepts

    def __post_init__(self) -> None:
        if not 0.0 < self.min_lift < self.lift_height:
            raise ValueError(f"min_lift {self.min_lift} must be in (0, lift_height)")
        if not 0.0 < self.grip_force <= FINGER_EFFORT:
            raise ValueError(f"grip_force {self.grip_force} must be in (0, {FINGER_EFFORT}] N m")
        for name in ("approach_distance", "clearance", "release_gap", "near_radius"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")


@dataclass
class _Plan:
    """The joint paths of a pick: to the grasp (via the pre-grasp), lift, carry (None: stay)."""

    approach: np.ndarray
    lift: np.ndarray
    carry: np.ndarray | None


class Robot:
    """The simulated MICO with its skills. holding: the scene id of the object in the gripper."""

    def __init__(self, world: World, config: RobotConfig | None = None) -> None:
        if world.robot_body is None:
            raise SimError("this world has no robot; build it with World(cfg, robot=True).")
        self.world = world
        self.config = config or RobotConfig()
        self.kin = Kinematics()
        self.arm = Arm(world.client, world.robot_body, self.kin, self.config.motion)
        self.holding: int | None = None
        self._held_offset: Attached | None = None

    def close(self) -> None:
        """Frees the kinematics client (the world is closed by its owner)."""
        self.kin.close()

    # --- scene queries -------------------------------------------------------------------------

    def _spec(self, object_id: int) -> ObjectSpec | None:
        return next((s for s in self.world.specs if s.id == object_id), None)

    def _unknown(self, object_id: int) -> str:
        ids = ", ".join(str(s.id) for s in self.world.specs)
        return f"there is no object {object_id!r} in this scene; ids are {ids}"

    def _aabb(self, object_id: int) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = p.getAABB(self.world.bodies[object_id], physicsClientId=self.world.client)
        return np.array(lo), np.array(hi)

    def _others(self, *exclude: int) -> list[int]:
        """Body ids of the table and every object but the excluded scene ids."""
        skip = set(exclude)
        return [self.world.table_body] + [b for i, b in self.world.bodies.items() if i not in skip]

    def _top_near(self, xy: np.ndarray, *exclude: int) -> float:
        """Highest top (m) of objects within near_radius of the point (x, y), 0 for the table."""
        top = 0.0
        for i in self.world.bodies:
            if i in exclude:
                continue
            lo, hi = self._aabb(i)
            centre = 0.5 * (lo[:2] + hi[:2])
            reach = 0.5 * float(np.linalg.norm(hi[:2] - lo[:2]))
            if np.linalg.norm(centre - xy[:2]) < self.config.near_radius + reach:
                top = max(top, float(hi[2]))
        return top

    def object_near(self, position: Sequence[float], extent: float = 0.0) -> int | None:
        """Scene id of the object whose footprint is nearest the point (x, y[, z]) metres, if it
        lies within pick_at_distance + extent of it; None otherwise."""
        xy = np.asarray(position, float)[:2]
        best: tuple[float, int] | None = None
        for i in self.world.bodies:
            lo, hi = self._aabb(i)
            centre = 0.5 * (lo[:2] + hi[:2])
            radius = 0.5 * float(np.min(hi[:2] - lo[:2]))
            gap = max(0.0, float(np.linalg.norm(centre - xy)) - radius)
            if best is None or gap < best[0]:
                best = (gap, i)
        if best is None or best[0] > self.config.pick_at_distance + extent:
            return None
        return best[1]

    # --- grasp choice ----------------------------------------------------------------------------

    def graspable(self, object_id: int) -> bool:
        """Whether the object's shape allows any grasp at all (plates are too flat)."""
        spec = self._spec(object_id)
        if spec is None:
            return False
        return any(fits(spec, kind, self.config.grasp) for kind in (TOP_DOWN, FORWARD))

    def grasp_kind(self, spec: ObjectSpec) -> str:
        """The paper's rule for this object: "top-down" or "forward" (sim.grasps.grasp_kind)."""
        return grasp_kind(spec, self.config.grasp)

    # --- planning ------------------------------------------------------------------------------

    def _plan_pick(self, object_id: int, grasp: Grasp) -> tuple[_Plan | None, str]:
        """Joint paths for one grasp, or None and why not (IK or which object is in the way)."""
        cfg = self.config
        arm = self.arm
        q_now = arm.q()
        q_grasp = self.kin.ik(grasp.position, grasp.orientation, seed=q_now, random_seeds=6)
        if q_grasp is None:
            return None, "out of reach"
        # The pre-grasp backs off along the approach; nearer where the arm cannot reach as far.
        for back in (
            cfg.approach_distance,
            0.6 * cfg.approach_distance,
            0.35 * cfg.approach_distance,
        ):
            pre = grasp.position - back * grasp.approach
            q_pre = self.kin.ik(pre, grasp.orientation, seed=q_grasp, random_seeds=0)
            if q_pre is not None:
                break
        if q_pre is None:
            return None, "out of reach from behind"
        # Planned backwards from the grasp, so the arm arrives in the grasp's IK branch.
        reverse = arm.line(q_grasp, grasp.position, pre, grasp.orientation)
        if reverse is None:
            return None, "no straight approach"
        approach = reverse[::-1]
        q_pre = approach[0]
        open_hand = (grasp.preshape, 0.0)
        hit = arm.first_collision(approach, self._others(object_id), fingers=open_hand)
        if hit is not None:
            return None, f"the approach is blocked by {self._name(hit)}"
        target = [self.world.bodies[object_id]]
        if (
            arm.first_collision(approach, target, clearance=TARGET_CLEARANCE, fingers=open_hand)
            is not None
        ):
            return None, PUSHES
        # Straight up by lift_height, or less where the arm runs out of reach (still > min_lift).
        for rise in (cfg.lift_height, 0.5 * (cfg.lift_height + cfg.min_lift) + 0.01):
            lifted = grasp.position + np.array([0.0, 0.0, rise])
            lift = arm.line(approach[-1], grasp.position, lifted, grasp.orientation)
            if lift is not None:
                break
        if lift is None:
            return None, "cannot lift from there"
        held = self._attachment(object_id, grasp.position, grasp.orientation)
        others = [b for b in self._others(object_id) if b != self.world.table_body]
        hit = arm.first_collision(lift, others, held, fingers=open_hand)
        if hit is not None:
            return None, f"lifting is blocked by {self._name(hit)}"
        to_pre = self._transit(
            q_now, pre, grasp.orientation, q_pre, self._others(), None, open_hand
        )
        if isinstance(to_pre, str):
            return None, to_pre
        carry = self._carry_path(lift[-1], grasp.orientation, held, object_id, open_hand)
        return _Plan(np.vstack([to_pre, approach[1:]]), lift, carry), ""

    def _transit(
        self,
        q_now: np.ndarray,
        goal: np.ndarray,
        orientation: np.ndarray,
        q_goal: np.ndarray,
        obstacles: list[int],
        attached: Attached | None,
        fingers: tuple[float, float] | None = None,
    ) -> np.ndarray | str:
        """A collision-free joint path from q_now to q_goal (at the pose goal), or why there is
        none: straight in joint space, else gliding there, else up from where the hand is,
        across (in joint space or gliding) and down onto the goal, as low as is free. A held
        object must not swing more than HELD_SWING beyond its tilt at either end. fingers: as
        they will be on the way (default: as they are)."""
        arm = self.arm
        start = self.kin.fk(q_now)
        blocked: list[int] = []

        def free(path: np.ndarray | None) -> bool:
            if path is None:
                return False
            if attached is not None and not self._stays_upright(path, attached):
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
        top = max(self._top_near(goal), self._top_near(start[0]))
        heights = (
            goal[2] + 0.08,
            top + self.config.clearance + 0.06,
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
        if blocked:
            return f"the way is blocked by {self._name(blocked[0])}"
        return "no way keeps the held object upright"

    def _stays_upright(self, path: np.ndarray, held: Attached) -> bool:
        """Whether the held object's tilt along the path stays within HELD_SWING of the larger
        of its tilts at the two ends (so it does not swing in the grip)."""

        def tilt(q: np.ndarray) -> float:
            _, ee_orn = self.kin.fk(q)
            _, orn = p.multiplyTransforms((0, 0, 0), ee_orn, (0, 0, 0), held.orientation)
            return math.acos(min(1.0, abs(p.getMatrixFromQuaternion(orn)[8])))

        dense = self.arm.densify(path)
        limit = max(tilt(dense[0]), tilt(dense[-1])) + HELD_SWING
        return all(tilt(q) <= limit for q in dense[1:-1:2])

    def _carry_path(
        self,
        q_lifted: np.ndarray,
        orientation: np.ndarray,
        held: Attached,
        object_id: int,
        fingers: tuple[float, float],
    ) -> np.ndarray | None:
        """A joint path from the lifted pose to a carry pose high and near the base, where the
        held object is (mostly) above the camera's view, keeping the hand's orientation within
        CARRY_TILT on the way (so the object stays upright); None where there is none (the arm
        then stays where it lifted)."""
        pos, _ = self.kin.fk(q_lifted)
        azimuth = math.atan2(pos[1], pos[0])
        approach = np.array(p.getMatrixFromQuaternion(orientation.tolist())).reshape(3, 3)[:, 2]
        poses = CARRY_FORWARD if abs(approach[2]) < 0.7 else CARRY_TOP_DOWN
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
            if (
                self.arm.first_collision(path, self._others(object_id), held, fingers=fingers)
                is None
            ):
                return path
        return None

    def _attachment(self, object_id: int, ee_pos: np.ndarray, ee_orn: np.ndarray) -> Attached:
        """The object's pose in the end-effector frame if the EE were at (ee_pos, ee_orn)."""
        pos, orn = self.world.object_pose(object_id)
        inv_pos, inv_orn = p.invertTransform(ee_pos.tolist(), ee_orn.tolist())
        rel_pos, rel_orn = p.multiplyTransforms(inv_pos, inv_orn, pos.tolist(), orn.tolist())
        return Attached(self.world.bodies[object_id], np.array(rel_pos), np.array(rel_orn))

    def _name(self, body: int) -> str:
        if body == self.world.table_body:
            return "the table"
        if body == self.world.robot_body:
            return "the arm itself"
        for i, b in self.world.bodies.items():
            if b == body:
                spec = self._spec(i)
                assert spec is not None
                return f"object {i} (the {spec.color} {spec.category})"
        return f"body {body}"

    # --- checks ------------------------------------------------------------------------------

    def _fingers_inside(self, target_id: int) -> bool:
        """Whether a finger reaches below the rim of the target, a bowl."""
        spec = self._spec(target_id)
        if spec is None or spec.category not in RIMMED:
            return False
        rim = float(self._aabb(target_id)[1][2])
        links = self.arm.joints.fingers + self.arm.joints.tips
        return any(
            p.getAABB(self.arm.body, j, physicsClientId=self.world.client)[0][2] < rim
            for j in links
        )

    def _touches_both_fingers(self, object_id: int) -> bool:
        body = self.world.bodies[object_id]
        points = p.getContactPoints(self.arm.body, body, physicsClientId=self.world.client)
        links = {pt[3] for pt in points}
        one, two = self.arm.finger_links()
        return bool(links & one) and bool(links & two)

    # --- skills --------------------------------------------------------------------------------

    def pick(self, object_id: int) -> SkillResult:
        """Grasps the object (top-down or forward by the paper's rule, the other kind if that one
        cannot be planned), lifts it and checks it came along (risen >= min_lift, touching both
        fingers). Ends holding it at HOME where that path is free."""
        spec = self._spec(object_id)
        if spec is None:
            return SkillResult(False, None, self._unknown(object_id), object_id)
        if self.holding is not None:
            return SkillResult(False, None, f"already holding object {self.holding}", object_id)
        preferred = self.grasp_kind(spec)
        kinds = (preferred, FORWARD if preferred == TOP_DOWN else TOP_DOWN)
        reasons: list[str] = []
        for kind in kinds:
            if not fits(spec, kind, self.config.grasp):
                continue
            body = self.world.bodies[object_id]
            for grasp in candidates(self.world.client, body, spec, kind, self.config.grasp):
                plan, why = self._plan_pick(object_id, grasp)
                # The IK's 5 mm / 3 deg leave little of the preshape's 12 mm per side: a firm
                # grip across a box's narrow side was given up that way (the pads would have
                # touched its edge 1 mm in), and the box taken across its long side instead, by
                # its top edges, from which it fell.
                wider = grasp.opened_wider(WIDER_MARGIN) if why == PUSHES else None
                if wider is not None:
                    grasp = wider
                    plan, why = self._plan_pick(object_id, grasp)
                if plan is not None:
                    return self._run_pick(object_id, grasp, plan)
                reasons.append(why)
        if not reasons:
            if spec.dims[2] < MIN_HEIGHT:
                why = "is too flat for the gripper"
            elif spec.category in RIMMED:
                why = "has no wall at its rim for the fingers to pinch"
            else:
                why = "is too wide for the gripper"
            return SkillResult(False, None, f"object {object_id} {why}", object_id)
        reason = next((r for r in reasons if "blocked" in r), reasons[0])
        return SkillResult(False, None, f"cannot pick object {object_id}: {reason}", object_id)

    def _run_pick(self, object_id: int, grasp: Grasp, plan: _Plan) -> SkillResult:
        arm = self.arm
        cfg = self.config
        z0 = self.world.object_position(object_id)[2]
        arm.move_fingers(grasp.preshape, 0.0)
        arm.move(plan.approach)
        arm.close_fingers(FINGER_LIMIT, cfg.distal_close, cfg.grip_force)
        arm.move(plan.lift)
        arm.hold(int(0.2 / arm.dt))
        risen = self.world.object_position(object_id)[2] - z0
        if risen < cfg.min_lift or not self._touches_both_fingers(object_id):
            self._release_and_retreat(grasp)
            return SkillResult(
                False,
                grasp.kind,
                f"object {object_id} slipped out of the gripper (rose {risen * 100:.1f} cm)",
                object_id,
            )
        self.holding = object_id
        ee_pos, ee_orn = arm.ee_pose()
        self._held_offset = self._attachment(object_id, ee_pos, ee_orn)
        if plan.carry is not None:
            arm.move(plan.carry)
        if not self._touches_both_fingers(object_id):
            self.holding = None
            return SkillResult(
                False, grasp.kind, f"object {object_id} fell while carried", object_id
            )
        return SkillResult(True, grasp.kind, None, object_id)

    def _release_and_retreat(self, grasp: Grasp) -> None:
        """Opens the fingers, backs off along the approach and goes home (after a failed grasp)."""
        arm = self.arm
        arm.move_fingers(grasp.preshape, 0.0)
        pos, orn = arm.ee_pose()
        back = pos - self.config.approach_distance * grasp.approach
        back[2] = max(back[2], pos[2]) + 0.05
        path = arm.line(arm.q(), pos, back, orn)
        if path is not None and arm.first_collision(path, self._others()) is None:
            arm.move(path)
        self.home()

    def pick_at(self, position: Sequence[float], extent: float = 0.0) -> SkillResult:
        """Picks the object nearest a world point (x, y[, z]) metres, e.g. a grounded centroid;
        extent (m, e.g. half the grounded box's size) widens how far away it may be."""
        object_id = self.object_near(position, extent)
        if object_id is None:
            where = ", ".join(f"{v:.3f}" for v in position)
            return SkillResult(False, None, f"there is no object near ({where})", None)
        return self.pick(object_id)

    def place(self, target_id: int) -> SkillResult:
        """Puts the held object on or in the target: above it, down until just clear of its top
        (or into a bowl), open, go home. A target that cannot hold it (a ball, a bottle, a cup too
        small for it, a top far narrower than it: `sim.support.refusal`) is refused before the
        arm moves. ok only when `sim.support.check_support` says it rests on/in the target, the
        target undisturbed; the reason then says what happened ("it fell onto the table")."""
        target_spec = self._spec(target_id)
        if target_spec is None:
            return SkillResult(False, None, self._unknown(target_id), target_id)
        if place_relation(target_spec.category) is None:
            return SkillResult(False, None, refusal(target_spec, target_spec), target_id)
        held = self.holding
        if held is None or self._held_offset is None:
            return SkillResult(False, None, "not holding anything", target_id)
        refused = self.place_refusal(held, target_id)
        if refused is not None:
            return SkillResult(False, None, refused, target_id)
        before = poses(self.world)
        plan = self._plan_place(held, target_id, self._held_offset)
        if isinstance(plan, str):
            return SkillResult(
                False, None, f"cannot place on object {target_id}: {plan}", target_id
            )
        to_release, back = plan
        arm = self.arm
        arm.move(to_release)
        # Only the proximal joints open: straightening the distal ones as well hooked light,
        # tapered objects (a large cup) on the tips, and the hand carried them off again.
        tips = p.getJointStates(arm.body, list(arm.joints.tips), physicsClientId=self.world.client)
        distal = float(np.mean([state[0] for state in tips]))
        start = float(arm.fingers().min())
        # Fingers let go inside a bowl open by small steps, only until they no longer touch the
        # object: opened wide at once, they pressed on its wall and dragged it as they rose.
        # Elsewhere they open wide (a bottle let go by a forward grip needs the room).
        steps = RELEASE_STEPS if self._fingers_inside(target_id) else 1
        body = self.world.bodies[held]
        for k in range(1, steps + 1):
            arm.move_fingers(max(0.0, start - RELEASE_OPEN * k / steps), distal)
            if not p.getContactPoints(arm.body, body, physicsClientId=self.world.client):
                break
        arm.hold(int(RELEASE_WAIT / arm.dt))
        self.holding = None
        self._held_offset = None
        arm.move(back)
        self.home()
        self.world.settle()
        verdict = check_support(self.world, held, target_id, before)
        return SkillResult(verdict.ok, None, verdict.reason, target_id)

    def place_refusal(self, held: int, target_id: int) -> str | None:
        """Why object `held` cannot be put on or in object `target_id` at all, said before the
        arm moves (itself, or `sim.support.refusal`), or None. Both ids must exist."""
        if held == target_id:
            return f"object {target_id} is the one to hold: nothing holds itself"
        held_spec, target_spec = self._spec(held), self._spec(target_id)
        assert held_spec is not None and target_spec is not None
        return refusal(held_spec, target_spec)

    def place_at(self, position: Sequence[float], extent: float = 0.0) -> SkillResult:
        """Places the held object on the object nearest a world point (x, y[, z]) metres."""
        target = self.object_near(position, extent)
        if target is None:
            where = ", ".join(f"{v:.3f}" for v in position)
            return SkillResult(False, None, f"there is no object near ({where})", None)
        return self.place(target)

    def _plan_place(
        self, held: int, target_id: int, offset: Attached
    ) -> tuple[np.ndarray, np.ndarray] | str:
        """(joint path to the release pose, path backing off after release) or why there is none.

        The held object keeps its grip; the hand-and-object is turned so that an object that
        stands (a cup, a bottle) is upright again (a grip may let it swing; boxes, blocks and
        balls are tried as held first), then about the vertical (and, for far targets, leaned
        outwards) until IK and the collision checks pass; over the target's centre first, then
        over other points of its real footprint (`_release_spots`) with fewer turns and leans.
        A height inside a bowl is given up after LEVEL_TRIES ways found blocked, the place after
        PLACE_TRIES.
        """
        arm = self.arm
        q_now = arm.q()
        ee_pos, ee_orn = arm.ee_pose()
        obj_pos, obj_orn = self.world.object_pose(held)
        held_spec = self._spec(held)
        assert held_spec is not None
        obj_R = np.array(p.getMatrixFromQuaternion(obj_orn.tolist())).reshape(3, 3)
        up = obj_R[:, 2]
        axis = np.cross(up, (0.0, 0.0, 1.0))
        uprights = [(0.0, 0.0, 0.0, 1.0)]
        if np.linalg.norm(axis) > math.sin(math.radians(2)):
            angle = math.acos(float(np.clip(up[2], -1.0, 1.0)))
            level = p.getQuaternionFromAxisAngle((axis / np.linalg.norm(axis)).tolist(), angle)
            if held_spec.category in STANDING:
                uprights.insert(0, level)
            else:
                uprights.append(level)
        t_pos, _ = self.world.object_pose(target_id)
        rel = ee_pos - obj_pos
        # Corners of the held object's and the fingers' boxes, about the object's centre.
        boxes = [p.getAABB(self.world.bodies[held], physicsClientId=self.world.client)]
        boxes += [
            p.getAABB(arm.body, j, physicsClientId=self.world.client)
            for j in arm.joints.fingers + arm.joints.tips
        ]
        corners = [
            np.array(
                [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
            )
            - obj_pos
            for lo, hi in boxes
        ]
        # The held object's own box, turned as it hangs: the world AABB of a tilted object is
        # far larger than it (a bowl held 28 deg off upright, turned upright again, was let go
        # 11 cm above a box, and toppled). Each bounds the object; the higher low point is nearer.
        own = local_corners(held_spec) @ obj_R.T
        target_azimuth = math.atan2(t_pos[1], t_pos[0])
        turn0 = target_azimuth - math.atan2(obj_pos[1], obj_pos[0])
        tangent = horizontal(target_azimuth + math.pi / 2)
        reason = "out of reach"
        levels = self._release_levels(held, target_id)
        spots = self._release_spots(held, target_id)
        # A tall object let go leaning into a container topples on its curved floor (a bottle
        # knocked a bowl over): it goes in upright. On a flat top a lean was fine.
        target_spec = self._spec(target_id)
        assert target_spec is not None
        tall = (
            held_spec.category in STANDING
            and held_spec.dims[2] > TALL * min(held_spec.dims[:2])
            and place_relation(target_spec.category) == IN
        )
        options = [
            (spots[0], floor, with_fingers, upright, tilt, dturn)
            for floor, with_fingers in levels
            for upright in uprights
            for tilt in (PLACE_LEANS[:1] if tall else PLACE_LEANS)
            for dturn in PLACE_TURNS
        ] + [
            (spot, *levels[0], uprights[0], 0.0, dturn)
            for spot in spots[1:]
            for dturn in SPOT_TURNS
        ]
        # Ways found blocked per release height: a deeper one given up after LEVEL_TRIES of them.
        blocked = dict.fromkeys([floor for floor, _ in levels], 0)
        for spot, floor, with_fingers, upright, tilt, dturn in options:
            if sum(blocked.values()) >= PLACE_TRIES:
                break
            if floor != levels[-1][0] and blocked[floor] >= LEVEL_TRIES:
                continue
            lean = p.getQuaternionFromAxisAngle(tangent.tolist(), -tilt)
            turn = p.getQuaternionFromEuler((0.0, 0.0, turn0 + dturn))
            _, rot = p.multiplyTransforms((0, 0, 0), turn, (0, 0, 0), upright)
            _, rot = p.multiplyTransforms((0, 0, 0), lean, (0, 0, 0), rot)
            R = np.array(p.getMatrixFromQuaternion(rot)).reshape(3, 3)
            lows = [float((c @ R.T)[:, 2].min()) for c in (own, *corners)]
            low = max(lows[:2])  # the held object: the nearer of its two bounds
            if with_fingers:
                low = min(low, *lows[2:])
            goal = np.array([spot[0], spot[1], floor - low])
            _, orn_t = p.multiplyTransforms((0, 0, 0), rot, (0, 0, 0), ee_orn.tolist())
            release, orn = goal + R @ rel, np.array(orn_t)
            q_release = self.kin.ik(release, orn, seed=q_now, random_seeds=4)
            if q_release is None:
                continue
            to_release = self._transit(q_now, release, orn, q_release, self._others(held), offset)
            if isinstance(to_release, str):
                reason = to_release
                blocked[floor] += 1
                continue
            back = self._back_off(q_release, release, orn, held)
            if back is None:
                reason = "no free way back after letting go"
                continue
            return to_release, back
        return reason

    def _release_spots(self, held: int, target_id: int) -> list[np.ndarray]:
        """Points (x, y) to put the held object's centre over, best first: the target's centre,
        then, on a flat top wider than the held object, a ring of points around it where the
        circle round the held object's outline stays SPOT_MARGIN inside the top's inscribed
        circle (from the target's dims, not its world AABB, which grows with its yaw)."""
        held_spec, spec = self._spec(held), self._spec(target_id)
        assert held_spec is not None and spec is not None
        t_pos, _ = self.world.object_pose(target_id)
        spots = [t_pos[:2].copy()]
        if place_relation(spec.category) != ON:
            return spots
        slack = 0.5 * min(spec.dims[:2]) - outline_radius(held_spec) - SPOT_MARGIN
        if slack < SPOT_MIN:
            return spots
        towards_robot = math.atan2(-t_pos[1], -t_pos[0])
        for k in range(SPOT_DIRECTIONS):
            angle = towards_robot + k * 2 * math.pi / SPOT_DIRECTIONS
            spots.append(t_pos[:2] + slack * horizontal(angle)[:2])
        return spots

    def _back_off(
        self, q_release: np.ndarray, release: np.ndarray, orn: np.ndarray, held: int
    ) -> np.ndarray | None:
        """The path away from a release pose: up from a top-down grip; from a forward one back
        along its approach, less far (BACK_OFF_SHARES) where the arm would come near another
        object on the way, else straight up; None where none is free."""
        approach = np.array(p.getMatrixFromQuaternion(orn.tolist())).reshape(3, 3)[:, 2]
        up = release + np.array([0.0, 0.0, self.config.approach_distance])
        aways = [up]
        if abs(approach[2]) < 0.7:
            back_by = self.config.approach_distance * approach
            aways = [release - share * back_by for share in BACK_OFF_SHARES] + [up]
        obstacles = self._others(held)
        for away in aways:
            back = self.arm.line(q_release, release, away, orn)
            if back is not None and self.arm.first_collision(back, obstacles) is None:
                return back
        return None

    def _release_levels(self, held: int, target_id: int) -> list[tuple[float, bool]]:
        """Heights (m) to let go at, best first, each with whether the fingers must be above it
        too: inside a bowl as deep as the held object fits between its walls (found by ray
        casts), else just above the target's top."""
        gap = self.config.release_gap
        t_lo, t_hi = self._aabb(target_id)
        above = [(float(t_hi[2]) + gap, True)]
        spec, held_spec = self._spec(target_id), self._spec(held)
        assert spec is not None and held_spec is not None
        if spec.category not in RIMMED:
            return above
        pos, _ = self.world.object_pose(target_id)
        # About the held object's axis, which goes over the bowl's centre: a mug's handle reaches
        # further from it than the footprint circle's radius (that circle is centred nearer it).
        half = outline_radius(held_spec) + BOWL_MARGIN
        body = self.world.bodies[target_id]
        deepest = None
        for z in np.arange(float(t_hi[2]) - 0.004, float(t_lo[2]) + RIM_WALL, -0.004):
            radii = [
                wall_radius(self.world.client, body, pos, a, float(z), spec.dims[0])
                for a in np.linspace(0.0, 2 * math.pi, 6, endpoint=False)
            ]
            if any(r is None or r - 0.5 * RIM_WALL < half for r in radii):
                break
            deepest = float(z) + gap
        return above if deepest is None else [(deepest, False), *above]

    def point_at(self, object_id: int) -> SkillResult:
        """Hovers the gripper above the object, fingers closed and pointing down at it (the paper's
        robot shows its guess this way before asking). Works while holding something too."""
        if self._spec(object_id) is None:
            return SkillResult(False, None, self._unknown(object_id), object_id)
        arm = self.arm
        pos, _ = self.world.object_pose(object_id)
        _, hi = self._aabb(object_id)
        azimuth = math.atan2(pos[1], pos[0])
        q_now = arm.q()
        holding = self.holding is not None
        attached = self._held_offset if holding else None
        exclude = (self.holding,) if self.holding is not None else ()
        fingers = None if holding else (POINT_FINGERS, 0.0)
        height = POINT_HEIGHT + (POINT_HOLDING if holding else 0.0)
        for tilt in POINT_TILTS:
            approach = downwards(azimuth, tilt)
            orn = frame(horizontal(azimuth + math.pi / 2), approach)
            hover = np.array([pos[0], pos[1], hi[2]]) - height * approach
            q = self.kin.ik(hover, orn, seed=q_now, random_seeds=6)
            if q is None:
                continue
            path = self._transit(q_now, hover, orn, q, self._others(*exclude), attached, fingers)
            if isinstance(path, str):
                continue
            if fingers is not None:
                arm.move_fingers(*fingers)
            arm.move(path)
            return SkillResult(True, None, None, object_id)
        return SkillResult(
            False, None, f"cannot point at object {object_id}: out of reach", object_id
        )

    def home(self) -> SkillResult:
        """Moves the arm to HOME (up and back, out of the camera's view), rising first if needed."""
        arm = self.arm
        attached = self._held_offset if self.holding is not None else None
        exclude = (self.holding,) if self.holding is not None else ()
        obstacles = self._others(*exclude)
        q_now = arm.q()
        direct = np.array([q_now, HOME])
        if arm.first_collision(direct, obstacles, attached) is None:
            arm.move(direct)
            return SkillResult(True)
        pos, orn = arm.ee_pose()
        up = pos + np.array([0.0, 0.0, 0.15])
        rise = arm.line(q_now, pos, up, orn)
        if rise is not None:
            path = np.vstack([rise, HOME[None]])
            if arm.first_collision(path, obstacles, attached) is None:
                arm.move(rise)
                arm.move(np.array([rise[-1], HOME]))
                return SkillResult(True)
        return SkillResult(False, None, "no free way home")


@dataclass(frozen=True)
class PickPlaceConfig:
    """`refground robot`: a scene, the scene id to pick and, optionally, the one to place it on
    (ids that no object has are refused here; any that exists gets a pick and place result)."""

    scene: SceneConfig = field(default_factory=SceneConfig)
    pick: int = 1
    place: int | None = None
    robot: RobotConfig = field(default_factory=RobotConfig)

    def __post_init__(self) -> None:
        ids = range(1, self.scene.objects + 1)
        for name, value in (("pick", self.pick), ("place", self.place)):
            if value is None and name == "place":
                continue
            if isinstance(value, bool) or not isinstance(value, int) or value not in ids:
                raise SimError(
                    f"--{name} {value!r} is not an object of this scene; ids are 1 to "
                    f"{self.scene.objects}."
                )


def pick_and_place(cfg: PickPlaceConfig) -> dict:
    """Runs a pick (and a place) on a fresh world; the CONTRACT.md `refground robot` dict:
    {"pick": {"ok", "grasp", "reason"}, "place": {"ok", "reason"} | None,
    "final": [{"id", "position"}]} with positions in metres. A place target that cannot hold
    the object (`sim.support.refusal`, or the object itself) is refused before the arm moves:
    nothing is picked. "grasp" is the one used, or where none was, the paper's rule's kind."""
    with World(cfg.scene) as world:
        robot = Robot(world, cfg.robot)
        try:
            refused = None if cfg.place is None else robot.place_refusal(cfg.pick, cfg.place)
            placed = None
            if refused is not None:
                picked = SkillResult(False, None, f"not picked: {refused}", cfg.pick)
                placed = SkillResult(False, None, refused, cfg.place)
            else:
                picked = robot.pick(cfg.pick)
                if cfg.place is not None:
                    placed = (
                        robot.place(cfg.place)
                        if picked.ok
                        else SkillResult(False, None, "nothing was picked", cfg.place)
                    )
            spec = next(s for s in world.specs if s.id == cfg.pick)
            grasp = picked.grasp or robot.grasp_kind(spec)
        finally:
            robot.close()
        final = [
            {"id": i, "position": [round(v, 4) + 0.0 for v in world.object_position(i)]}
            for i in sorted(world.bodies)
        ]
    return {
        "pick": {"ok": picked.ok, "grasp": grasp, "reason": picked.reason},
        "place": None if placed is None else {"ok": placed.ok, "reason": placed.reason},
        "final": final,
    }
