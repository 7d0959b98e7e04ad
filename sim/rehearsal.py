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
its own result, judged as the first was, is the one reported. What a real robot would have to
perceive to rehearse so is in the README.
"""

from __future__ import annotations

from types import TracebackType
from typing import Any

import numpy as np
import pybullet as p

from sim.motion import Arm
from sim.world import World


class Rehearsal:
    """A saved physics state with the arm's motor commands and the caller's own state (any
    value, given back by `restore`); restored on leaving the block unless `keep()` was called."""

    def __init__(self, world: World, arm: Arm, state: Any = None) -> None:
        self.world = world
        self.arm = arm
        self.state = state
        self.kept = False
        self._id: int | None = None
        self._commands: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def __enter__(self) -> Rehearsal:
        self._id = p.saveState(physicsClientId=self.world.client)
        self._commands = {k: (a.copy(), b.copy()) for k, (a, b) in self.arm.commands.items()}
        return self

    def keep(self) -> None:
        """The rehearsed state becomes the world's: nothing is put back on leaving."""
        self.kept = True

    def restore(self) -> Any:
        """Puts the world and the motors back as they were on entering; returns `state`."""
        assert self._id is not None, "restore() inside the with block only"
        p.restoreState(self._id, physicsClientId=self.world.client)
        self.arm.reissue(self._commands)
        return self.state

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        assert self._id is not None
        try:
            if not self.kept and p.isConnected(self.world.client):
                self.restore()
        finally:
            if p.isConnected(self.world.client):
                p.removeState(self._id, physicsClientId=self.world.client)
