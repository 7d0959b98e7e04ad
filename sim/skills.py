"""Robot skills over a `sim.world.World`: pick, place, put down, point at, go home, each checked.

    with World(SceneConfig(seed=3)) as world:
        robot = Robot(world)
        print(robot.pick(2), robot.place(5))

Grasps follow the paper's rule (reference/seed-paper.tex, "Manipulator Experiments"): an object
too wide or too short for the gripper is taken top-down, any other from the front (approaching
horizontally from the robot's side). Fingers hold by friction alone: no constraint, no teleport.
Every motion is planned whole (IK and collision checks, `sim.pick`, `sim.place`, `sim.transit`),
and every pick and place is then rehearsed on a saved copy of the physics state
(`sim.rehearsal`): plans are tried in turn until one ends as the skill's own check requires (the
object lifted in both fingers; the object resting on or in the target, `sim.support`, nothing
else knocked), and only that one is carried out. A skill that no plan makes work leaves the world
as it was and says why.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import replace
from functools import partial

import numpy as np
import pybullet as p

from sim.errors import SimError
from sim.grasps import (
    FORWARD,
    MIN_HEIGHT,
    RIMMED,
    TOP_DOWN,
    Family,
    Grasp,
    candidates,
    fits,
    grasp_kind,
)
from sim.grip import hold_flaw, slip_reason
from sim.mico import FINGER_EFFORT, FINGER_LIMIT, Kinematics
from sim.motion import Arm, Attached
from sim.objects import ROUND, ObjectSpec
from sim.pick import PUSHES, PickPlan, Reach, attachment, plan_pick
from sim.place import Hover, hover_poses
from sim.point import HAND_CAUGHT, go_home, home_after_release, in_hand, point_at
from sim.put_down import NO_ROOM, PUT_DOWN_BLOCKED, free_spots, table_hovers
from sim.regrasp import REGRASP_MIN, regrasp
from sim.rehearsal import Budget, Flawed, Rehearsal, Saved, one_request, rehearse
from sim.release import guarded_release
from sim.result import (
    ASKEW,
    BLOCKED,
    FELL,
    KNOCKED,
    REFUSED,
    SLIPPED,
    UNKNOWN,
    UNREACHABLE,
    SkillResult,
)
from sim.retake import put_down_rehearsed
from sim.robot_config import RobotConfig
from sim.support import (
    check_on_table,
    contents,
    fell_over,
    keeps,
    name,
    on_table,
    place_relation,
    poses,
    refusal_now,
)
from sim.transit import NoWay, Transit
from sim.world import World

WIDER_MARGIN = 0.02  # m per side a top-down grasp opens to when its usual preshape would push
# Rehearsals tried at most per skill, and plans found blocked by a body after which a place gives
# up (each costs a transit search; the bench's places need a handful).
PICK_REHEARSALS = 4
PLACE_REHEARSALS = 5
PLACE_BLOCKED = 16
LET_GO_MOVED = 0.02  # m an object let go of may have moved and still be taken as it was held
KNOCK_SHIFT = 0.02  # m another object may move during a skill before it counts as knocked


Attempt = Callable[[], SkillResult]
# What the hand holds, the held object's pose in it, the grip's family, and the object last let
# go of with the kind of grasp that held it and where it came to rest (`Robot.hand`).
Hand = tuple[int | None, Attached | None, Family | None, tuple[int, str, np.ndarray] | None]


class Robot:
    """The simulated MICO with its skills. holding: the scene id of the object in the gripper.
    rehearsal_s: wall seconds spent on rehearsals that were put back (not kept), all skills; one
    put back within another that was put back counts once, in the outer one's time."""

    def __init__(self, world: World, config: RobotConfig | None = None) -> None:
        if world.robot_body is None:
            raise SimError("this world has no robot; build it with World(cfg, robot=True).")
        self.world = world
        self.config = config or RobotConfig()
        self.kin = Kinematics()
        # Rehearsals run on this arm, unwatched; `arm` may be swapped for one a viewer follows
        # (app.web.pace), which then carries out the plan a rehearsal chose once more.
        self.quiet_arm = Arm(world.client, world.robot_body, self.kin, self.config.motion)
        self.arm = self.quiet_arm
        self.transit = Transit(
            world, self.quiet_arm, self.kin, self.config.clearance, self.config.near_radius
        )
        self.holding: int | None = None
        self._held_offset: Attached | None = None
        self._held_family: Family | None = None  # the grip it is held by (`Grasp.family`)
        # The object last let go of, the kind of grasp that held it, and where it came to rest.
        self._released: tuple[int, str, np.ndarray] | None = None
        self.rehearsal_s = 0.0
        self.budget = Budget()  # rehearsals left to the request under way (`sim.rehearsal`)
        self._dropped = False  # the last pick rehearsed let the object fall on the way to carry
        self._pairing = False  # within pick_and_place: grasps are rehearsed with their places
        # The motors hold where the arm is, as commands a saved state can give back.
        self.arm.reissue(
            {
                "arm": (self.arm.q(), np.zeros(6)),
                "fingers": (
                    np.concatenate([self.arm.fingers(), self._tips()]),
                    np.full(4, FINGER_EFFORT),
                ),
            }
        )

    def close(self) -> None:
        """Frees the kinematics client (the world is closed by its owner)."""
        self.kin.close()

    def _tips(self) -> np.ndarray:
        states = p.getJointStates(
            self.arm.body, list(self.arm.joints.tips), physicsClientId=self.world.client
        )
        return np.array([s[0] for s in states])

    # --- scene queries -------------------------------------------------------------------------

    def _unknown(self, object_id: int) -> SkillResult:
        ids = ", ".join(str(s.id) for s in self.world.specs)
        why = f"there is no object {object_id!r} in this scene; ids are {ids}"
        return SkillResult(False, None, why, object_id, UNKNOWN)

    def object_near(self, position: Sequence[float], extent: float = 0.0) -> int | None:
        """Scene id of the object whose footprint is nearest the point (x, y[, z]) metres, if it
        lies within pick_at_distance + extent of it (`World.object_near`); None otherwise."""
        return self.world.object_near(position, self.config.pick_at_distance + extent)

    def graspable(self, object_id: int) -> bool:
        """Whether the object's shape allows any grasp at all (plates are too flat)."""
        if object_id not in self.world.bodies:
            return False
        spec = self.world.spec(object_id)
        return any(fits(spec, kind, self.config.grasp) for kind in (TOP_DOWN, FORWARD))

    def grasp_kind(self, spec: ObjectSpec) -> str:
        """The paper's rule for this object: "top-down" or "forward" (sim.grasps.grasp_kind)."""
        return grasp_kind(spec, self.config.grasp)

    def _no_way(self, why: NoWay, object_id: int | None) -> SkillResult:
        blocked = None if why.blocked_by is None else self.world.object_of(why.blocked_by)
        cause = BLOCKED if "blocked" in why.reason else UNREACHABLE
        return SkillResult(False, None, why.reason, object_id, cause, blocked)

    def _knocked(self, before: dict[int, np.ndarray], *involved: int) -> tuple[int, ...]:
        """Scene ids of the objects but the involved ones that moved more than KNOCK_SHIFT."""
        return tuple(
            i
            for i, pos in before.items()
            if i not in involved
            and np.linalg.norm(np.asarray(self.world.object_position(i)) - pos) > KNOCK_SHIFT
        )

    def _positions(self) -> dict[int, np.ndarray]:
        return {i: np.asarray(self.world.object_position(i)) for i in self.world.bodies}

    def _knock_reason(self, knocked: tuple[int, ...]) -> str:
        names = [self.world.name_of(self.world.bodies[i]) for i in knocked]
        fell = [i for i in knocked if self.world.off_table(i)]
        if fell:
            return f"{self.world.name_of(self.world.bodies[fell[0]])} fell off the table"
        return f"it would knock {' and '.join(names)}"

    # --- rehearsal -----------------------------------------------------------------------------

    def _rehearse(
        self,
        plans: Iterable[Attempt | SkillResult],
        limit: int,
        flaw: Callable[[SkillResult], str | None] | None = None,
    ) -> SkillResult:
        """`sim.rehearsal.rehearse` on this robot: the first attempt that ends ok without a flaw
        is kept (`_flaw`; `flaw` may name more), at most `limit` of them rehearsed."""
        return rehearse(self, plans, limit, flaw)

    @property
    def hand(self) -> Hand:
        """What the hand holds, how, and what it last let go of (put back with a rehearsal)."""
        return self.holding, self._held_offset, self._held_family, self._released

    @hand.setter
    def hand(self, state: Hand) -> None:
        self.holding, self._held_offset, self._held_family, self._released = state

    def _flaw(
        self, result: SkillResult, more: Callable[[SkillResult], str | None] | None
    ) -> tuple[str, str] | None:
        """(reason, cause) of what is wrong with a rehearsal that ended ok, or None."""
        if result.knocked:
            return self._knock_reason(result.knocked), KNOCKED
        why = None if more is None else more(result)
        return None if why is None else (why, ASKEW)

    def _try(
        self,
        plan: Attempt,
        flaw: Callable[[SkillResult], str | None] | None = None,
        flawed: list[Flawed] | None = None,
        accept_flaws: bool = False,
    ) -> SkillResult:
        """Runs one attempt on a saved state; keeps it if it ends ok without a flaw (`_flaw`;
        any ok one when accept_flaws), else puts everything back. Where it ended ok with a flaw
        and the arm is not watched, its end (the world, the motors and what the hand holds) is
        saved to `flawed` first, with its result. A watched arm's run again has the rehearsals
        the first run had (an attempt may nest some: a regrasp's)."""
        start, counted = time.perf_counter(), self.rehearsal_s
        watched = self.arm
        left = self.budget.left
        with Rehearsal(self.world, self.quiet_arm, self.hand) as take:
            self.arm = self.quiet_arm
            try:
                result = plan()
            finally:
                self.arm = watched
            wrong = None if not result.ok or accept_flaws else self._flaw(result, flaw)
            good = result.ok and wrong is None
            end: Saved | None = None
            if wrong is not None and flawed is not None and watched is self.quiet_arm:
                end, ended = Saved(self.world, self.quiet_arm, self.hand), result
            if good:
                if watched is not self.quiet_arm:
                    self.hand = take.restore()
                    self.budget.left = left
                    result = plan()
                take.keep()
            else:
                self.hand = take.state
                if wrong is not None:
                    result = replace(result, ok=False, reason=wrong[0], cause=wrong[1])
        if not good:  # its whole time, in place of the nested ones put back within it
            self.rehearsal_s = counted + time.perf_counter() - start
        if end is not None and flawed is not None:
            flawed.append(Flawed(end, ended, self.rehearsal_s - counted))
        return result

    def _askew(self, result: SkillResult) -> str | None:
        """A pick's flaw (`sim.grip.hold_flaw`: askew, by its top edge, a ball above its middle)."""
        return None if self.holding is None else hold_flaw(self.world, self.arm, self.holding)

    # --- pick ----------------------------------------------------------------------------------

    def _pick_plans(
        self, spec: ObjectSpec, avoid: Family | None = None
    ) -> Iterator[Attempt | SkillResult]:
        """Every grasp of the object that plans, as an attempt, best first (the paper's rule's
        kind, then the other); a failure for each that does not. Once a grasp slipped in its
        rehearsal, the same grasp turned or flipped (`Grasp.family`) is not tried again: the next
        one rehearsed differs in kind, lean, height or width; only for an object standing on the
        table (in a bowl, turns differ: bench --beyond seed 24, with the turns of its first grip
        skipped, no grasp held the ball in the green bowl; with them, one does). A grasp the arm
        can lift only part of the way (`PickPlan.low`) comes after every other: it is what is
        left where the hand can hold the object only far out (dev seed 134's can); so does a
        pinch of a bowl's rim crowded by the wider bowl it stands in (`PickPlan.late`)."""
        preferred = self._kind_to_take(spec)
        reach = Reach(self.config.approach_distance, self.config.lift_height, self.config.min_lift)
        body = self.world.bodies[spec.id]
        slipped: set[Family] = set() if avoid is None else {avoid}
        alike = on_table(self.world, spec.id)  # a turn of a slipped grip is no different
        low: list[tuple[Grasp, PickPlan]] = []  # `PickPlan.low` or `late`: after all others

        def attempts(grasp: Grasp, plan: PickPlan) -> Iterator[Attempt]:
            self._dropped = False
            yield partial(self._run_pick, spec.id, grasp, plan, slipped)
            if self._dropped and plan.carry is not None:  # held on the lift: stay there
                yield partial(self._run_pick, spec.id, grasp, replace(plan, carry=None), slipped)

        for kind in (preferred, FORWARD if preferred == TOP_DOWN else TOP_DOWN):
            if not fits(spec, kind, self.config.grasp):
                continue
            for grasp in candidates(self.world.client, body, spec, kind, self.config.grasp):
                if alike and grasp.family(spec.category in ROUND) in slipped:
                    continue
                args = (self.world, self.quiet_arm, self.kin, self.transit, reach, spec.id)
                plan = plan_pick(*args, grasp)
                # The IK's 5 mm / 3 deg leave little of the preshape's 12 mm per side: a firm
                # grip across a box's narrow side would be given up that way; opened wider, the
                # pads clear its edge.
                wider = grasp.opened_wider(WIDER_MARGIN)
                if isinstance(plan, NoWay) and plan.reason == PUSHES and wider is not None:
                    grasp = wider
                    plan = plan_pick(*args, grasp)
                if isinstance(plan, NoWay):
                    yield replace(self._no_way(plan, spec.id), grasp=kind)
                elif plan.low or plan.late:
                    low.append((grasp, plan))
                else:
                    yield from attempts(grasp, plan)
        for grasp, plan in low:
            if not (alike and grasp.family(spec.category in ROUND) in slipped):
                yield from attempts(grasp, plan)

    def _kind_to_take(self, spec: ObjectSpec) -> str:
        """The kind of grasp tried first: the kind that held the object when the robot let go of
        it, where it has not moved since (by LET_GO_MOVED): that grip carried it to where it is
        (bench --beyond seed 51: a short can put onto a can from the front slipped off it in
        every top-down grasp the paper's rule tries first, and the budget ran out before the
        front); else the paper's rule's."""
        if self._released is not None and self._released[0] == spec.id:
            moved = np.linalg.norm(self.world.object_position(spec.id) - self._released[2])
            if float(moved) <= LET_GO_MOVED:
                return self._released[1]
        return self.grasp_kind(spec)

    @one_request()
    def pick(self, object_id: int) -> SkillResult:
        """Grasps the object (top-down or forward by the paper's rule, the other kind where that
        one cannot be planned or does not hold), lifts it and carries it up; ok when it came
        along (risen >= min_lift, in both fingers). Each grasp is rehearsed first and the first
        that holds, knocking nothing, is used; when none does, nothing moves."""
        if object_id not in self.world.bodies:
            return self._unknown(object_id)
        spec = self.world.spec(object_id)
        if self.holding is not None:
            held = name(self.world.spec(self.holding))
            return SkillResult(False, None, f"already holding {held}", object_id, REFUSED)
        result = self._rehearse(self._pick_plans(spec), PICK_REHEARSALS, self._askew)
        if result.ok:
            self.budget.hand_on()  # to the place of what it took
        if result.ok or result.cause not in (None, UNREACHABLE) or result.rehearsals:
            return result
        if result.reason == "no plan found" or not any(
            fits(spec, kind, self.config.grasp) for kind in (TOP_DOWN, FORWARD)
        ):
            if spec.dims[2] < MIN_HEIGHT:
                why = "it is too flat for the gripper"
            elif spec.category in RIMMED:
                why = "it has no wall at its rim for the fingers to pinch"
            else:
                why = "it is too wide for the gripper"
            return SkillResult(False, None, why, object_id, REFUSED)
        return result

    def _run_pick(
        self, object_id: int, grasp: Grasp, plan: PickPlan, slipped: set[Family] | None = None
    ) -> SkillResult:
        """One pick by the grasp's plan, judged; where the object slipped, the grasp's family is
        added to `slipped`."""
        arm = self.arm
        cfg = self.config
        before = self._positions()
        z0 = before[object_id][2]
        arm.move_fingers(grasp.preshape, 0.0)
        arm.move(plan.approach)
        arm.close_fingers(FINGER_LIMIT, cfg.distal_close, cfg.grip_force)
        arm.move(plan.lift)
        arm.hold(int(0.2 / arm.dt))
        family = grasp.family(self.world.spec(object_id).category in ROUND)
        risen = self.world.object_position(object_id)[2] - z0
        if risen < cfg.min_lift or not self._touches_both_fingers(object_id):
            if slipped is not None:
                slipped.add(family)
            why = slip_reason(self.world, object_id, before, risen, cfg.min_lift)
            return SkillResult(False, grasp.kind, why, object_id, SLIPPED)
        self.holding = object_id
        ee_pos, ee_orn = arm.ee_pose()
        self._held_offset = attachment(self.world, object_id, ee_pos, ee_orn)
        self._held_family = family
        if plan.carry is not None:
            arm.move(plan.carry)
        if not self._touches_both_fingers(object_id):
            self.holding, self._dropped = None, True
            if slipped is not None:
                slipped.add(family)
            return SkillResult(False, grasp.kind, "it fell while carried", object_id, SLIPPED)
        knocked = self._knocked(before, object_id)
        return SkillResult(True, grasp.kind, None, object_id, knocked=knocked)

    def _touches_both_fingers(self, object_id: int) -> bool:
        body = self.world.bodies[object_id]
        points = p.getContactPoints(self.arm.body, body, physicsClientId=self.world.client)
        links = {pt[3] for pt in points}
        one, two = self.arm.finger_links()
        return bool(links & one) and bool(links & two)

    def pick_at(self, position: Sequence[float], extent: float = 0.0) -> SkillResult:
        """Picks the object nearest a world point (x, y[, z]) metres, e.g. a grounded centroid;
        extent (m, e.g. half the grounded box's size) widens how far away it may be."""
        object_id = self.object_near(position, extent)
        if object_id is None:
            where = ", ".join(f"{v:.3f}" for v in position)
            return SkillResult(False, None, f"there is no object near ({where})", None, UNKNOWN)
        return self.pick(object_id)

    # --- place ---------------------------------------------------------------------------------

    @one_request(follows=True)
    def place(self, target_id: int, after: Sequence[int] = ()) -> SkillResult:
        """Puts the held object on or in the target: hover over it, lower until the target takes
        the object's weight, let go, back off, go home. A target that cannot hold it, or has no
        room left beside what it holds (`place_refusal`), is refused at once; every other plan is
        rehearsed, and only one after which `sim.support.check_support` finds the object resting
        on/in the target (the target undisturbed, nothing else knocked) is carried out. When none
        is, nothing moves and the reason is what the rehearsals found ("it fell onto the
        table"). Where the grip it is held by leaves no way there, or every place rehearsed with
        it failed, it is taken again by another (`sim.regrasp`; after failed places, not within
        `pick_and_place`, whose grasps are rehearsed with their places already). `after`: ids of
        objects to be put on the target next (a set, one by one): on a flat top the held one goes
        where it leaves room for the next (`sim.place`)."""
        if target_id not in self.world.bodies:
            return self._unknown(target_id)
        held = self.holding
        if held is None or self._held_offset is None:
            return SkillResult(False, None, "not holding anything", target_id, REFUSED)
        refused = self.place_refusal(held, target_id)
        if refused is not None:
            return SkillResult(False, None, refused, target_id, REFUSED)
        coming = [self.world.spec(i) for i in after if i in self.world.bodies and i != held]
        result = self._rehearse(self._place_plans(held, target_id, coming), PLACE_REHEARSALS)
        if result.ok or self.budget.spent:
            return result
        if not result.rehearsals:  # no way with this grip
            if result.cause not in (BLOCKED, UNREACHABLE):
                return result
            return regrasp(self, held, target_id, coming, result)
        if self._pairing or (self.budget.left is not None and self.budget.left < REGRASP_MIN):
            return result
        # every place with this grip was tried and failed: another grip
        return regrasp(self, held, target_id, coming, result, self._held_family)

    def _place_plans(
        self, held: int, target_id: int, after: Sequence[ObjectSpec] = ()
    ) -> Iterator[Attempt | SkillResult]:
        assert self._held_offset is not None
        spec, target = self.world.spec(held), self.world.spec(target_id)
        args = (self.world, self.quiet_arm, self.kin, self.transit, spec, target)
        hovers = hover_poses(*args, self._held_offset, PLACE_BLOCKED, after)
        return self._release_plans(held, target_id, hovers)

    def _release_plans(
        self, held: int, target_id: int | None, hovers: Iterable[Hover | NoWay]
    ) -> Iterator[Attempt | SkillResult]:
        """A place on the target (None: the table) per hover pose, a failure per option without."""
        for hover in hovers:
            if isinstance(hover, NoWay):
                yield self._no_way(hover, held if target_id is None else target_id)
            else:
                yield partial(self._run_place, held, target_id, hover)

    def _run_place(self, held: int, target_id: int | None, hover: Hover) -> SkillResult:
        """One guarded release over the hover pose, judged: on/in the target by `keeps` (the
        support check with room to spare), or, target None, on the table by `check_on_table`.
        What lay in or on the target may shift so long as it still does, and must not fall over
        (`fell_over`: bench --beyond seed 281, a cup put beside two on a plate knocked one over
        there, and the place was taken for done). It fails where the open hand gets no way home
        (`sim.point.home_after_release`): the next command would start with the hand round it."""
        before_poses = poses(self.world)
        before = self._positions()
        acted = held if target_id is None else target_id
        held_before = set() if target_id is None else set(contents(self.world, target_id, held))
        args = (self.world, self.arm, self.transit, self.world.spec(held), target_id, hover)
        why = guarded_release(*args, self.config.approach_distance)
        if why is not None:
            return SkillResult(False, None, why, acted, BLOCKED)
        kind = None if self._held_family is None else self._held_family[0]
        self.holding, self._held_offset, self._held_family = None, None, None
        cleared = home_after_release(self, held, hover.q)
        self.world.settle()
        knocked = self._knocked(before, held, acted)
        if held_before:  # what lay in or on the target may shift there, never fall over
            relation = place_relation(self.world.spec(acted).category)
            over = [i for i in held_before if fell_over(self.world, i, before_poses[i], relation)]
            if over:
                why = f"{self.world.name_of(self.world.bodies[over[0]])} would fall over"
                return SkillResult(False, None, why, acted, FELL, None, knocked)
            still = set(contents(self.world, acted))
            knocked = tuple(i for i in knocked if i not in held_before & still)
        if self.world.off_table(held):
            return SkillResult(False, None, "it fell off the table", acted, FELL, None, knocked)
        if target_id is None:
            verdict = check_on_table(self.world, held, hover.spot)
        else:
            verdict = keeps(self.world, held, target_id, before_poses)
        if not verdict.ok:
            return SkillResult(False, None, verdict.reason, acted, FELL, None, knocked)
        if not cleared:  # the open hand is still round it: the next command would start there
            return SkillResult(False, None, HAND_CAUGHT, acted, FELL, None, knocked)
        if kind is not None:
            self._released = (held, kind, np.array(self.world.object_position(held)))
        return SkillResult(True, None, None, acted, knocked=knocked)

    @one_request()
    def put_down(self, xy: Sequence[float] | np.ndarray) -> SkillResult:
        """Puts the held object down on the table, upright, at (x, y) metres or the nearest spot
        that is free and within reach (`sim.put_down.free_spots`): rehearsed as a place is, and
        kept only where `sim.support.check_on_table` finds it standing on the table there,
        nothing knocked; where every plan left it off the spot, it is taken again (`sim.retake`);
        if none works, nothing moves and says why. A request of its own ("put it back")."""
        held = self.holding
        if held is None or self._held_offset is None:
            return SkillResult(False, None, "not holding anything", None, REFUSED)
        spec = self.world.spec(held)
        spots = free_spots(self.world, spec, xy)
        if not spots:
            return SkillResult(False, None, NO_ROOM, held, REFUSED)
        args = (self.world, self.quiet_arm, self.kin, self.transit, spec, self._held_offset)
        hovers = table_hovers(*args, spots, PUT_DOWN_BLOCKED)
        return put_down_rehearsed(self, held, np.asarray(xy, float)[:2], hovers, PLACE_REHEARSALS)

    def place_refusal(self, held: int, target_id: int) -> str | None:
        """Why object `held` cannot be put on or in object `target_id`, said before the arm moves
        (itself; `sim.support.refusal`, with what the target holds now), or None. Ids must exist."""
        if held == target_id:
            return "it is the one to hold: nothing holds itself"
        return refusal_now(self.world, held, target_id)

    def place_at(self, position: Sequence[float], extent: float = 0.0) -> SkillResult:
        """Places the held object on the object nearest a world point (x, y[, z]) metres."""
        target = self.object_near(position, extent)
        if target is None:
            where = ", ".join(f"{v:.3f}" for v in position)
            return SkillResult(False, None, f"there is no object near ({where})", None, UNKNOWN)
        return self.place(target)

    @one_request()
    def pick_and_place(self, object_id: int, target_id: int) -> tuple[SkillResult, SkillResult]:
        """Picks the object and places it on the target as one plan: each grasp is rehearsed with
        the places that follow it, and the first pair that works is carried out. When none does
        (or the target cannot hold the object at all), nothing moves: the pick says "not picked"
        with the place's reason, or the pick's own reason when no grasp held."""
        for i in (object_id, target_id):
            if i not in self.world.bodies:
                return self._unknown(i), self._unknown(i)
        refused = self.place_refusal(object_id, target_id)
        if refused is not None:
            placed = SkillResult(False, None, refused, target_id, REFUSED)
            return SkillResult(False, None, f"not picked: {refused}", object_id, REFUSED), placed
        outcomes: list[tuple[SkillResult, SkillResult | None]] = []

        def pick_then_place(attempt: Attempt) -> SkillResult:
            picked = attempt()
            placed = self.place(target_id) if picked.ok else None
            outcomes.append((picked, placed))
            if placed is None or not placed.ok:
                return placed or picked
            return replace(placed, knocked=picked.knocked + placed.knocked)

        plans = (
            a if isinstance(a, SkillResult) else partial(pick_then_place, a)
            for a in self._pick_plans(self.world.spec(object_id))
        )
        self._pairing = True
        try:
            result = self._rehearse(plans, PICK_REHEARSALS)
        finally:
            self._pairing = False
        if result.ok:
            return outcomes[-1][0], result
        places = [placed for _, placed in outcomes if placed is not None]
        if not places:
            picked = self.pick(object_id) if not outcomes else result
            return picked, SkillResult(False, None, "nothing was picked", target_id, picked.cause)
        placed = places[0]
        why = f"not picked: {placed.reason}"
        return SkillResult(False, None, why, object_id, placed.cause), placed

    def point_at(self, object_id: int) -> SkillResult:
        """Hovers the gripper above the object, fingers closed and pointing down at it (the paper's
        robot shows its guess this way before asking; `sim.point`). Works while holding too."""
        if object_id not in self.world.bodies:
            return self._unknown(object_id)
        why = "cannot point at it: out of reach"
        failed = SkillResult(False, None, why, object_id, UNREACHABLE)
        done = SkillResult(True, None, None, object_id)
        return in_hand(self, lambda: done if point_at(self, object_id) else failed)

    def home(self) -> SkillResult:
        """Moves the arm to HOME (up and back, out of the camera's view), rising first if needed
        (`sim.point.go_home`)."""
        failed = SkillResult(False, None, "no free way home")
        return in_hand(self, lambda: SkillResult(True) if go_home(self) else failed)
