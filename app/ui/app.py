"""`refground app`: speak or type, see the robot's guess in the point cloud, confirm, watch it act.

    refground app --seed 3 --objects 10 --log dialog.jsonl   # then open http://127.0.0.1:8080

`RobotApp` owns the `ViserServer` and everything on it: the scene (`app.web.scene`), the
highlight and the taught names' labels (`app.ui.highlight`) and the panel (`app.ui.panel`).
Everything typed, said or clicked goes to the dialogue manager of `dialog/` (the same one
`refground dialog` drives), one input at a time on one worker thread; an input that arrives
while the robot is busy gets a polite "one moment" instead of interleaving. The arm moves at the
simulation's pace (`app.web.pace`); the highlight appears as soon as the robot starts pointing,
the question's words on its label once the manager has worded it; a set ("Do you mean these
three red blocks?") is highlighted all at once, and each name a person taught ("this is my
mug") labels its object after every turn.
"""

from __future__ import annotations

import json
import signal
import tempfile
import threading
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import ExitStack, contextmanager
from dataclasses import replace
from pathlib import Path
from types import FrameType, TracebackType
from typing import IO, Any

import numpy as np

from app.bridge import TORCH_THREADS
from app.bridge.dialog_session import open_robot
from app.errors import AppError
from app.ui.adapters import ObservedRobot, RecordingGrounder
from app.ui.config import AppConfig
from app.ui.highlight import Box3D, Highlighter, NameLabels, candidate_box, draw_boxes
from app.ui.panel import Line, Panel, reading_line
from app.ui.speech import SpeechInput
from app.web.config import check_port_free
from app.web.pace import Pacer, pace
from app.web.scene import SceneNodes
from app.web.server import start_server, wait_for_interrupt
from dialog.errors import DialogError
from dialog.manager import DialogManager, Highlight, State, Turn
from grounding import Frame, GroundingResult, clean_text
from sim import CameraConfig, RenderedFrame, SceneConfig, World, render
from sim.errors import SimError

# Problems with what the person gave (a bad WAV, a bad seed): said as they are, with a sorry.
USER_ERRORS = (AppError, DialogError, SimError)


class DialogLog:
    """Appends the dialogue to a JSON-lines file: robot turns as `refground dialog --jsonl`
    writes them, user inputs as {"user": text, "via": "text" | "speech" | "button"}, and, as
    `refground dialog` ends its output, {"final": [{"id", "position"}]} when a scene ends (New
    scene, or the app stops)."""

    def __init__(self, path: Path | None) -> None:
        self._lock = threading.Lock()
        self._file: IO[str] | None = None
        if path is not None:
            try:
                self._file = open(path, "a", encoding="utf-8")  # noqa: SIM115 (closed in close)
            except OSError as exc:
                raise AppError(f"cannot write the log {path}: {exc.strerror}.") from exc

    def write(self, record: dict[str, Any]) -> None:
        with self._lock:
            if self._file is not None:
                self._file.write(json.dumps(record) + "\n")
                self._file.flush()

    def user(self, text: str, via: str) -> None:
        self.write({"user": text, "via": via})

    def turn(self, turn: Turn) -> None:
        self.write(turn.to_json())

    def close(self) -> None:
        with self._lock:
            if self._file is not None:
                self._file.close()
                self._file = None


