"""Trying a plan on a copy of the physics state before the arm moves (pybullet saveState /
restoreState, in memory).

    with Rehearsal(world, arm, state=(robot.holding, robot.offset)) as take:
        result = run_the_plan()          # steps the world as the real arm would
        if result.ok:
            take.keep()                  # the world goes on from here
    # not kept: every body, joint, velocity, contact and motor command is as it was

A kept rehearsal is the execution: the world goes on from the rehearsed state, and running the
plan twice would only cost time. A viewer that must see the arm move (the app) runs it again
from the restored state; pybullet's saved state leaves out the solver's contact cache, so that
second run can end a few millimetres apart (8 mm on a held cup in tests/sim/test_place.py), and
its own result, judged as the first was, is the one reported. Unwatched, a rehearsal that ended
ok with a flaw, used for want of a better one, is kept as it ended (`Saved`, the world at its
end) where its run once more fails (`rehearse`: which of a skill's rehearsed plans is kept). What
a real robot would have to perceive to rehearse so is in the README.

A request (one pick and place, with everything it nests: the places rehearsed with each grasp,
a regrasp, a retake; a pick and the place of what it took count as one; a put down on the table
is one of its own) may rehearse at most REQUEST_REHEARSALS plans (`Budget`; the set down that
starts a regrasp or a retake is the one way it has, not a choice among plans, and is not
counted): a count, not a clock, so that the same scene gives the same answer on any machine,
and the worst request stays within issue 28's 10 s on two cores. When it runs out, the answer
is what the rehearsals so far found.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from functools import wraps
from types import TracebackType
from typing import TYPE_CHECKING, Any, Concatenate, ParamSpec, Protocol, TypeVar

import pybullet as p

from sim.motion import Arm
from sim.result import ASKEW, BLOCKED, FELL, KNOCKED, SLIPPED, UNREACHABLE, SkillResult
from sim.world import World

if TYPE_CHECKING:
    from sim.skills import Attempt, Robot


class Saved:
    """The physics state as it is now (pybullet saveState, in memory), with the arm's motor
    commands and the caller's own state (any value, given back by `restore`); `free` lets it go."""

    def __init__(self, world: World, arm: Arm, state: Any = None) -> None:
        self.world = world
        self.arm = arm
        self.state = state
        self._id = p.saveState(physicsClientId=world.client)
        self._commands = {k: (a.copy(), b.copy()) for k, (a, b) in arm.commands.items()}

    def restore(self) -> Any:
        """Puts the world and the motors back as they were when saved; returns `state`."""
        p.restoreState(self._id, physicsClientId=self.world.client)
        self.arm.reissue(self._commands)
        return self.state

    def free(self) -> None:
        if p.isConnected(self.world.client):
            p.removeState(self._id, physicsClientId=self.world.client)


class Rehearsal:
    """A saved physics state with the arm's motor commands and the caller's own state (any
    value, given back by `restore`); restored on leaving the block unless `keep()` was called."""

    def __init__(self, world: World, arm: Arm, state: Any = None) -> None:
        self.world = world
        self.arm = arm
        self.state = state
        self.kept = False
        self._saved: Saved | None = None

    def __enter__(self) -> Rehearsal:
        self._saved = Saved(self.world, self.arm, self.state)
        return self

    def keep(self) -> None:
        """The rehearsed state becomes the world's: nothing is put back on leaving."""
        self.kept = True

    def restore(self) -> Any:
        """Puts the world and the motors back as they were on entering; returns `state`."""
        assert self._saved is not None, "restore() inside the with block only"
        return self._saved.restore()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        assert self._saved is not None
        try:
            if not self.kept and p.isConnected(self.world.client):
                self.restore()
        finally:
            self._saved.free()


@dataclass(frozen=True)
class Flawed:
    """A rehearsal that ended ok with a flaw (`sim.skills.Robot._flaw`), unwatched: the world,
    the motors and the robot's hand (`Robot.hand`) at its end, its result, and its time (s)."""

    end: Saved
    result: SkillResult
    seconds: float


