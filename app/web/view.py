"""`refground view`: the simulated scene in the browser, with a panel to pick and place by id.

    refground view --seed 3 --objects 8      # then open http://127.0.0.1:8080

`SceneView` owns the `ViserServer`, the scene nodes (`app.viewer_scene.SceneNodes`: the camera's
coloured point cloud, the table, the camera frustum, the arm drawn from its URDF) and the panel.
Skills run one at a time in a worker thread at the simulation's own pace (`app.web.pace`),
streaming the arm's joint states to the browser as they go; the point cloud is re-rendered after
each action.
"""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import ExitStack
from types import TracebackType
from typing import Any, TypeVar

import viser

from app.web.config import ViewConfig, check_port_free
from app.web.pace import pace
from app.web.scene import SceneNodes
from app.web.server import start_server, wait_for_interrupt
from sim import CameraConfig, ObjectSpec, RenderedFrame, SceneConfig, World, render
from sim.skills import Robot, SkillResult

T = TypeVar("T")


def object_label(spec: ObjectSpec) -> str:
    """The panel's name of an object: "3: red cup"."""
    return f"{spec.id}: {spec.color} {spec.category}"


def skill_line(verb: str, object_id: int | None, result: SkillResult) -> str:
    """One line for a skill's result: "Pick 3: done (top-down)." or "Place 5: failed, <why>."."""
    what = verb if object_id is None else f"{verb} {object_id}"
    if result.ok:
        return f"{what}: done" + (f" ({result.grasp})." if result.grasp else ".")
    return f"{what}: failed, {result.reason}."


