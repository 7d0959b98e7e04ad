"""Issue 31's floors: sets, taught names, "put it back" and questions about the table, each said
to `DialogManager` in text by a scripted person who knows the truth.

    python -m app.bench.beyond [--scenes N] [--first-seed N]
    refground bench --suite dialog --beyond [--scenes N] [--first-seed N]

Per scene (seeded, 8 objects; seeds first_seed .. first_seed + scenes - 1), each kind in a
dialogue of its own on the scene as generated (`app.bridge.dialog_session.session`). The person
answers as `app.bench.dialog.TruthUser` does: a highlight is an object when its box has IoU
above 0.5 with the object's scene.json box (`is_object`); "yes" to the object meant, else "no".

- Sets: a colour and category ("red block") or a category with at least two members, every one
  graspable and more than 80 % visible, and a target of another category, more than 80 %
  visible, that can take all of them one after another (`sim.set_refusal`: the one-object rule
  of app/bench/robot.py with what is already there counted in; the widest) and whose top (a
  container's opening) has at least twice the members' footprint; each set of other members
  the scene offers (at most SETS_PER_SCENE, one drawn first) in a dialogue of its own. Said as
  "put all the red blocks in the bowl", "put both ...", "move every ... into ...", "put the ...
  on ... one by one", or "pick up all the ..." and the place when asked. Shown a set, the
  person says "yes" when the highlights are exactly the members, "not the <colour> one" (or
  "not the <category>") for an extra one, else "no". Success: every member on / in the target
  by `sim.check_support` (the target not pushed since the start either) and no other object
  moved more than 2 cm.
- Names: an object with a unique colour and category is named ("where is the green ball?" then
  "this is my ball"; "the green ball is mine"; "show me the green ball" then "call this one
  Anna's ball"; "the green ball is Anna's"), then three actions on other objects (a pick and a
  place, a pick; a place too when the last line is a pick), then "where is my ball?" or "pick up
  my ball": resolved when that turn highlights the named object and its `names` maps the name
  to its id.
- Put back: pick X and place it on / in Y (as the dialogue bench chooses them), then "put it
  back", "undo that", "no, put it back where it was" or "put the X back": X within 2 cm (x, y)
  of where it was picked from, and not held. Counted over the dialogues whose pick succeeded
  (the others are listed as not reached).
- Questions (before anything moves): "how many cups are there?" for a category every object of
  which is at least half visible, and for another (absent, or a colour and category): the
  number word said must be the count; "where is the <colour> <category>?" must highlight that
  object; "what do you see?" must name the category of every object at least half visible (the
  plain names, singular or plural). None of them may act.
- Not understood: a wording of each kind the robot cannot take ("sort all the blocks by colour")
  must be answered with what it can do ("I can pick ...") and no action.

Floors (issue 31): sets 90 %, names, put back and each question 95 %, not understood 100 %.
Exit status 1 when one is missed. The default 20 scenes (up to three sets each) took 6.6-6.7 min
on one of two cores, another bench on the other (seeds 2760-2799).
"""

from __future__ import annotations

import argparse
import random
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import replace

import torch

from app.bench.beyond.acts import run_names, run_put_back, run_set
from app.bench.beyond.common import Task
from app.bench.beyond.questions import QUESTION_KINDS, run_questions
from app.bridge import TORCH_THREADS
from app.bridge.dialog_session import DialogSession, session
from grounding import Grounder

KINDS = ("sets", "names", "put back", "count", "where", "see", "not understood")
FLOORS = {
    "sets": 0.90, "names": 0.95, "put back": 0.95, "count": 0.95, "where": 0.95, "see": 0.95,
    "not understood": 1.0,
}  # fmt: skip
DEFAULT_SCENES = 20


# --- the bench -------------------------------------------------------------------------------


Run = Callable[[DialogSession, int, random.Random, int], list[Task]]


def _one(step: Callable[[DialogSession, int, random.Random], Task | None]) -> Run:
    return lambda s, seed, rng, k: [t for t in (step(s, seed, rng),) if t is not None]


def _sets(s: DialogSession, seed: int, rng: random.Random, k: int) -> list[Task]:
    return [t for t in (run_set(s, seed, rng, k),) if t is not None]