def rehearse(
    robot: Robot,
    plans: Iterable[Attempt | SkillResult],
    limit: int,
    flaw: Callable[[SkillResult], str | None] | None = None,
) -> SkillResult:
    """Rehearses the attempts in turn on the robot (a SkillResult among them is a plan that
    failed while planning) until one ends ok without a flaw (`Robot._flaw`: it knocked
    something; `flaw` may name more); that one is kept. If none does, the first that ended ok
    with a flaw is run once more, flaws accepted, and kept if it ends ok; if not, unwatched, that
    first is kept as its rehearsal ended; else the world is as it was and the answer is the most
    telling failure (blocked before other kinds). Each plan rehearsed counts against the
    request's budget (`Budget`); when it is spent, no more are tried."""
    budget = robot.budget
    if budget.spent:
        why = f"no plan worked in the {budget.limit} rehearsals one request may take"
        return SkillResult(False, None, why, None, UNREACHABLE)
    failures: list[SkillResult] = []
    second_best: Attempt | None = None
    # Unwatched, the end of the first rehearsal that ended ok with a flaw is saved: run again
    # from the saved start it may end otherwise, better (bench --beyond seed 2409: a bowl taken
    # out of a bowl dragged that one along, and not in the second run) or worse (seed 2241: a
    # ball held above its middle out of a bowl slipped out in the second run).
    flawed: list[Flawed] = []
    tried = 0
    try:
        for plan in plans:
            if isinstance(plan, SkillResult):
                failures.append(plan)
                continue
            if tried >= limit or not budget.take():
                break
            tried += 1
            result = robot._try(plan, flaw, None if flawed else flawed)
            if result.ok:
                return replace(result, rehearsals=tried)
            if result.cause in (KNOCKED, ASKEW) and second_best is None:
                second_best = plan
            failures.append(result)
            if budget.spent:  # planning the next would be wasted
                break
        if second_best is not None and budget.take():
            tried += 1
            result = robot._try(second_best, accept_flaws=True)
            if result.ok:
                return replace(result, rehearsals=tried)
        if flawed:  # its time was counted as put back: it is kept after all
            first = flawed[0]
            robot.hand = first.end.restore()
            robot.rehearsal_s -= first.seconds
            return replace(first.result, rehearsals=tried)
    finally:
        for each in flawed:
            each.end.free()
    if not failures:
        return SkillResult(False, None, "no plan found", None, UNREACHABLE, rehearsals=tried)
    order = (FELL, SLIPPED, KNOCKED, BLOCKED, UNREACHABLE)
    best = min(failures, key=lambda r: order.index(r.cause) if r.cause in order else len(order))
    return replace(best, rehearsals=tried)


# Plans one request may rehearse, nested ones included: a pick and place that works at once takes
# 2 (the pick, and the place). A rehearsal costs 0.45-1.3 s wall on two cores
# beside a training job (bench --suite robot, seeds 41-68: 7 rehearsals in the slowest, 6.3 s);
# 8 of them leave a request's worst case near 6-8 s with its planning, under issue 28's 10 s.
REQUEST_REHEARSALS = 8


class Budget:
    """The rehearsals left to the request under way (None: none is under way, no limit), and
    those a pick left to the place of what it took (`rest`): a pick and that place are one pick
    and place, and share the limit."""

    def __init__(self, limit: int = REQUEST_REHEARSALS) -> None:
        if limit < 1:
            raise ValueError(f"a request needs at least one rehearsal, got {limit}")
        self.limit = limit
        self.left: int | None = None
        self.rest: int | None = None
        self._hand_on = False

    @contextmanager
    def request(self, follows: bool = False) -> Iterator[None]:
        """One request: the outermost sets `left` to the limit (follows: to what the request
        before it handed on, if it did), nested ones share it."""
        outermost = self.left is None
        if outermost:
            self.left = self.rest if follows and self.rest is not None else self.limit
            self.rest, self._hand_on = None, False
        try:
            yield
        finally:
            if outermost:
                self.rest = self.left if self._hand_on else None
                self.left = None

    def hand_on(self) -> None:
        """What is left of this request's rehearsals goes to the next request that follows it."""
        self._hand_on = True

    def take(self) -> bool:
        """Whether one more rehearsal may run (counted if so)."""
        if self.left is None:
            return True
        if self.left <= 0:
            return False
        self.left -= 1
        return True

    @property
    def spent(self) -> bool:
        """Whether the request under way has no rehearsal left."""
        return self.left is not None and self.left <= 0


class _Budgeted(Protocol):
    budget: Budget


S = TypeVar("S", bound=_Budgeted)
P = ParamSpec("P")
T = TypeVar("T")


def one_request(
    follows: bool = False,
) -> Callable[[Callable[Concatenate[S, P], T]], Callable[Concatenate[S, P], T]]:
    """A skill method run as one request: it and all it calls share `self.budget` (follows: it
    goes on with what the request before it handed on, `Budget.hand_on`)."""

    def decorate(method: Callable[Concatenate[S, P], T]) -> Callable[Concatenate[S, P], T]:
        @wraps(method)
        def run(self: S, *args: P.args, **kwargs: P.kwargs) -> T:
            with self.budget.request(follows):
                return method(self, *args, **kwargs)

        return run

    return decorate
