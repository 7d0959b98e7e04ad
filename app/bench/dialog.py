"""The dialogue's floors: pick-and-place dialogues with a scripted user who knows the truth, the
generated questions grounded again, and a long scripted soak.

    python -m app.bench.dialog            # the same as `refground bench --suite dialog`

- Dialogues: per scene (seeded, 8 objects), an object to pick (graspable, more than 80 %
  visible) and the widest other one that can hold it (`sim.refusal`, as app/bench/robot.py
  chooses), each said by the held-out phrasing
  generator (sim/dataset/heldout.py) from a meaning that singles it out (the data set's own,
  sim.dataset.describe), inside a command form ("grab ...", "put it in ..."). The user answers
  "yes" when the highlight is the object meant (box IoU above 0.5 with its scene.json box),
  else "no". Success: the place is ok (sim.support's honest verdict) with the right object on
  or in the right target. Floors: >= 90 % of dialogues, <= 1.5 questions per command.
- Questions: every proposal of every scene described by grounding.questions; the description,
  grounded again, must pick that proposal (INGRESS's check). Floor 90 %.
- Soak: 1,000 scripted turns of random commands, answers, corrections, nonsense, empty lines
  and issue 31's kinds (sets, names, "put it back", questions about the table) on one world:
  no failure caught by the manager, `holding` always the robot's, resident memory growth under
  10 % from turn 100 to turn 1,000.
"""

from __future__ import annotations

import os
import random
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import torch

from app.bridge import TORCH_THREADS
from app.bridge.dialog_session import close_robot, is_object, open_robot, session, truth_objects
from dialog import DialogConfig, DialogManager, Turn
from dialog.forms import plural_of
from grounding import Grounder
from sim import Robot, SceneConfig, World, place_relation, refusal
from sim.dataset.describe import describe_scene
from sim.dataset.geometry import Obj
from sim.dataset.heldout import reword
from sim.dataset.meaning import Meaning

MIN_VISIBLE = 0.8
# Issue 28 raised the dialogues' floor to 95 % on fresh scenes (it was 90 %).
SUCCESS_FLOOR, QUESTIONS_FLOOR, REGROUND_FLOOR, MEMORY_FLOOR = 0.95, 1.5, 0.9, 0.10
MAX_ANSWERS = 8  # questions a scripted user answers per command before giving up
TRIES = 3  # times the user says a step (pick, place) before giving up
PICK_FORMS = (
    "pick up {x}", "grab {x}", "take {x}", "can you pick up {x}", "get me {x}",
    "please hand me {x}", "pick {x} up", "could you grab {x} please",
)  # fmt: skip
PLACE_FORMS = ("put it {r} {y}", "place it {r} {y}", "drop it {r} {y}", "put that {r} {y}")
RELATION_WORDS = {"in": ("in", "into", "inside"), "on": ("on", "onto", "on top of")}
CORRECTIONS = ("no, the one on the left", "the other one", "the bigger one", "no the red one")
NONSENSE = ("asdf qwerty", "the weather is nice", "42", "blah blah blah", "???", "sing a song")
BEYOND = (
    "put all the {xs} in {y}", "pick up both {xs}", "not the small one", "this is my {x}",
    "{x} is mine", "that is not my {x}", "pick up my {x}", "where is my {x}", "put it back",
    "undo that", "what do you see", "how many {xs} are there", "where is {x}",
    "what are you holding", "is there {x}", "are there any {xs}",
)  # fmt: skip


@dataclass
class TruthUser:
    """A scripted user who knows which object each command means and answers yes / no by it."""

    world: World
    meant: dict[str, int] = field(default_factory=dict)  # "pick" / "place" -> scene id

    def answer(self, turn: Turn, holding: int | None) -> str:
        """ "yes" when the highlight is the object meant by the open question, else "no"."""
        role = "pick" if holding is None else "place"
        by_id = {o["id"]: o for o in truth_objects(self.world)}
        obj = by_id.get(self.meant.get(role, -1))
        box = turn.highlight.box if turn.highlight is not None else None
        return "yes" if obj is not None and is_object(box, obj) else "no"


def converse(
    manager: DialogManager, user: TruthUser, command: str, max_answers: int = MAX_ANSWERS
) -> tuple[list[Turn], int]:
    """Says `command`, then answers every question until none is open (or `max_answers`);
    the turns and how many questions were asked."""
    turns = [manager.handle(command)]
    questions = 0
    while turns[-1].state.confirming:
        questions += 1
        if questions > max_answers:
            turns.append(manager.handle("cancel"))
            break
        turns.append(manager.handle(user.answer(turns[-1], manager.holding)))
    return turns, questions


def _phrase(m: Meaning, objects: list[Obj], rng: random.Random) -> str:
    """A held-out wording of `m`, without the polite forms (the command forms add their own)."""
    said = [t for t, family in reword(m, rng, objects) if family != "polite"]
    return rng.choice(said).rstrip(".?!")


