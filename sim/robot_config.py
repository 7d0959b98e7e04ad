"""How the simulated MICO's skills move and grasp (`sim.skills.Robot`): `RobotConfig`."""

from __future__ import annotations

from dataclasses import dataclass, field

from sim.grasps import GraspConfig
from sim.mico import FINGER_EFFORT
from sim.motion import MotionConfig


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
    near_radius: float = 0.18  # m around a path point within which objects count as nearby
    pick_at_distance: float = 0.06  # m beyond an object's footprint that pick_at still accepts

    def __post_init__(self) -> None:
        if not 0.0 < self.min_lift < self.lift_height:
            raise ValueError(f"min_lift {self.min_lift} must be in (0, lift_height)")
        if not 0.0 < self.grip_force <= FINGER_EFFORT:
            raise ValueError(f"grip_force {self.grip_force} must be in (0, {FINGER_EFFORT}] N m")
        for distance in ("approach_distance", "clearance", "near_radius"):
            if getattr(self, distance) <= 0:
                raise ValueError(f"{distance} must be positive, got {getattr(self, distance)}")
