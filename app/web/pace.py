"""The arm at the simulation's own pace: simulated seconds never run ahead of wall-clock seconds.

    pace(robot, on_tick=lambda sim_s: view.show_arm(), tick_hz=25)   # then robot.pick(3) ...

The skills step pybullet as fast as the CPU allows (a 6.5 s pick takes about 0.5 s), so a viewer
that only polled the arm would show it racing. `PacedArm` sleeps after each simulation step
until wall-clock time has caught up with simulated time, and calls `on_tick` on the skill's
own thread every 1 / tick_hz simulated seconds, so the browser receives the joint states while
the skill runs, spaced as the simulation spaces them. Time spent planning between motions is
not made up by running faster afterwards: the clock restarts from now, and while the simulation
cannot keep up (a loaded machine) some ticks are skipped rather than slow it further.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from sim.motion import Arm
from sim.skills import Robot

# Sleeps shorter than this are left to accumulate (a sleep per 1/240 s step costs more than it
# keeps); simulated time may lead wall-clock time by at most this much.
MIN_SLEEP = 0.004
# Behind wall-clock time by more than this (planning, rendering): restart the clock from now.
MAX_LAG = 0.05
# While the simulation cannot keep up with the wall clock, at most this many ticks in a row are
# skipped (drawing would slow it further); the ones kept stay at their simulated times.
MAX_SKIPPED = 2


class Pacer:
    """Holds simulated time to wall-clock time; `advance(dt)` after each simulation step."""

    def __init__(
        self, on_tick: Callable[[float], None], tick_hz: float, clock: Callable[[], float]
    ) -> None:
        if not 1.0 <= tick_hz <= 240.0:
            raise ValueError(f"tick_hz must be from 1 to 240, got {tick_hz}.")
        self.on_tick = on_tick
        self.tick_s = 1.0 / tick_hz
        self.clock = clock
        self.sim_s = 0.0  # simulated seconds stepped so far
        self._wall0: float | None = None  # wall-clock time at which sim_s was 0
        self._next_tick = 0.0
        self._late = False  # the last step found the simulation behind the wall clock
        self._skipped = 0

    def advance(self, dt: float) -> None:
        """One step of dt simulated seconds was taken: sleep if it ran ahead, tick if due."""
        self.sim_s += dt
        now = self.clock()
        late = self._wall0 is not None and now - (self._wall0 + self.sim_s) > MAX_LAG
        if self._wall0 is None or late:
            self._wall0 = now - self.sim_s
        self._late = self._late or late
        ahead = self._wall0 + self.sim_s - now
        if ahead > MIN_SLEEP:
            time.sleep(ahead)
        if self.sim_s >= self._next_tick:
            self._next_tick = self.sim_s + self.tick_s
            if self._late and self._skipped < MAX_SKIPPED:
                self._skipped += 1
            else:
                self._skipped = 0
                self.on_tick(self.sim_s)
            self._late = False


class PacedArm(Arm):
    """The same arm (same body, kinematics and motion config), each step paced by a `Pacer`.

    `Arm._step` is the one place every motion (move, hold, fingers) steps the simulation, so it
    is the place to pace; sim/ offers no public per-step hook.
    """

    def __init__(self, arm: Arm, pacer: Pacer) -> None:
        super().__init__(arm.client, arm.body, arm.kin, arm.config)
        self.steps = arm.steps
        self.commands = arm.commands  # one body, one set of motor commands
        self.pacer = pacer

    def _step(self) -> None:
        super()._step()
        self.pacer.advance(self.dt)


def pace(
    robot: Robot,
    on_tick: Callable[[float], None],
    tick_hz: float = 25.0,
    clock: Callable[[], float] = time.monotonic,
) -> Pacer:
    """Makes `robot`'s skills run at wall-clock pace, calling on_tick(simulated s) at tick_hz."""
    pacer = Pacer(on_tick, tick_hz, clock)
    robot.arm = PacedArm(robot.arm, pacer)
    return pacer