@dataclass(frozen=True)
class DialogueTrial:
    """One scene's pick-and-place dialogue: ids meant, the commands said, the outcome, the
    questions asked, how many commands were grounded, and wall seconds."""

    seed: int
    pick_id: int
    target_id: int
    commands: tuple[str, ...]
    ok: bool
    questions: int
    grounded: int
    seconds: float
    last_say: str


def _choose(
    world: World, robot: Robot, rng: random.Random
) -> tuple[Obj, Obj, dict[int, list[Meaning]], list[Obj]] | None:
    """(pick object, target object, meanings by id, the scene's objects), or None when the
    scene has no pair."""
    objects = truth_objects(world)
    meanings = {r.target_id: [s.meaning for s in r.sentences] for r in describe_scene(objects, rng)}
    visible = [o for o in objects if o["visible_fraction"] > MIN_VISIBLE and o["id"] in meanings]
    specs = {s.id: s for s in world.specs}
    picks = [o for o in visible if robot.graspable(o["id"])]
    rng.shuffle(picks)
    for pick in picks:
        targets = [
            o for o in visible
            if o["id"] != pick["id"] and refusal(specs[pick["id"]], specs[o["id"]]) is None
        ]  # fmt: skip
        if targets:
            # As app/bench/robot.py chooses: the widest object that can hold it.
            target = max(targets, key=lambda o: (max(o["dims"][:2]), -o["id"]))
            return pick, target, meanings, objects
    return None


def run_dialogue(
    seed: int, grounder: Grounder, objects: int = 8, cfg: DialogConfig | None = None
) -> DialogueTrial | None:
    """One pick-and-place dialogue on scene `seed` (see the module docstring); None when the
    scene has no object to pick with a target for it. When the robot sees nothing that fits or
    runs out of candidates, the user says it another way (another meaning, another wording),
    up to TRIES times per step, as the paper's users took 2-3 tries."""
    rng = random.Random(seed)
    with session(seed, objects, grounder, cfg) as s:
        world, adapter, manager = s.world, s.robot, s.manager
        chosen = _choose(world, adapter.robot, rng)
        if chosen is None:
            return None
        pick, target, meanings, scene_objects = chosen
        relation = place_relation(target["category"])
        assert relation is not None

        def say_pick() -> str:
            x = _phrase(rng.choice(meanings[pick["id"]]), scene_objects, rng)
            return rng.choice(PICK_FORMS).format(x=x)

        def say_place() -> str:
            y = _phrase(rng.choice(meanings[target["id"]]), scene_objects, rng)
            r = rng.choice(RELATION_WORDS[str(relation)])
            return rng.choice(PLACE_FORMS).format(r=r, y=y)

        user = TruthUser(world, {"pick": pick["id"], "place": target["id"]})
        start = time.perf_counter()
        manager.start()
        commands: list[str] = []
        turns: list[Turn] = []
        questions = grounded = 0

        def placed() -> bool:
            return any(t.action is not None and t.action.type == "place" for t in turns)

        first = f"{say_pick()} and {say_place()}" if rng.random() < 0.5 else say_pick()
        for attempt in range(TRIES):
            command = first if attempt == 0 else say_pick()
            said, asked = converse(manager, user, command)
            commands.append(command)
            turns += said
            questions += asked
            grounded += 1 + (" and " in command and (manager.holding is not None or placed()))
            if manager.holding is not None or placed():
                break
        for _ in range(TRIES if manager.holding == pick["id"] else 0):
            if placed() or manager.holding is None:
                break
            command = say_place()
            said, asked = converse(manager, user, command)
            commands.append(command)
            turns += said
            questions += asked
            grounded += 1
        seconds = time.perf_counter() - start
    places = [t.action for t in turns if t.action is not None and t.action.type == "place"]
    ok = bool(
        places
        and places[-1].ok
        and places[-1].object_id == pick["id"]
        and adapter.last_target == target["id"]
    )
    return DialogueTrial(
        seed, pick["id"], target["id"], tuple(commands), ok, questions, grounded, seconds,
        turns[-1].say if turns else "",
    )  # fmt: skip


def question_rate(seeds: range, grounder: Grounder, objects: int = 8) -> tuple[int, int]:
    """(descriptions that ground back, proposals described) over the scenes `seeds`."""
    back = total = 0
    for seed in seeds:
        adapter = open_robot(SceneConfig(seed=seed, objects=objects))
        try:
            grounder.load(adapter.capture())
        finally:
            close_robot(adapter)
        for i in range(len(grounder.scene.boxes)):
            back += grounder.ask(i).grounds_back
            total += 1
    return back, total


