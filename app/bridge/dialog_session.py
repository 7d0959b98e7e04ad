"""One dialogue over the simulated world: World + Robot + the robot adapter + DialogManager, as
`refground dialog`, the dialogue bench and the dialogue tests use it (the app keeps its manager
across scenes and builds only the world half, `open_robot`).

    with session(seed=1, objects=6, grounder=grounder) as s:
        s.manager.start()
        s.manager.handle("pick up the yellow block")
        s.robot.final()                         # every object's id and position
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from app.bridge.robot_adapter import SimDialogRobot
from dialog import DialogConfig, DialogGrounder, DialogManager
from grounding import box_iou
from sim import CameraConfig, Robot, SceneConfig, World, render, scene_record
from sim.dataset.geometry import Obj, with_view


def open_robot(scene: SceneConfig, camera: CameraConfig | None = None) -> SimDialogRobot:
    """The world of `scene` with the MICO arm (`sim.Robot`) in it, as the dialogue's robot seen
    through `camera` (the default camera when None). Close it with `close_robot`."""
    world = World(scene, robot=True)
    try:
        return SimDialogRobot(world, Robot(world), camera)
    except BaseException:
        world.close()
        raise


def close_robot(adapter: SimDialogRobot) -> None:
    """Closes the arm, then its world."""
    adapter.close()
    adapter.world.close()


@dataclass(frozen=True)
class DialogSession:
    """A dialogue on one scene: its world, the arm as the dialogue's robot, and the manager."""

    world: World
    robot: SimDialogRobot
    manager: DialogManager


@contextmanager
def session(
    seed: int, objects: int = 8, grounder: DialogGrounder | None = None,
    cfg: DialogConfig | None = None,
) -> Iterator[DialogSession]:  # fmt: skip
    """A dialogue on scene `seed` with `objects` objects, over `grounder` (the shipped weights'
    `grounding.Grounder` when None) and the simulated arm; nothing is said yet (`start`). The
    arm and the world are closed when the block ends."""
    scene = SceneConfig(seed=seed, objects=objects)
    if grounder is None:
        from grounding import Grounder

        grounder = Grounder()
    adapter = open_robot(scene)
    try:
        yield DialogSession(adapter.world, adapter, DialogManager(grounder, adapter, cfg))
    finally:
        close_robot(adapter)


def truth_objects(world: World) -> list[Obj]:
    """scene.json's objects of the world as it is now, with `u` and `depth` (the generator's)."""
    frame = render(world)
    return with_view(scene_record(world, frame)["objects"], frame.K, frame.T_world_from_camera)


def is_object(box: tuple[float, float, float, float] | None, obj: Obj) -> bool:
    """Whether a highlighted box is the object (IoU above RefCOCO's 0.5 with its box)."""
    if box is None:
        return False
    iou = box_iou(np.array([box], float), np.array([obj["box"]], float))
    return float(iou[0, 0]) > 0.5