# Each dialogue of a scene: the kinds it measures, how it runs (the k-th of the scene), and how
# many of it a scene has at most (a scene's sets, each of other members: one set a scene left
# 6 to 8 sets to a range of 20 scenes, too few to tell 90 % from 80 %).
SETS_PER_SCENE = 3
DIALOGUES: tuple[tuple[str, tuple[str, ...], Run, int], ...] = (
    ("questions", QUESTION_KINDS, lambda s, seed, rng, k: run_questions(s, seed, rng), 1),
    ("sets", ("sets",), _sets, SETS_PER_SCENE),
    ("names", ("names",), _one(run_names), 1),
    ("put back", ("put back",), _one(run_put_back), 1),
)


def run_scene(
    seed: int, grounder: Grounder, objects: int = 8, kinds: Iterable[str] = KINDS
) -> list[Task]:
    """Every task of scene `seed` of the kinds asked for, each dialogue on a fresh copy of the
    scene (the questions' first, before anything moves; up to SETS_PER_SCENE sets); a task
    during whose dialogue the manager caught a failure is a miss."""
    wanted = set(kinds)
    tasks: list[Task] = []
    for name, measures, run, most in DIALOGUES:
        if not wanted & set(measures):
            continue
        for k in range(most):
            rng = random.Random(f"{seed}:{name}")
            with session(seed, objects, grounder) as s:
                got = run(s, seed, rng, k)
                failures = s.manager.failures
            if not got:
                break
            for t in got:
                if failures and t.ok:
                    t = replace(t, ok=False, why=f"the manager caught {failures} failures")
                if t.kind in wanted:
                    tasks.append(t)
    return tasks


def tally(tasks: Sequence[Task]) -> dict[str, tuple[int, int]]:
    """(ok, counted) per kind, over the tasks that reached what is measured."""
    out = {}
    for kind in KINDS:
        counted = [t for t in tasks if t.kind == kind and t.reached]
        out[kind] = (sum(t.ok for t in counted), len(counted))
    return out


def report(tasks: Sequence[Task], seconds: float) -> tuple[str, bool]:
    """The summary lines and whether every floor is met (a kind with no task misses)."""
    lines, met = [], True
    for kind, (ok, n) in tally(tasks).items():
        rate = ok / n if n else 0.0
        hit = n > 0 and rate >= FLOORS[kind]
        met &= hit
        unreached = sum(t.kind == kind and not t.reached for t in tasks)
        extra = f", {unreached} not reached" if unreached else ""
        lines.append(
            f"{kind:15s} {rate:6.1%} ({ok}/{n}{extra}), floor {FLOORS[kind]:.0%}: "
            + ("met" if hit else "MISSED")
        )
    lines.append(f"wall time {seconds / 60:.1f} min")
    return "\n".join(lines), met


def bench_beyond(scenes: int = DEFAULT_SCENES, first_seed: int = 0, objects: int = 8) -> bool:
    """Runs every kind on scenes first_seed .. first_seed + scenes - 1, prints each task and
    the summary; whether every floor was met."""
    torch.set_num_threads(TORCH_THREADS)
    grounder = Grounder()
    start = time.perf_counter()
    tasks: list[Task] = []
    for seed in range(first_seed, first_seed + scenes):
        for t in run_scene(seed, grounder, objects):
            tasks.append(t)
            mark = "ok" if t.ok else ("not reached" if not t.reached else "MISSED")
            print(
                f"seed {seed:3d} {t.kind:14s} {mark:6s} {t.seconds:5.1f} s | "
                + " / ".join(t.said)
                + (f" | {t.why}" if t.why else ""),
                flush=True,
            )
    text, met = report(tasks, time.perf_counter() - start)
    print(text, flush=True)
    return met


def main(argv: list[str] | None = None) -> int:
    from app.commands.bench import scene_count, seed_number

    parser = argparse.ArgumentParser(
        prog="python -m app.bench.beyond", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--scenes", type=scene_count, default=DEFAULT_SCENES)
    parser.add_argument("--first-seed", type=seed_number, default=0)
    args = parser.parse_args(argv)
    return 0 if bench_beyond(args.scenes, args.first_seed) else 1