def _rss_bytes() -> int:
    """Resident memory of this process (Linux /proc), bytes."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE")


@dataclass(frozen=True)
class SoakReport:
    """turns run, failures the manager caught, turns where `holding` differed from the robot's,
    actions taken, resident memory at turn 100 and at the end (bytes), wall seconds."""

    turns: int
    failures: int
    lost_state: int
    actions: int
    rss_100: int
    rss_end: int
    seconds: float

    @property
    def growth(self) -> float:
        return (self.rss_end - self.rss_100) / max(self.rss_100, 1)


def _soak_line(rng: random.Random, objects: list[Obj], pending: bool) -> str:
    """One random user turn: mostly answers while a question is open, commands otherwise."""

    def name(o: Obj) -> str:
        words = [o["color"], o["category"]] if rng.random() < 0.7 else [o["category"]]
        return "the " + " ".join(words)

    roll = rng.random()
    if pending and roll < 0.75:
        return rng.choice(["yes", "yes", "yeah", "no", "nope", *CORRECTIONS, "cancel"])
    if roll < 0.08:
        return ""
    if roll < 0.18:
        return rng.choice(NONSENSE)
    if roll < 0.22:
        return rng.choice(["yes", "no", "stop", "start over", "put it", "pick up"])
    a, b = rng.choice(objects), rng.choice(objects)
    if roll < 0.34:  # issue 31's kinds: sets, names, put it back, questions
        return rng.choice(BEYOND).format(x=name(a), xs=plural_of(a["category"]), y=name(b))
    if roll < 0.55:
        return rng.choice(PICK_FORMS).format(x=name(a))
    if roll < 0.85:
        return rng.choice(PLACE_FORMS).format(r=rng.choice(("in", "on")), y=name(b))
    return f"{rng.choice(PICK_FORMS).format(x=name(a))} and put it in {name(b)}"


def soak(
    grounder: Grounder, turns: int = 1000, seed: int = 7, objects: int = 6,
    progress: Callable[[int], None] | None = None,
) -> SoakReport:  # fmt: skip
    """Runs `turns` random turns on one scene (see the module docstring)."""
    rng = random.Random(seed)
    failures = lost = actions = 0
    rss_100 = 0
    start = time.perf_counter()
    with session(seed, objects, grounder) as s:
        adapter, manager = s.robot, s.manager
        manager.start()
        names = truth_objects(s.world)
        for n in range(1, turns + 1):
            turn = manager.handle(_soak_line(rng, names, manager.pending))
            actions += turn.action is not None
            lost += turn.holding != adapter.robot.holding or manager.holding != turn.holding
            if n == 100:
                rss_100 = _rss_bytes()
            if progress is not None and n % 100 == 0:
                progress(n)
        failures = manager.failures
    return SoakReport(
        turns, failures, lost, actions, rss_100, _rss_bytes(), time.perf_counter() - start
    )


def bench_dialog(scenes: int = 20, soak_turns: int = 1000, first_seed: int = 0) -> dict:
    """Runs the three parts and prints each floor; returns the numbers. The dialogues are drawn
    from seed first_seed on (the questions' and the soak's scenes stay the first ones)."""
    torch.set_num_threads(TORCH_THREADS)
    grounder = Grounder()
    trials: list[DialogueTrial] = []
    seed = first_seed
    while len(trials) < scenes:
        trial = run_dialogue(seed, grounder)
        seed += 1
        if trial is None:
            continue
        trials.append(trial)
        mark = "ok" if trial.ok else "FAILED"
        print(
            f"seed {trial.seed:3d} pick {trial.pick_id} -> {trial.target_id}: {mark:6s} "
            f"{trial.questions} questions, {trial.seconds:5.1f} s | {' / '.join(trial.commands)}"
            + ("" if trial.ok else f" | last: {trial.last_say}"),
            flush=True,
        )
    success = sum(t.ok for t in trials) / len(trials)
    per_command = sum(t.questions for t in trials) / max(sum(t.grounded for t in trials), 1)
    back, total = question_rate(range(scenes), grounder)
    print(f"dialogues ending with the right object on/in the right target: {success:.1%} "
          f"(floor {SUCCESS_FLOOR:.0%}) over {len(trials)} scenes")  # fmt: skip
    print(f"questions per command: {per_command:.2f} (floor <= {QUESTIONS_FLOOR})")
    print(f"generated questions that ground back to their object: {back / total:.1%} "
          f"({back}/{total}, floor {REGROUND_FLOOR:.0%})", flush=True)  # fmt: skip
    report = soak(grounder, soak_turns, progress=lambda n: print(f"  soak turn {n}", flush=True))
    print(
        f"soak: {report.turns} turns, {report.actions} actions, {report.failures} failures, "
        f"{report.lost_state} turns with lost state, memory {report.rss_100 / 2**20:.0f} -> "
        f"{report.rss_end / 2**20:.0f} MiB ({report.growth:+.1%}, floor < {MEMORY_FLOOR:.0%}), "
        f"{report.seconds:.0f} s"
    )
    return {
        "success": success,
        "questions_per_command": per_command,
        "reground_rate": back / total,
        "soak": report,
        "trials": trials,
    }


if __name__ == "__main__":
    bench_dialog()