class RobotApp:
    """The browser app of one simulated scene. `send`, `answer`, `new_scene` do what the
    panel's controls do (tests and the benchmark call them too); each returns the queued job's
    Future, or None when the robot was busy and said so."""

    def __init__(self, cfg: AppConfig | None = None) -> None:
        self.cfg = cfg or AppConfig()
        if self.cfg.port != 0:
            check_port_free(self.cfg.host, self.cfg.port)
        self.ready = threading.Event()
        self._lock = threading.Lock()
        self._busy: str | None = "loading"
        self._camera = CameraConfig()
        # While the arm carries something: a quarter of the pixels, a quarter of the points.
        self._moving_camera = replace(
            self._camera, width=self._camera.width // 2, height=self._camera.height // 2
        )
        self._log = DialogLog(self.cfg.log)
        self._world: World | None = None
        self._robot: ObservedRobot | None = None
        self._grounder: RecordingGrounder | None = None
        self._manager: DialogManager | None = None
        self._plotted: GroundingResult | None = None
        self._carrying = False  # the arm is moving objects: re-render the cloud as it goes
        self._next_cloud = 0.0
        self._pending = False
        self._pacer: Pacer | None = None
        self._doing = ""  # what the status line says the robot is doing, while it is busy
        self._last_grounding: GroundingResult | None = None
        self._stale_names: dict[str, int] = {}  # taught before New scene: name -> its old id
        with ExitStack() as undo:
            undo.callback(self._log.close)
            self.server = start_server(self.cfg.host, self.cfg.port, undo)
            self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="refground-app")
            undo.callback(self._worker.shutdown)
            self.nodes = SceneNodes(
                self.server, self._camera, self.cfg.max_points, self.cfg.point_size
            )
            self.highlighter = Highlighter(self.server)
            self.names = NameLabels(self.server)
            self.panel = Panel(self.server, self.cfg.seed)
            self.speech = SpeechInput(self.cfg.asr, self.cfg.speak, self.cfg.mic)
            self._wire()
            undo.pop_all()
        self._worker.submit(self._guard, self._load)

    # ---- public surface -------------------------------------------------------------------

    @property
    def url(self) -> str:
        """Where the browser finds the app, e.g. http://127.0.0.1:8080."""
        return f"http://{self.cfg.host}:{self.server.get_port()}"

    @property
    def world(self) -> World:
        """The simulated world now shown (replaced by New scene)."""
        if self._world is None:
            raise AppError("the scene is still loading.")
        return self._world

    @property
    def _frame(self) -> Frame | None:
        """The frame the grounder has loaded (the candidates' boxes are in it)."""
        return None if self._robot is None else self._robot.last_frame

    @property
    def sim_seconds(self) -> float:
        """Simulated seconds the arm has moved in this scene (it moves at wall-clock pace)."""
        return 0.0 if self._pacer is None else self._pacer.sim_s

    @property
    def holding(self) -> int | None:
        """The simulator id of the object in the gripper, None when empty or still loading."""
        return None if self._robot is None else self._robot.holding

    @property
    def pending(self) -> bool:
        """Whether a yes/no question is open."""
        return self._pending

    def wait_ready(self, timeout: float | None = None) -> None:
        """Blocks until the scene and models are loaded (TimeoutError after timeout seconds)."""
        if not self.ready.wait(timeout):
            raise TimeoutError(f"the app did not finish loading within {timeout} s.")

    def wait_idle(self, timeout: float | None = None) -> None:
        """Blocks until every queued job has finished (TimeoutError after timeout seconds)."""
        self._worker.submit(lambda: None).result(timeout)

    def send(self, text: str, via: str = "text") -> Future[None] | None:
        """Hands an input to the dialogue manager, as "Send" does (via: text, speech, button),
        read as every text input is (`clean_text`: no control characters or escapes)."""
        text = clean_text(text)
        return self._request(f"working on “{text.strip()}”", self._turn, text, via, user=via)

    def answer(self, yes: bool) -> Future[None] | None:
        """Answers the pending question, as the "Yes" and "No" buttons do."""
        word = "yes" if yes else "no"
        return self._request(f"acting on your {word}", self._turn, word, "button", user="button")

    def new_scene(self, seed: int) -> Future[None] | None:
        """Replaces the world by scene `seed` (same object count), as "New scene" does (a user
        input: logged, also when it has to wait)."""
        self._log.user(f"new scene {seed}", "button")
        return self._request(f"building scene {seed}", self._new_scene, seed)

    def hear(self, wav: bytes, name: str = "audio.wav") -> Future[None] | None:
        """Recognises a WAV file's speech and hands the words on, as "Upload audio" does."""
        return self._request(f"listening to {name}", self._hear_wav, wav, name)

    def final(self) -> list[dict[str, Any]]:
        """[{"id", "position"}] of every object now, as `refground dialog` ends its output."""
        if self._robot is None:
            raise AppError("the scene is still loading.")
        return self._robot.inner.final()

    def close(self) -> None:
        """Stops the worker and the server, ends the log with the final positions."""
        self._worker.shutdown(wait=True, cancel_futures=True)
        self.speech.close()
        if self._robot is not None:
            self._log.write({"final": self.final()})
        self._log.close()
        self.server.stop()
        if self._robot is not None:
            self._robot.inner.close()
        if self._world is not None:
            self._world.close()

    def __enter__(self) -> RobotApp:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # ---- controls -------------------------------------------------------------------------

    def _wire(self) -> None:
        panel = self.panel

        def send_field(_: Any) -> None:
            text = str(panel.command.value)
            if not text.strip():
                return
            panel.command.value = ""  # type: ignore[misc]  # viser's setter, read-only to mypy
            self.send(text, "text")

        panel.send.on_click(send_field)
        panel.form.on_submit(send_field)

        @panel.yes.on_click
        def _(_: Any) -> None:
            self.answer(True)

        @panel.no.on_click
        def _(_: Any) -> None:
            self.answer(False)

        @panel.new_scene.on_click
        def _(_: Any) -> None:
            value = panel.seed.value
            if isinstance(value, int | float) and float(value).is_integer() and value >= 0:
                self.new_scene(int(value))
            else:
                self._say_now(f"Sorry: the seed must be a whole number from 0, not {value!r}.")

        @panel.upload.on_upload
        def _(_: Any) -> None:
            uploaded = panel.upload.value
            self.hear(uploaded.content, uploaded.name or "audio.wav")

        self.speech.wire(panel.speak, self._heard_speech, self._say_now, panel.set_listening)

    # ---- jobs -----------------------------------------------------------------------------

    def _request(
        self, doing: str, job: Callable[..., None], *args: Any, user: str | None = None
    ) -> Future[None] | None:
        """Queues a job on the worker, or, while another runs, says so and drops it (an input
        job names how it came in `user`: it is logged either way)."""
        with self._lock:
            busy = self._busy
            if busy is None:
                self._busy = doing
        if busy is not None:
            if user is not None:
                self._log.user(str(args[0]), user)
            now = self._doing or busy
            self._say_now(f"One moment: I am still {now}. Please try again when I am done.")
            return None
        self._set_doing(doing, busy=True)
        return self._worker.submit(self._guard, job, *args)

    def _guard(self, job: Callable[..., None], *args: Any) -> None:
        """Runs a job; anything unexpected is apologised for on the page, never a dead page."""
        try:
            job(*args)
        except USER_ERRORS as exc:
            self._say_now(f"Sorry: {exc}")
        except Exception as exc:
            traceback.print_exc()
            self._say_now(f"Sorry, something went wrong on my side ({exc}). Please try again.")
        finally:
            with self._lock:
                self._busy = None
            with self.server.atomic():  # Yes / No only now: an answer would find the robot busy
                self.panel.set_ready(self._manager is not None, self._pending)
                self._set_doing(self._idle_doing(), busy=False)
            self.ready.set()
            self._worker.submit(self._after_turn)

    def _after_turn(self) -> None:
        """What can wait until the page shows the turn: the plot, the speech grammar."""
        grounding = self._last_grounding
        if grounding is not None and grounding is not self._plotted:
            self._plot(grounding)
        if self._grounder is not None and self._manager is not None:
            try:
                self.speech.set_scene(self._grounder.scene.captions)
            except USER_ERRORS as exc:
                print(f"refground app: the speech grammar was not updated: {exc}", flush=True)

    def _load(self) -> None:
        self._set_doing(f"building scene {self.cfg.seed}", busy=True)
        self._build_world(self.cfg.seed)
        self._set_doing("loading the grounding models", busy=True)
        import torch

        from grounding import build_models

        torch.set_num_threads(TORCH_THREADS)
        self._grounder = RecordingGrounder(build_models(self.cfg.weights))
        assert self._robot is not None
        self._manager = DialogManager(self._grounder, self._robot)
        self._set_doing("looking at the table", busy=True)
        self._show_turn(self._manager.start())
        self.speech.start()
        self.panel.set_speech(self.speech.available, self.speech.reason, self.speech.can_transcribe)

    def _turn(self, text: str, via: str) -> None:
        manager = self._manager
        assert manager is not None
        self._log.user(text, via)
        with self.server.atomic():
            self.panel.add_line(Line("You", text, via))
            self.panel.set_ready(True, pending=False)
            if not self._pending:  # a new command: the old guess goes
                self.highlighter.clear()
                self.panel.set_candidate(None)
        turn = manager.handle(text)
        self._show_turn(turn)

    def _new_scene(self, seed: int) -> None:
        manager = self._manager
        assert manager is not None
        scene = SceneConfig(seed=seed, objects=self.cfg.objects)  # a bad seed fails here
        self._log.write({"final": self.final()})  # where the old scene's objects ended
        self.highlighter.clear()
        self.names.clear()
        self._stale_names = {n: i for n, (i, _) in manager.named().items()}
        self._build_world(scene.seed)
        self._show_turn(manager.reset_scene())
        self.panel.seed.value = seed + 1  # type: ignore[misc]  # viser's setter, read-only to mypy

    def _hear_wav(self, wav: bytes, name: str) -> None:
        self._turn(self.speech.transcribe_wav(wav, name, self._expects_reply()), "speech")

    def _heard_speech(self, audio: np.ndarray) -> None:
        """From push-to-talk: recognise the samples and hand the words on (or say why not)."""
        self._request("listening", self._hear_samples, audio)

    def _hear_samples(self, audio: np.ndarray) -> None:
        self._turn(self.speech.transcribe(audio, self._expects_reply()), "speech")

    def _expects_reply(self) -> bool:
        """Whether the robot's last turn asked a question (speech then listens for an answer)."""
        return self._manager is not None and self._manager.pending

    def _plot(self, result: GroundingResult) -> None:
        """The relevancy-clustering scatter of the last query (the paper's Fig. 3)."""
        from PIL import Image

        from grounding import plot_clustering

        self._plotted = result
        grounder = self._grounder
        if grounder is None:
            return
        try:
            analysis = grounder.analyse(result.query)
            title = f'"{result.query}"' + ("" if result.target else " (nothing fits)")
            with tempfile.TemporaryDirectory(prefix="refground-plot-") as tmp:
                path = Path(tmp) / "clustering.png"
                plot_clustering(analysis, grounder.scene.captions, path, title)
                image = np.asarray(Image.open(path).convert("RGB"))
        except Exception:
            traceback.print_exc()
            self.panel.show_plot(None, f'No plot for "{result.query}".')
            return
        self.panel.show_plot(image, "Red: the kept (relevant) cluster; blue: the rest.")

    # ---- the world and the screen ---------------------------------------------------------

    def _build_world(self, seed: int) -> None:
        inner = open_robot(SceneConfig(seed=seed, objects=self.cfg.objects), self._camera)
        world = inner.world
        self._pacer = pace(inner.robot, self._on_tick, self.cfg.stream_hz)
        old_world, old = self._world, self._robot
        if old is None:
            self._robot = ObservedRobot(inner, self._on_action)
        else:
            old.inner.close()
            old.inner = inner
        self._world = world
        if old_world is not None:
            old_world.close()
        self._show_world(render(world, self._camera))

    def _show_world(self, frame: RenderedFrame) -> None:
        with self.server.atomic():
            self.nodes.show_frame(frame)
            self.nodes.show_arm(self.world)

    def _on_tick(self, sim_s: float) -> None:
        """Every 1 / stream_hz simulated seconds of a skill (on the worker thread)."""
        world = self.world
        if self._carrying and sim_s >= self._next_cloud:
            self._next_cloud = sim_s + 1.0 / self.cfg.cloud_hz
            frame = render(world, self._moving_camera)
            self.nodes.show_frame(frame, self.cfg.max_points // 4)
        self.nodes.show_arm(world)

    def _on_action(self, kind: str, position: tuple[float, ...] | None, extent: float) -> None:
        """The manager is about to move the arm (on the worker thread)."""
        self._carrying = kind in ("pick", "place", "put_down")
        self._next_cloud = 0.0
        doing = {
            "point": "pointing at my guess",
            "pick": "picking it up",
            "place": "putting it down",
            "put_down": "putting it back",
            "home": "going back home",
        }[kind]
        self._set_doing(doing, busy=True)
        if kind == "point":
            self._show_guess()

    def _show_guess(self) -> None:
        """Highlights the candidate being pointed at (`DialogManager.asking`), before the
        question is worded."""
        grounder, frame = self._grounder, self._frame
        last = grounder.last if grounder is not None else None
        guess = self._manager.asking if self._manager is not None else None
        if grounder is None or last is None or frame is None or guess is None:
            return
        others = [c for c in last.candidates if c.relevant and c.index != guess.index]
        proposals = grounder.scene.proposals
        box = candidate_box(frame, proposals, guess.box, guess.centroid)
        boxes = [candidate_box(frame, proposals, c.box, c.centroid) for c in others]
        with self.server.atomic():
            self.highlighter.show(box, f"the {guess.caption}?", [b for b in boxes if b])
            self.panel.show_camera(draw_boxes(frame.rgb, guess.box, [c.box for c in others]))
            self.panel.set_candidate(guess.caption, 1 + len(others))

    def _show_turn(self, turn: Turn) -> None:
        """Puts a robot turn on the page (one update) and says it; the job's end enables the
        controls that fit its state."""
        self._log.turn(turn)
        self._carrying = False
        self._pending = turn.state.confirming
        fresh = turn.grounding is not None and turn.grounding is not self._last_grounding
        read_as = turn.grounding.read_as if fresh and turn.grounding is not None else {}
        if turn.grounding is not None:
            self._last_grounding = turn.grounding
        acted = turn.action is not None or bool(turn.actions)
        if acted and self._robot is not None:  # objects moved: show the frame
            captured = self._robot.last_rendered  # the manager captured after acting
            self._show_world(captured or render(self.world, self._camera))
        with self.server.atomic():
            if read_as:  # how a typo was read ("I read "cpu" as "cup".")
                self.panel.add_line(reading_line(read_as))
            self.panel.add_line(Line("Robot", turn.say))
            self._show_highlight(turn)
            self._show_names()
        self.speech.say(turn.say)

    def _show_names(self) -> None:
        """Labels each taught name beside its object, where the dialogue believes it is (where
        the simulator has it when the dialogue does not know: held); a name taken back loses
        its label, and so does one taught in a scene that New scene replaced (its id was of
        an object of the old world) until it is taught again."""
        manager, world = self._manager, self._world
        if manager is None or world is None:
            return
        named = {
            n: (i, p) for n, (i, p) in manager.named().items() if self._stale_names.get(n) != i
        }
        where: dict[str, tuple[float, ...]] = {}
        for name, (object_id, position) in named.items():
            try:
                at = position or world.object_position(object_id)
            except SimError:
                continue  # no such object in this world: nothing to label
            where[name] = tuple(float(v) for v in at)
        self.names.show(where)
        self.panel.set_names({n: self._name(i) for n, (i, _) in named.items()})

    def _show_highlight(self, turn: Turn) -> None:
        grounder, frame = self._grounder, self._frame
        target = turn.highlight
        moved = turn.action is not None and turn.action.ok  # its old place shows nothing now
        if grounder is not None and frame is not None and turn.highlights and not moved:
            self._show_set(turn, frame)
            return
        if grounder is None or frame is None or target is None or moved:
            self.highlighter.clear()
            self.panel.set_candidate(None)
            if frame is not None:
                self.panel.show_camera(frame.rgb)
            return
        proposals = grounder.scene.proposals
        box = candidate_box(frame, proposals, target.box, target.centroid)
        others: list[Box3D] = []
        for other in turn.others:
            found = candidate_box(frame, proposals, other.box, other.centroid)
            if found is not None:
                others.append(found)
        label = turn.say if self._pending else target.caption
        self.highlighter.show(box, label, others)
        self.panel.show_camera(draw_boxes(frame.rgb, target.box, [o.box for o in turn.others]))
        self.panel.set_candidate(target.caption, 1 + len(turn.others))

    def _show_set(self, turn: Turn, frame: Frame) -> None:
        """A set on screen: every member's box at once, the turn's words above them (a
        question or an answer, "I see three cups.")."""
        grounder = self._grounder
        assert grounder is not None
        members: list[Highlight] = list(turn.highlights)
        if turn.highlight is not None and turn.highlight not in members:
            members.insert(0, turn.highlight)
        proposals = grounder.scene.proposals
        boxes = [candidate_box(frame, proposals, m.box, m.centroid) for m in members]
        self.highlighter.show_set([b for b in boxes if b is not None], turn.say)
        self.panel.show_camera(draw_boxes(frame.rgb, None, more=[m.box for m in members]))
        captions = sorted({m.caption for m in members})
        self.panel.set_candidate(", ".join(captions), len(members), members=True)

    def _idle_doing(self) -> str:
        if self._manager is None:
            return "loading"
        if self._pending:
            return "waiting for your yes or no"
        return "waiting for your command"

    def _set_doing(self, doing: str, busy: bool) -> None:
        self._doing = doing if busy else ""
        held = self._robot.holding if self._robot is not None else None
        with self.server.atomic():
            self.panel.set_status(self._name(held), doing)
            self.panel.set_busy(busy)

    def _name(self, object_id: int | None) -> str:
        if object_id is None or self._world is None:
            return "nothing"
        spec = next((s for s in self._world.specs if s.id == object_id), None)
        return f"object {object_id}" if spec is None else f"the {spec.color} {spec.category}"

    def _say_now(self, text: str) -> None:
        """A line from the app itself, not the manager ("one moment", a file it cannot read):
        written, spoken and logged as a turn that changes nothing."""
        manager = self._manager
        state = manager.state if manager is not None else State.AWAIT_COMMAND
        self._log.turn(Turn(text, state, None, None, self.holding))
        self.panel.add_line(Line("Robot", text))
        self.speech.say(text)


@contextmanager
def _terminate_as_exit() -> Iterator[None]:
    """SIGTERM ends the app as Ctrl+C does (the log gets its final line)."""

    def stop(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def serve(cfg: AppConfig) -> None:
    """Serves the app until Ctrl+C or SIGTERM; prints where to open it."""
    with _terminate_as_exit(), RobotApp(cfg) as app:
        wait_for_interrupt("app", app.url)
