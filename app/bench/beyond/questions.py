"""The bench's questions about the table, asked before anything moves: "how many ...?", "where is
...?", "what do you see?", and wordings the robot cannot take (it must say what it can do)."""

from __future__ import annotations

import random
import re
import time
from collections import Counter
from collections.abc import Callable
from functools import partial

from app.bench.beyond.common import NUMBER_WORDS, Task, by_id, plural, which
from app.bench.robot import MIN_VISIBLE
from app.bridge.dialog_session import DialogSession, truth_objects
from dialog import Turn
from sim import CATEGORIES, World
from sim.dataset.geometry import Obj

SEEN = 0.5  # visible fraction from which a question's answer must include the object
UNKNOWN = {
    "sets": ("sort all the blocks by colour", "arrange every cup in a circle",
             "line up the balls from small to big"),
    "names": ("whose cup is this", "tell me who owns the bowl", "remember my birthday"),
    "put back": ("rewind the last five minutes", "restore the table as it was this morning",
                 "go back in time"),
    "questions": ("why is the sky blue", "sing me a song about cups",
                  "what is the meaning of life"),
}  # fmt: skip
QUESTION_KINDS = ("count", "where", "see", "not understood")


def said_count(say: str) -> int | None:
    """The number an answer to "how many" says: "I see three cups." -> 3, "I see only one red
    block" -> 1, "I don't see any balls." -> 0; None when it says none."""
    s = say.lower().replace("\u2019", "'")
    if re.search(r"\b(don't|do not|can't|cannot) see any\b|\bi see no\b", s):
        return 0
    m = re.search(r"\bi (?:can )?see (?:only |just )?(\w+)", s)
    if m is None:
        return None
    word = m.group(1)
    if word in NUMBER_WORDS:
        return NUMBER_WORDS.index(word)
    if word in ("a", "an"):
        return 1
    return int(word) if word.isdigit() else None


def named_categories(say: str) -> set[str]:
    """The plain category names an answer uses, singular or plural."""
    s = say.lower()
    return {c for c in CATEGORIES if re.search(rf"\b({c}|{plural(c)})\b", s)}


def says_what_it_can_do(say: str) -> bool:
    """Whether an answer says what the robot can do ("... I can pick things up and ...")."""
    return bool(re.search(r"\bI can\b[^.]*\bpick", say, re.IGNORECASE))


# --- questions -------------------------------------------------------------------------------


def count_questions(world: World, rng: random.Random) -> list[tuple[str, int]]:
    """ "how many ... ?" and the true count: a category present (every object of it at least
    half visible) and another, absent or a colour and category."""
    objects = truth_objects(world)
    seen = {o["id"] for o in objects if o["visible_fraction"] >= SEEN}
    by_cat: dict[str, list[int]] = {}
    for s in world.specs:
        by_cat.setdefault(s.category, []).append(s.id)
    clear = sorted(c for c, ids in by_cat.items() if all(i in seen for i in ids))
    absent = sorted(c for c in CATEGORIES if c not in by_cat)
    forms = ("how many {} are there?", "how many {} do you see", "how many {} can you see?")
    out: list[tuple[str, int]] = []
    if clear:
        category = rng.choice(clear)
        out.append((rng.choice(forms).format(plural(category)), len(by_cat[category])))
    coloured = Counter(
        (s.color, s.category) for s in world.specs if s.category in clear
    )  # fmt: skip
    if coloured and (not absent or rng.random() < 0.5):
        (color, category), n = rng.choice(sorted(coloured.items()))
        out.append((rng.choice(forms).format(f"{color} {plural(category)}"), n))
    elif absent:
        out.append((rng.choice(forms).format(plural(rng.choice(absent))), 0))
    return out


def where_questions(world: World, rng: random.Random, most: int = 2) -> list[tuple[str, int]]:
    """ "where is the <colour> <category>?" for objects that description singles out."""
    objects = truth_objects(world)
    unique = [
        o for o in objects
        if o["visible_fraction"] > MIN_VISIBLE
        and sum(s.color == o["color"] and s.category == o["category"] for s in world.specs) == 1
    ]  # fmt: skip
    forms = ("where is the {}?", "where's the {}", "show me the {}")
    chosen = rng.sample(unique, min(most, len(unique)))
    return [(rng.choice(forms).format(f"{o['color']} {o['category']}"), o["id"]) for o in chosen]


def run_questions(s: DialogSession, seed: int, rng: random.Random) -> list[Task]:
    """The question tasks and the not-understood wordings of the scene, on one dialogue."""
    world, manager = s.world, s.manager
    objects = by_id(world)
    asked: list[tuple[str, str, Callable[[Turn], str]]] = []  # kind, words, why it is wrong
    for text, n in count_questions(world, rng):
        asked.append(("count", text, partial(_count_wrong, n)))
    for text, i in where_questions(world, rng):
        asked.append(("where", text, partial(_where_wrong, objects[i])))
    expected = {o["category"] for o in objects.values() if o["visible_fraction"] >= SEEN}
    see = rng.choice(("what do you see?", "what can you see", "what is on the table?"))
    asked.append(("see", see, partial(_see_wrong, expected)))
    for wordings in UNKNOWN.values():
        asked.append(("not understood", rng.choice(wordings), _unknown_wrong))
    manager.start()
    tasks: list[Task] = []
    for kind, text, wrong in asked:
        start = time.perf_counter()
        holding = manager.holding
        turn = manager.handle(text)
        why = wrong(turn)
        if not why and (turn.action is not None or turn.actions or manager.holding != holding):
            why = f"it acted: {turn.action or turn.actions}"
        if turn.state.confirming:
            manager.handle("cancel")
        if why:
            why += f" | said: {turn.say}"
        tasks.append(Task(kind, seed, not why, (text,), why, time.perf_counter() - start))
    return tasks


def _count_wrong(n: int, turn: Turn) -> str:
    return "" if said_count(turn.say) == n else f"the count is {n}"


def _where_wrong(obj: Obj, turn: Turn) -> str:
    shown = which(turn.highlight.box if turn.highlight else None, [obj])
    return "" if shown == obj["id"] else f"does not highlight object {obj['id']}"


def _see_wrong(expected: set[str], turn: Turn) -> str:
    missing = expected - named_categories(turn.say)
    return f"missing {', '.join(sorted(missing))}" if missing else ""


def _unknown_wrong(turn: Turn) -> str:
    return "" if says_what_it_can_do(turn.say) else "does not say what it can do"
