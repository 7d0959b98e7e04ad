"""One pick (and place) on a fresh world: what `refground robot` runs (CONTRACT.md)."""

from __future__ import annotations

from dataclasses import dataclass, field

from sim.errors import SimError
from sim.scene import SceneConfig
from sim.skills import Robot, RobotConfig
from sim.world import World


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
        for flag, value in (("pick", self.pick), ("place", self.place)):
            if value is None and flag == "place":
                continue
            if isinstance(value, bool) or not isinstance(value, int) or value not in ids:
                raise SimError(
                    f"--{flag} {value!r} is not an object of this scene; ids are 1 to "
                    f"{self.scene.objects}."
                )


def pick_and_place(cfg: PickPlaceConfig) -> dict:
    """Runs a pick (and a place) on a fresh world; the CONTRACT.md `refground robot` dict:
    {"pick": {"ok", "grasp", "reason"}, "place": {"ok", "reason"} | None,
    "final": [{"id", "position"}]} with positions in metres. Pick and place are one rehearsed
    plan (`Robot.pick_and_place`): a place that no plan makes work is refused before the arm
    moves, and nothing is picked. "grasp" is the one used, or where none was, the paper's rule's
    kind."""
    with World(cfg.scene) as world:
        robot = Robot(world, cfg.robot)
        try:
            placed = None
            if cfg.place is None:
                picked = robot.pick(cfg.pick)
            else:
                picked, placed = robot.pick_and_place(cfg.pick, cfg.place)
            grasp = picked.grasp or robot.grasp_kind(world.spec(cfg.pick))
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
