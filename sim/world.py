"""The simulated world: one pybullet DIRECT client with the table, a scene's objects and the arm.

Example::

    with World(SceneConfig(seed=3, objects=8)) as world:
        print(world.object_position(1))
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Sequence
from types import TracebackType

import numpy as np
import pybullet as p

from sim import layout
from sim.errors import SimError
from sim.objects import ObjectSpec, create_body
from sim.scene import SceneConfig, sample_scene

TIME_STEP = 1.0 / 240.0  # pybullet's default step, s
TABLE_RGBA = (0.66, 0.52, 0.38, 1.0)  # light wood
TABLE_FRICTION = 0.8
# Settling stops once every object is slower than these (m/s, rad/s), checked every few steps.
SETTLE_LINEAR, SETTLE_ANGULAR = 2e-3, 2e-2
SETTLE_CHECK_EVERY = 4
SETTLE_MAX_STEPS = 240
# The floor under the table (m, the top of a 75 cm table at z = 0): what is knocked off lands on
# it, nothing falls without end. Collision only, so no rendered frame shows it.
FLOOR_Z = -0.75
FLOOR_HALF = 3.0  # m, half the floor's side
# Below this height (m) an object is off the table (on the floor, or falling there).
OFF_TABLE_Z = -0.1
# Visual-only copies of objects (for rendering one object alone) stand this far apart, well beyond
# the camera's far plane (sim.camera.MAX_FAR), below the table.
SOLO_SPACING = 25.0


class World:
    """Table, objects (settled) and, when robot is True, the MICO arm from `sim.mico`.

    Attributes: client (pybullet client id), cfg, specs (list[ObjectSpec], ids 1..K),
    bodies (dict scene id -> pybullet body id), robot_body (int | None), table_body (int),
    floor_body (int). The scene settles before the floor is added and before pybullet is told to
    order its contact pairs deterministically (which makes `sim.rehearsal`'s saved states replay
    to the bit), so a seed's scene is as it always was.
    """

    def __init__(self, cfg: SceneConfig | None = None, robot: bool = True) -> None:
        self.cfg = cfg or SceneConfig()
        self.client = p.connect(p.DIRECT)
        try:
            p.setGravity(0.0, 0.0, -9.81, physicsClientId=self.client)
            p.setTimeStep(TIME_STEP, physicsClientId=self.client)
            self.table_body = self._add_table()
            self.robot_body = self._add_robot() if robot else None
            self.specs: list[ObjectSpec] = sample_scene(self.cfg)
            self.bodies: dict[int, int] = {s.id: create_body(self.client, s) for s in self.specs}
            self._solo: dict[int, int] = {}
            self.settle()
            self.floor_body = self._add_floor()
            p.setPhysicsEngineParameter(
                deterministicOverlappingPairs=1, physicsClientId=self.client
            )
        except BaseException:
            self.close()
            raise

    def _add_table(self) -> int:
        x0, x1, y0, y1 = layout.TABLE_EXTENT
        half = (0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.5 * layout.TABLE_THICKNESS)
        centre = (0.5 * (x0 + x1), 0.5 * (y0 + y1), -half[2])
        c = self.client
        body = p.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=p.createCollisionShape(
                p.GEOM_BOX, halfExtents=half, physicsClientId=c
            ),
            baseVisualShapeIndex=p.createVisualShape(
                p.GEOM_BOX, halfExtents=half, rgbaColor=TABLE_RGBA, physicsClientId=c
            ),
            basePosition=centre,
            physicsClientId=c,
        )
        p.changeDynamics(body, -1, lateralFriction=TABLE_FRICTION, physicsClientId=c)
        return body

    def _add_floor(self) -> int:
        c = self.client
        half = (FLOOR_HALF, FLOOR_HALF, 0.05)
        body = p.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=p.createCollisionShape(
                p.GEOM_BOX, halfExtents=half, physicsClientId=c
            ),
            basePosition=(0.35, 0.0, FLOOR_Z - half[2]),
            physicsClientId=c,
        )
        p.changeDynamics(body, -1, lateralFriction=TABLE_FRICTION, physicsClientId=c)
        return body

    def _add_robot(self) -> int | None:
        """The MICO at the origin holding its home pose, or None until sim.mico exists."""
        try:
            mico = importlib.import_module("sim.mico")
        except ModuleNotFoundError as exc:
            if exc.name != "sim.mico":
                raise
            return None
        return int(mico.load_mico(self.client))

    def _check_id(self, object_id: int) -> int:
        if object_id not in self.bodies:
            valid = ", ".join(str(i) for i in self.bodies)
            raise SimError(f"there is no object {object_id!r} in this scene; ids are {valid}.")
        return self.bodies[object_id]

    def object_position(self, object_id: int) -> tuple[float, float, float]:
        """World position (metres) of the object's origin (its main part's centre)."""
        pos, _ = p.getBasePositionAndOrientation(
            self._check_id(object_id), physicsClientId=self.client
        )
        return float(pos[0]), float(pos[1]), float(pos[2])

    def object_pose(self, object_id: int) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,) metres, quaternion (4,) x y z w) of the object in the world."""
        pos, orn = p.getBasePositionAndOrientation(
            self._check_id(object_id), physicsClientId=self.client
        )
        return np.array(pos), np.array(orn)

    # --- queries -------------------------------------------------------------------------------

    def spec(self, object_id: int) -> ObjectSpec:
        """The object's spec; SimError naming the ids there are if no object has this id."""
        self._check_id(object_id)
        return next(s for s in self.specs if s.id == object_id)

    def aabb(self, object_id: int) -> tuple[np.ndarray, np.ndarray]:
        """The object's world axis-aligned box: (low corner (3,), high corner (3,)) metres."""
        lo, hi = p.getAABB(self._check_id(object_id), physicsClientId=self.client)
        return np.array(lo), np.array(hi)

    def obstacles(self, *exclude: int) -> list[int]:
        """Body ids of the table and of every object but the excluded scene ids."""
        skip = set(exclude)
        return [self.table_body] + [b for i, b in self.bodies.items() if i not in skip]

    def top_near(self, xy: np.ndarray, radius: float, *exclude: int) -> float:
        """Highest top (m) of the objects (but the excluded ids) whose boxes come within radius
        of the point (x, y); 0 (the table) where there is none."""
        top = 0.0
        for i in self.bodies:
            if i in exclude:
                continue
            lo, hi = self.aabb(i)
            centre = 0.5 * (lo[:2] + hi[:2])
            reach = 0.5 * float(np.linalg.norm(hi[:2] - lo[:2]))
            if np.linalg.norm(centre - np.asarray(xy)[:2]) < radius + reach:
                top = max(top, float(hi[2]))
        return top

    def object_near(self, position: Sequence[float], within: float) -> int | None:
        """Scene id of the object whose footprint (the circle inside its box on the table) is
        nearest the point (x, y[, z]) metres, if its edge lies within `within` m of it."""
        xy = np.asarray(position, float)[:2]
        best: tuple[float, int] | None = None
        for i in self.bodies:
            lo, hi = self.aabb(i)
            centre = 0.5 * (lo[:2] + hi[:2])
            radius = 0.5 * float(np.min(hi[:2] - lo[:2]))
            gap = max(0.0, float(np.linalg.norm(centre - xy)) - radius)
            if best is None or gap < best[0]:
                best = (gap, i)
        return None if best is None or best[0] > within else best[1]

    def object_of(self, body: int) -> int | None:
        """The scene id of a pybullet body, None for the table, floor, arm or anything else."""
        return next((i for i, b in self.bodies.items() if b == body), None)

    def name_of(self, body: int) -> str:
        """How people name a body: "the blue bowl", "the table", "the floor", "the arm itself"."""
        if body == self.table_body:
            return "the table"
        if body == self.floor_body:
            return "the floor"
        if body == self.robot_body:
            return "the arm itself"
        object_id = self.object_of(body)
        if object_id is None:
            return f"body {body}"
        spec = self.spec(object_id)
        return f"the {spec.color} {spec.category}"

    def off_table(self, object_id: int) -> bool:
        """Whether the object has fallen off the table (it lies on the floor or is falling)."""
        return self.object_position(object_id)[2] < OFF_TABLE_Z

    def settle(self, max_steps: int = SETTLE_MAX_STEPS) -> int:
        """Steps the simulation until every object is at rest (or max_steps); returns the steps."""
        steps = 0
        while steps < max_steps:
            for _ in range(SETTLE_CHECK_EVERY):
                p.stepSimulation(physicsClientId=self.client)
            steps += SETTLE_CHECK_EVERY
            if self._at_rest():
                break
        return steps

    def _at_rest(self) -> bool:
        for body in self.bodies.values():
            lin, ang = p.getBaseVelocity(body, physicsClientId=self.client)
            if math.hypot(*lin) > SETTLE_LINEAR or math.hypot(*ang) > SETTLE_ANGULAR:
                return False
        return True

    def solo_copy(self, object_id: int) -> tuple[int, np.ndarray]:
        """A visual-only copy of the object at its current pose shifted by an offset that puts it
        far from everything else: (copy body id, offset (3,) metres). A camera shifted by the same
        offset sees the object alone, as if nothing occluded it."""
        body = self._check_id(object_id)
        offset = np.array([0.0, 0.0, -SOLO_SPACING * object_id])
        if object_id not in self._solo:
            spec = self.spec(object_id)
            self._solo[object_id] = create_body(self.client, spec, visual_only=True)
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=self.client)
        copy = self._solo[object_id]
        p.resetBasePositionAndOrientation(
            copy, (np.array(pos) + offset).tolist(), orn, physicsClientId=self.client
        )
        return copy, offset

    def close(self) -> None:
        """Disconnects the client (safe to call twice)."""
        if p.isConnected(self.client):
            p.disconnect(self.client)

    def __enter__(self) -> World:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