class SceneView:
    """The browser view of one simulated scene; `pick`, `place`, `home`, `new_scene` act on it.

    The actions block until done, run one at a time and may be called from any thread; the
    panel's buttons queue the same actions on the worker thread (`submit`).
    """

    def __init__(self, cfg: ViewConfig | None = None) -> None:
        self.cfg = cfg or ViewConfig()
        if self.cfg.port != 0:
            check_port_free(self.cfg.host, self.cfg.port)
        self._camera = CameraConfig()
        self._lock = threading.RLock()
        with ExitStack() as undo:  # on any failure, close what was opened so far
            self._world = World(SceneConfig(seed=self.cfg.seed, objects=self.cfg.objects))
            undo.callback(self._world.close)
            self._robot = self._paced(Robot(self._world))
            undo.callback(self._robot.close)
            self.server = start_server(self.cfg.host, self.cfg.port, undo)
            self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="refground-view")
            undo.callback(self._worker.shutdown)
            self._nodes = SceneNodes(
                self.server, self._camera, self.cfg.max_points, self.cfg.point_size
            )
            self._refresh()
            self._build_panel()
            undo.pop_all()

    # ---- public surface -------------------------------------------------------------------

    @property
    def url(self) -> str:
        """Where the browser finds the view, e.g. http://127.0.0.1:8080."""
        return f"http://{self.cfg.host}:{self.server.get_port()}"

    @property
    def world(self) -> World:
        """The simulated world now shown (replaced by `new_scene`)."""
        return self._world

    @property
    def robot(self) -> Robot:
        """The skills of the arm in `world`."""
        return self._robot

    @property
    def frame(self) -> RenderedFrame:
        """The camera frame now shown as the point cloud (re-rendered after every action)."""
        return self._frame

    @property
    def choices(self) -> tuple[str, ...]:
        """The panel's object choices, "id: colour category", in id order."""
        return tuple(self._object.options)

    @property
    def status(self) -> str:
        """The panel's status line (markdown): the last action's outcome and what is held."""
        return str(self._status.content)

    def pick(self, object_id: int) -> SkillResult:
        """Picks scene object `object_id`, streaming the arm's motion; the robot's result."""
        result = self._act(lambda: self._robot.pick(object_id))
        self._say(skill_line("Pick", object_id, result))
        return result

    def place(self, object_id: int) -> SkillResult:
        """Places the held object on or in object `object_id`; the robot's result."""
        result = self._act(lambda: self._robot.place(object_id))
        self._say(skill_line("Place", object_id, result))
        return result

    def home(self) -> SkillResult:
        """Moves the arm back to its home pose; the robot's result."""
        result = self._act(self._robot.home)
        self._say(skill_line("Home", None, result))
        return result

    def new_scene(self, seed: int, objects: int | None = None) -> None:
        """Replaces the world by scene `seed` (same object count unless given) and redraws it."""
        scene = SceneConfig(seed=seed, objects=self.cfg.objects if objects is None else objects)
        with self._lock:
            self._say(f"Building scene {scene.seed}...")
            world = World(scene)
            self._robot.close()
            self._world.close()
            self._world, self._robot = world, self._paced(Robot(world))
            self._refresh()
            options = [object_label(s) for s in world.specs]
            self._object.options = options  # resets the choice to the first object
            # viser's value setters exist; mypy misreads them as read-only.
            self._seed.value = scene.seed + 1  # type: ignore[misc]
            self._say(f"Scene {scene.seed}, {len(world.specs)} objects.")

    def submit(self, action: Callable[..., T], *args: Any) -> Future[T | None]:
        """Queues an action on the worker thread, as the buttons do; bad input goes to the panel."""
        return self._worker.submit(self._guarded, action, *args)

    def wait_idle(self, timeout: float | None = None) -> None:
        """Blocks until every queued action has finished (TimeoutError after timeout seconds)."""
        self._worker.submit(lambda: None).result(timeout)

    def close(self) -> None:
        """Stops the worker, the server and the simulation."""
        self._worker.shutdown(wait=True, cancel_futures=True)
        self.server.stop()
        self._robot.close()
        self._world.close()

    def __enter__(self) -> SceneView:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # ---- panel ----------------------------------------------------------------------------

    def _build_panel(self) -> None:
        gui = self.server.gui
        gui.configure_theme(control_width="medium", show_share_button=False)
        gui.add_markdown("**refground**: pick and place objects by id")
        options = [object_label(s) for s in self._world.specs]
        self._object = gui.add_dropdown("Object", options=options, initial_value=options[0])
        self._pick = gui.add_button("Pick", icon=viser.Icon.HAND_GRAB)
        self._place = gui.add_button("Place", icon=viser.Icon.HAND_STOP)
        self._home = gui.add_button("Home", icon=viser.Icon.HOME)
        self._seed = gui.add_number("Next seed", initial_value=self.cfg.seed + 1, min=0, step=1)
        self._new = gui.add_button("New scene", icon=viser.Icon.REFRESH)
        self._status = gui.add_markdown("")
        self._say(f"Scene {self.cfg.seed}, {len(self._world.specs)} objects.")

        @self._pick.on_click
        def _(_: viser.GuiEvent) -> None:
            self.submit(self.pick, self._selected_id())

        @self._place.on_click
        def _(_: viser.GuiEvent) -> None:
            self.submit(self.place, self._selected_id())

        @self._home.on_click
        def _(_: viser.GuiEvent) -> None:
            self.submit(self.home)

        @self._new.on_click
        def _(_: viser.GuiEvent) -> None:
            self.submit(self.new_scene, int(self._seed.value))

    def _selected_id(self) -> int:
        return int(str(self._object.value).split(":", 1)[0])

    def _say(self, message: str) -> None:
        held = self._robot.holding
        names = {s.id: object_label(s) for s in self._world.specs}
        holding = "nothing" if held is None else names.get(held, str(held))
        self._status.content = f"{message}  \nHolding: {holding}."

    def _set_busy(self, busy: bool) -> None:
        for button in (self._pick, self._place, self._home, self._new):
            button.disabled = busy

    def _guarded(self, action: Callable[..., T], *args: Any) -> T | None:
        self._set_busy(True)
        try:
            return action(*args)
        except ValueError as exc:
            self._say(f"**Error:** {exc}")
            return None
        except Exception as exc:
            # Not the user's fault: say so on the panel, keep the traceback for the terminal.
            traceback.print_exc()
            self._say(f"**Internal error:** {exc!r}")
            raise
        finally:
            self._set_busy(False)

    # ---- simulation to screen -------------------------------------------------------------

    def _paced(self, robot: Robot) -> Robot:
        pace(robot, lambda _: self._nodes.show_arm(robot.world), self.cfg.stream_hz)
        return robot

    def _act(self, skill: Callable[[], T]) -> T:
        """Runs a skill (its motion streamed at the simulation's pace), then re-renders."""
        with self._lock:
            try:
                return skill()
            finally:
                self._refresh()

    def _refresh(self) -> None:
        """Renders the camera and shows its cloud, the arm and the frustum's pose and image."""
        frame = self._frame = render(self._world, self._camera)
        with self.server.atomic():
            self._nodes.show_frame(frame)
            self._nodes.show_arm(self._world)


def serve(cfg: ViewConfig) -> None:
    """Serves the view until Ctrl+C; prints where to open it."""
    with SceneView(cfg) as view:
        wait_for_interrupt("view", view.url)
