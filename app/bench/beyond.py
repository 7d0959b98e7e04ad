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
  of app/bench/robot.py with what is already there counted in; the widest)
  and whose top (a container's opening) has at least twice the members' footprint. Said
  as "put all the red blocks in the bowl", "put both ...", "move every ... into ...", "put the
  ... on ... one by one", or "pick up all the ..." and the place when asked. Shown a set, the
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
Exit status 1 when one is missed. Seeds 0-39 ran in 25 min on 2 cores shared at load 5 (12 min
of CPU), so the default 20 scenes take about 13 min there.
"""

from __future__ import annotations

import argparse
import math
import random
import re
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from functools import partial

import numpy as np
import torch

from app.bench.dialog import TruthUser, converse
from app.bench.robot import DISTURBED, MIN_VISIBLE
from app.bridge import TORCH_THREADS
from app.bridge.dialog_session import DialogSession, is_object, session, truth_objects
from dialog import Turn
from grounding import Grounder, box_iou
from sim import CATEGORIES, World, check_support, place_relation, poses, refusal, set_refusal
from sim.dataset.geometry import Obj
from sim.objects import ROUND
from sim.support import IN, inner_radius

KINDS = ("sets", "names", "put back", "count", "where", "see", "not understood")
FLOORS = {
    "sets": 0.90, "names": 0.95, "put back": 0.95, "count": 0.95, "where": 0.95, "see": 0.95,
    "not understood": 1.0,
}  # fmt: skip
SEEN = 0.5  # visible fraction from which a question's answer must include the object
BACK_XY = 0.02  # m: "put it back" within this of where it was (x, y)
AREA_SHARE = 0.5  # members' footprint at most this share of the target's top
DEFAULT_SCENES = 20
NUMBER_WORDS = (
    "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    "eleven", "twelve",
)  # fmt: skip
OWNERS = ("Anna", "Tom", "Maria", "Sam")
RELATION_WORDS = {"in": ("in", "into"), "on": ("on", "onto")}
UNKNOWN = {
    "sets": ("sort all the blocks by colour", "arrange every cup in a circle",
             "line up the balls from small to big"),
    "names": ("whose cup is this", "tell me who owns the bowl", "remember my birthday"),
    "put back": ("rewind the last five minutes", "restore the table as it was this morning",
                 "go back in time"),
    "questions": ("why is the sky blue", "sing me a song about cups",
                  "what is the meaning of life"),
}  # fmt: skip


@dataclass(frozen=True)
class Task:
    """One scripted dialogue (or question) and its verdict: the kind, the scene, what the person
    said, whether it met the kind's test, why not (empty when it did), wall seconds; `reached`
    False when it never got to what is measured (a put back whose pick failed)."""

    kind: str
    seed: int
    ok: bool
    said: tuple[str, ...]
    why: str = ""
    seconds: float = 0.0
    reached: bool = True


# --- words -----------------------------------------------------------------------------------


def plural(category: str) -> str:
    """ "box" -> "boxes", "cup" -> "cups"."""
    return category + ("es" if category.endswith(("x", "s", "ch", "sh")) else "s")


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


def simple_name(obj: Obj, objects: Sequence[Obj], rng: random.Random) -> str | None:
    """ "the bowl" (the only one; sometimes with its colour) or "the blue bowl" (the only blue
    one), None when neither singles it out among `objects`."""
    same = [o for o in objects if o["category"] == obj["category"]]
    coloured = f"the {obj['color']} {obj['category']}"
    if len(same) == 1:
        return coloured if rng.random() < 0.5 else f"the {obj['category']}"
    return coloured if sum(o["color"] == obj["color"] for o in same) == 1 else None


# --- the scene's truth -----------------------------------------------------------------------


def _by_id(world: World) -> dict[int, Obj]:
    return {o["id"]: o for o in truth_objects(world)}


def which(box: Sequence[float] | None, objects: Iterable[Obj]) -> int | None:
    """The object a highlighted box is (`is_object`; of two, the one it overlaps most), None
    when none."""
    if box is None:
        return None
    hits = [o for o in objects if is_object(tuple(box), o)]  # type: ignore[arg-type]
    if len(hits) > 1:
        ious = box_iou(np.array([box], float), np.array([o["box"] for o in hits], float))[0]
        hits = [hits[int(np.argmax(ious))]]
    return hits[0]["id"] if hits else None


def footprint(dims: Sequence[float], category: str) -> float:
    """m^2 an object covers seen from above (a circle for round ones)."""
    return math.pi * (0.5 * dims[0]) ** 2 if category in ROUND else dims[0] * dims[1]


def top_area(world: World, target: int) -> float:
    """m^2 a target offers: a container's opening, a flat top's area."""
    spec = world.spec(target)
    if place_relation(spec.category) == IN:
        return math.pi * inner_radius(spec, 0.5 * spec.dims[2]) ** 2
    return footprint(spec.dims, spec.category)


# --- sets ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SetTask:
    """A set to move: its description said of one member ("red block", "cup"), the members' ids,
    the target's id and its description ("the blue bowl"), and how it is put ("in" / "on")."""

    one: str
    members: tuple[int, ...]
    target: int
    target_name: str
    relation: str


def choose_set(
    world: World, graspable: Callable[[int], bool], rng: random.Random
) -> SetTask | None:
    """A set and a target for it as the module docstring says, drawn with `rng`; None when the
    scene has none."""
    objects = truth_objects(world)
    by_id = {o["id"]: o for o in objects}
    specs = {s.id: s for s in world.specs}
    groups: dict[tuple[str | None, str], list[int]] = {}
    for s in world.specs:
        groups.setdefault((s.color, s.category), []).append(s.id)
        groups.setdefault((None, s.category), []).append(s.id)

    def well(i: int) -> bool:
        return i in by_id and by_id[i]["visible_fraction"] > MIN_VISIBLE

    options: list[SetTask] = []
    for (color, category), ids in sorted(groups.items(), key=lambda kv: (kv[0][0] or "", kv[0][1])):
        if len(ids) < 2 or not all(well(i) and graspable(i) for i in ids):
            continue
        area = sum(footprint(specs[i].dims, specs[i].category) for i in ids)
        targets = [
            o for o in objects
            if well(o["id"]) and o["category"] != category
            and set_refusal([specs[i] for i in ids], specs[o["id"]]) is None
            and area <= AREA_SHARE * top_area(world, o["id"])
        ]  # fmt: skip
        named = [(o, simple_name(o, objects, rng)) for o in targets]
        named = [(o, n) for o, n in named if n is not None]
        if not named:
            continue
        target, name = max(named, key=lambda on: (max(on[0]["dims"][:2]), -on[0]["id"]))
        relation = place_relation(target["category"])
        assert relation is not None
        one = f"{color} {category}" if color else category
        options.append(SetTask(one, tuple(sorted(ids)), target["id"], str(name), relation))
    return rng.choice(options) if options else None


def set_commands(task: SetTask, rng: random.Random) -> tuple[str, str | None]:
    """The person's command for the set and, when it names no place, what they say when asked
    where ("put them in the bowl")."""
    many, n = plural(task.one), len(task.members)
    r = rng.choice(RELATION_WORDS[task.relation])
    t = task.target_name
    forms = [
        f"put all the {many} {r} {t}", f"move every {task.one} {r} {t}",
        f"put the {many} {r} {t} one by one", "pick up all the " + many,
    ]  # fmt: skip
    # "both" for two, "all three" from three on.
    forms.append(
        f"put both {many} {r} {t}" if n == 2 else f"put all {NUMBER_WORDS[n]} {many} {r} {t}"
    )
    command = rng.choice(forms)
    if not command.startswith("pick up all"):
        return command, None
    return command, rng.choice((f"put them {r} {t}", f"{r} {t}", f"put them all {r} {t}"))


@dataclass
class SetUser(TruthUser):
    """The person who means a set: shown a set, "yes" when it is exactly `members`, a correction
    for an extra one ("not the blue one"), else "no"; shown one object, "yes" when it is the
    target (the place asked about), else "no" (TruthUser with the target meant)."""

    members: tuple[int, ...] = ()
    target: int = -1

    def answer(self, turn: Turn, holding: int | None) -> str:
        if not turn.highlights:
            self.meant = {"pick": self.target, "place": self.target}
            return super().answer(turn, holding)
        by_id = _by_id(self.world)
        shown = [which(h.box, by_id.values()) for h in turn.highlights]
        members = set(self.members)
        if len(shown) == len(members) and set(shown) == members:
            return "yes"
        extra = [i for i in shown if i is not None and i not in members]
        if not extra or None in shown or not members <= set(shown):
            return "no"
        return exclusion(by_id[extra[0]], [by_id[i] for i in members if i in by_id])


def exclusion(extra: Obj, members: Sequence[Obj]) -> str:
    """How the person drops `extra` from a set: by a colour no member has, else by its
    category when no member has it, else "no"."""
    if all(m["color"] != extra["color"] for m in members):
        return f"not the {extra['color']} one"
    if all(m["category"] != extra["category"] for m in members):
        return f"not the {extra['category']}"
    return "no"


def score_set(world: World, task: SetTask, before: dict) -> str:
    """Why the set is not done (empty when it is): a member not on / in the target by
    `sim.check_support` (against the poses `before` the dialogue), or another object moved."""
    for i in task.members:
        verdict = check_support(world, i, task.target, before)
        if not verdict.ok:
            return f"{world.spec(i).color} {world.spec(i).category} {i}: {verdict.reason}"
    for i, pose in before.items():
        if i in (*task.members, task.target):
            continue
        moved = float(np.linalg.norm(np.asarray(world.object_position(i)) - pose.position))
        if moved > DISTURBED:
            return f"object {i} moved {100 * moved:.0f} cm"
    return ""


def run_set(s: DialogSession, seed: int, rng: random.Random) -> Task | None:
    """The set dialogue of the scene (None: no set); the verdict by `score_set`."""
    task = choose_set(s.world, s.robot.robot.graspable, rng)
    if task is None:
        return None
    command, where = set_commands(task, rng)
    user = SetUser(s.world, members=task.members, target=task.target)
    before = poses(s.world)
    start = time.perf_counter()
    s.manager.start()
    turns, _ = converse(s.manager, user, command)
    said = [command]
    if where is not None and not _placed(turns) and turns[-1].state.contract == "await_command":
        more, _ = converse(s.manager, user, where)
        turns += more
        said.append(where)
    why = score_set(s.world, task, before)
    if why and turns:
        why += f" | last: {turns[-1].say}"
    return Task("sets", seed, not why, tuple(said), why, time.perf_counter() - start)


def _placed(turns: Sequence[Turn]) -> bool:
    return any(a.type == "place" for t in turns for a in (*t.actions, t.action) if a is not None)


# --- names -----------------------------------------------------------------------------------


def _pick_target(
    obj: Obj, objects: Sequence[Obj], world: World, avoid: set[int], rng: random.Random
) -> tuple[Obj, str] | None:
    """The widest other object, not in `avoid`, that can take `obj`, with a name for it."""
    specs = {s.id: s for s in world.specs}
    fits = [
        o for o in objects
        if o["id"] != obj["id"] and o["id"] not in avoid and o["visible_fraction"] > MIN_VISIBLE
        and refusal(specs[obj["id"]], specs[o["id"]]) is None
    ]  # fmt: skip
    for o in sorted(fits, key=lambda o: (-max(o["dims"][:2]), o["id"])):
        name = simple_name(o, objects, rng)
        if name is not None:
            return o, name
    return None


def _pick_place_line(target: Obj, x: str, y: str, rng: random.Random) -> str:
    relation = place_relation(target["category"])
    assert relation is not None
    return f"pick up {x} and put it {rng.choice(RELATION_WORDS[relation])} {y}"


@dataclass(frozen=True)
class NamePlan:
    """The object to name and the three or four actions on others: pick `a`, put it on / in
    `b` (named `b_name`), pick `c`, and, when the last line is a pick, put `c` on / in `d`."""

    x: Obj
    a: Obj
    b: Obj
    b_name: str
    c: Obj
    d: tuple[Obj, str] | None


def choose_names(
    world: World, graspable: Callable[[int], bool], rng: random.Random
) -> NamePlan | None:
    """An object with a unique colour and category to name, and others to act on meanwhile."""
    objects = truth_objects(world)
    nameable = [
        o for o in objects
        if o["visible_fraction"] > MIN_VISIBLE and graspable(o["id"])
        and sum(s.category == o["category"] and s.color == o["color"] for s in world.specs) == 1
    ]  # fmt: skip
    rng.shuffle(nameable)
    for x in nameable:
        movable = [
            o for o in objects
            if o["id"] != x["id"] and o["visible_fraction"] > MIN_VISIBLE and graspable(o["id"])
            and simple_name(o, objects, rng) is not None
        ]  # fmt: skip
        rng.shuffle(movable)
        for a in movable:
            place = _pick_target(a, objects, world, {x["id"]}, rng)
            if place is None:
                continue
            rest = [c for c in movable if c["id"] not in (a["id"], place[0]["id"])]
            if rest:
                d = _pick_target(rest[0], objects, world, {x["id"], place[0]["id"], a["id"]}, rng)
                return NamePlan(x, a, place[0], place[1], rest[0], d)
    return None


def run_names(s: DialogSession, seed: int, rng: random.Random) -> Task | None:
    """The taught-name dialogue of the scene (None: no object to name, or none to act on)."""
    world, manager = s.world, s.manager
    plan = choose_names(world, s.robot.robot.graspable, rng)
    if plan is None:
        return None
    objects = truth_objects(world)
    x = plan.x
    description = f"the {x['color']} {x['category']}"
    owner = rng.choice(OWNERS)
    mine = rng.random() < 0.5
    key = f"my {x['category']}" if mine else f"{owner.lower()}'s {x['category']}"
    spoken = f"my {x['category']}" if mine else f"{owner}'s {x['category']}"
    said: list[str] = []
    start = time.perf_counter()
    manager.start()

    def say(text: str) -> Turn:
        said.append(text)
        return manager.handle(text)

    turn: Turn | None = None
    if rng.random() < 0.5:  # shown first, then named as "this"
        shown = say(rng.choice((f"where is {description}?", f"show me {description}")))
        if which(shown.highlight.box if shown.highlight else None, [x]) is not None:
            turn = say(rng.choice(("this is ", "call this one ", "that one is ")) + spoken)
    if turn is None:  # named by its description (also when the robot showed another one)
        turn = say(f"{description} is mine" if mine else f"{description} is {owner}'s")
    if turn.names.get(key) != x["id"]:
        why = f"not taught: {turn.say} (names {dict(turn.names)})"
        return Task("names", seed, False, tuple(said), why, time.perf_counter() - start)
    pick_last = plan.d is not None and rng.random() < 0.5
    lines = [
        (_pick_place_line(plan.b, str(simple_name(plan.a, objects, rng)), plan.b_name, rng),
         {"pick": plan.a["id"], "place": plan.b["id"]}),
        (f"pick up {simple_name(plan.c, objects, rng)}", {"pick": plan.c["id"]}),
    ]  # fmt: skip
    if pick_last and plan.d is not None:
        relation = str(place_relation(plan.d[0]["category"]))
        lines.append(
            (f"put it {rng.choice(RELATION_WORDS[relation])} {plan.d[1]}",
             {"pick": plan.c["id"], "place": plan.d[0]["id"]})
        )  # fmt: skip
    for line, meant in lines:
        converse(manager, TruthUser(world, meant), line)
        said.append(line)
    if pick_last and manager.holding is None:
        last = say(f"pick up {spoken}")
    else:
        last = say(rng.choice((f"where is {spoken}?", f"where's {spoken}", f"show me {spoken}")))
    if last.state.confirming:
        manager.handle("cancel")
    why = name_wrong(world, last, x["id"], key)
    return Task("names", seed, not why, tuple(said), why, time.perf_counter() - start)


def name_wrong(world: World, turn: Turn, object_id: int, key: str) -> str:
    """Why `turn` did not resolve the name `key` to the object (empty when it did): its
    highlight is not that object as it is now, or its `names` do not map the name to its id."""
    now = _by_id(world).get(object_id)
    shown = which(turn.highlight.box if turn.highlight else None, [now] if now else [])
    if shown != object_id:
        return f"the highlight is not the named object: {turn.say}"
    if turn.names.get(key) != object_id:
        return f"names {dict(turn.names)} do not map {key!r} to {object_id}"
    return ""


# --- put back --------------------------------------------------------------------------------


def run_put_back(s: DialogSession, seed: int, rng: random.Random) -> Task | None:
    """The put-back dialogue of the scene (None: nothing to pick with a target for it)."""
    world, manager = s.world, s.manager
    objects = truth_objects(world)
    picks = [
        o for o in objects
        if o["visible_fraction"] > MIN_VISIBLE and s.robot.robot.graspable(o["id"])
        and simple_name(o, objects, rng) is not None
    ]  # fmt: skip
    rng.shuffle(picks)
    for x in picks:
        place = _pick_target(x, objects, world, set(), rng)
        if place is not None:
            break
    else:
        return None
    y, y_name = place
    x_name = str(simple_name(x, objects, rng))
    where = world.object_position(x["id"])
    start = time.perf_counter()
    manager.start()
    line = _pick_place_line(y, x_name, y_name, rng)
    user = TruthUser(world, {"pick": x["id"], "place": y["id"]})
    turns, _ = converse(manager, user, line)
    said = [line]
    picked = any(
        a.type == "pick" and a.ok and a.object_id == x["id"]
        for t in turns for a in (*t.actions, t.action) if a is not None
    )  # fmt: skip
    if not picked:
        why = f"never picked: {turns[-1].say}"
        return Task("put back", seed, False, tuple(said), why, time.perf_counter() - start, False)
    back = rng.choice(
        (
            "put it back",
            "undo that",
            "no, put it back where it was",
            f"put the {x['category']} back",
        )
    )
    turns, _ = converse(manager, user, back)
    said.append(back)
    why = put_back_wrong(world, x["id"], where, s.robot.holding)
    if why:
        why += f" | last: {turns[-1].say}"
    return Task("put back", seed, not why, tuple(said), why, time.perf_counter() - start)


def put_back_wrong(world: World, object_id: int, where: Sequence[float], held: int | None) -> str:
    """Why the object is not back (empty when it is): still held, or more than BACK_XY (x, y)
    from `where`."""
    if held == object_id:
        return "it is still held"
    off = float(
        np.linalg.norm(np.asarray(world.object_position(object_id))[:2] - np.asarray(where)[:2])
    )
    return f"{100 * off:.1f} cm from where it was" if off > BACK_XY else ""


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
    by_id = _by_id(world)
    asked: list[tuple[str, str, Callable[[Turn], str]]] = []  # kind, words, why it is wrong
    for text, n in count_questions(world, rng):
        asked.append(("count", text, partial(_count_wrong, n)))
    for text, i in where_questions(world, rng):
        asked.append(("where", text, partial(_where_wrong, by_id[i])))
    expected = {o["category"] for o in by_id.values() if o["visible_fraction"] >= SEEN}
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


# --- the bench -------------------------------------------------------------------------------

QUESTION_KINDS = ("count", "where", "see", "not understood")


def _one(step: Callable[[DialogSession, int, random.Random], Task | None]) -> Callable[
    [DialogSession, int, random.Random], list[Task]
]:  # fmt: skip
    return lambda s, seed, rng: [t for t in (step(s, seed, rng),) if t is not None]


# Each dialogue of a scene: the kinds it measures and how it runs.
DIALOGUES: tuple[
    tuple[str, tuple[str, ...], Callable[[DialogSession, int, random.Random], list[Task]]], ...
] = (
    ("questions", QUESTION_KINDS, run_questions),
    ("sets", ("sets",), _one(run_set)),
    ("names", ("names",), _one(run_names)),
    ("put back", ("put back",), _one(run_put_back)),
)


def run_scene(
    seed: int, grounder: Grounder, objects: int = 8, kinds: Iterable[str] = KINDS
) -> list[Task]:
    """Every task of scene `seed` of the kinds asked for, each dialogue on a fresh copy of the
    scene (the questions' first, before anything moves); a task during whose dialogue the
    manager caught a failure is a miss."""
    wanted = set(kinds)
    tasks: list[Task] = []
    for name, measures, run in DIALOGUES:
        if not wanted & set(measures):
            continue
        rng = random.Random(f"{seed}:{name}")
        with session(seed, objects, grounder) as s:
            got = run(s, seed, rng)
            failures = s.manager.failures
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


if __name__ == "__main__":
    sys.exit(main())
