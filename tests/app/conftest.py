"""Fixtures for the app's tests: a viewer on a free loopback port and headless Chromium pages; for
the dialogue with the real robot (app.bridge joins them): the real grounder (shipped weights),
real rendered scenes with the simulated arm, and a session that talks to the manager and checks,
after every turn, that what it says it holds is what the robot holds."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import ExitStack
from dataclasses import dataclass

import pytest
import torch
from playwright.sync_api import Page

from app.bench.screenshot import chromium_page
from app.bridge import TORCH_THREADS, SimDialogRobot, is_object, session, truth_objects
from app.web.config import ViewConfig
from app.web.view import SceneView
from dialog import DialogManager, Turn
from grounding import Grounder
from sim import World
from sim.dataset.geometry import Obj


@pytest.fixture
def open_page() -> Iterator[Callable[[str], Page]]:
    """Opens URLs in headless Chromium (Debian's, fresh profile, 1280x800), closed afterwards."""
    with ExitStack() as stack:
        yield lambda url: stack.enter_context(chromium_page(url))


@pytest.fixture
def scene_view() -> Iterator[SceneView]:
    """The viewer of scene 0 (8 objects) served in-process on a free 127.0.0.1 port."""
    with SceneView(ViewConfig(seed=0, objects=8, port=0)) as view:
        yield view


@pytest.fixture(scope="session")
def grounder() -> Grounder:
    torch.set_num_threads(TORCH_THREADS)  # small networks on shared cores
    return Grounder()


@dataclass
class Session:
    """A dialogue on one scene: the world, the adapted robot, the manager, the opening turn."""

    world: World
    robot: SimDialogRobot
    manager: DialogManager
    opening: Turn

    def say(self, text: str) -> Turn:
        """One user turn; checks that `holding` is what the simulated gripper holds."""
        turn = self.manager.handle(text)
        assert turn.holding == self.robot.robot.holding == self.manager.holding
        assert self.manager.failures == 0, "the manager caught an exception"
        return turn

    def objects(self) -> list[Obj]:
        """scene.json's objects as they are now."""
        return truth_objects(self.world)

    def obj(self, object_id: int) -> Obj:
        return next(o for o in self.objects() if o["id"] == object_id)

    def shows(self, turn: Turn, object_id: int) -> bool:
        """Whether the turn highlights that object (IoU above 0.5 with its true box)."""
        box = turn.highlight.box if turn.highlight is not None else None
        return is_object(box, self.obj(object_id))

    def answer_until(self, turn: Turn, object_id: int, most: int = 6) -> Turn:
        """Answer as a person who means `object_id` would: "no" until it is highlighted, then
        "yes"; the turn after the "yes"."""
        for _ in range(most):
            assert turn.state.confirming, turn.say
            if self.shows(turn, object_id):
                return self.say("yes")
            turn = self.say("no")
        raise AssertionError(f"object {object_id} was never asked about: {turn.say}")


@pytest.fixture
def dialog(grounder: Grounder) -> Iterator[Callable[..., Session]]:
    """Opens dialogues on scenes (seed, objects); each world is closed afterwards."""
    with ExitStack() as stack:

        def open_session(seed: int, objects: int = 6) -> Session:
            s = stack.enter_context(session(seed, objects, grounder))
            return Session(s.world, s.robot, s.manager, s.manager.start())

        yield open_session
