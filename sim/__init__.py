"""Simulated world: table, Kinova MICO arm, objects, RGB-D camera, robot skills, data sets."""

import os as _os
import sys as _sys


def _import_pybullet_quietly() -> None:
    """pybullet prints its build time on stderr when imported; the CLI keeps stderr for its
    one-line error messages, so that line goes to /dev/null."""
    if "pybullet" in _sys.modules:
        return
    _sys.stderr.flush()
    saved = _os.dup(2)
    devnull = _os.open(_os.devnull, _os.O_WRONLY)
    try:
        _os.dup2(devnull, 2)
        import pybullet  # noqa: F401
    finally:
        _os.dup2(saved, 2)
        _os.close(saved)
        _os.close(devnull)


_import_pybullet_quietly()


from sim.camera import CameraConfig, RenderedFrame, render, scene_record  # noqa: E402
from sim.errors import SimError  # noqa: E402
from sim.io import save_scene, write_scene  # noqa: E402
from sim.objects import CATEGORIES, COLORS, SIZES, ObjectSpec, create_body  # noqa: E402
from sim.scene import SceneConfig, sample_scene  # noqa: E402
from sim.sensor import SENSOR_NAMES, apply_sensor  # noqa: E402
from sim.world import World  # noqa: E402

__all__ = [
    "CATEGORIES",
    "COLORS",
    "SENSOR_NAMES",
    "SIZES",
    "CameraConfig",
    "ObjectSpec",
    "RenderedFrame",
    "SceneConfig",
    "SimError",
    "World",
    "apply_sensor",
    "create_body",
    "render",
    "sample_scene",
    "save_scene",
    "scene_record",
    "write_scene",
]

from sim.pick_place import PickPlaceConfig, pick_and_place  # noqa: E402
from sim.skills import Robot, RobotConfig, SkillResult  # noqa: E402

__all__ += ["PickPlaceConfig", "Robot", "RobotConfig", "SkillResult", "pick_and_place"]

from sim.support import (  # noqa: E402
    Support,
    check_support,
    place_relation,
    poses,
    refusal,
    set_refusal,
)

__all__ += ["Support", "check_support", "place_relation", "poses", "refusal", "set_refusal"]
