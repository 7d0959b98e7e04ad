"""The bench's dialogues that move things: a set put on / in a target, a taught name followed
through three actions, and "put it back" (the module docstring of `app.bench.beyond` says how
each is chosen and judged)."""

from __future__ import annotations

import math
import random
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from app.bench.beyond.common import (
    NUMBER_WORDS,
    RELATION_WORDS,
    Task,
    by_id,
    plural,
    simple_name,
    which,
)
from app.bench.dialog import TruthUser, converse
from app.bench.robot import DISTURBED, MIN_VISIBLE
from app.bridge.dialog_session import DialogSession, truth_objects
from dialog import Turn
from sim import World, check_support, place_relation, poses, refusal, set_refusal
from sim.dataset.geometry import Obj
from sim.objects import ROUND
from sim.support import IN, inner_radius

BACK_XY = 0.02  # m: "put it back" within this of where it was (x, y)
AREA_SHARE = 0.5  # members' footprint at most this share of the target's top
OWNERS = ("Anna", "Tom", "Maria", "Sam")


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
    sets = choose_sets(world, graspable, rng)
    return sets[0] if sets else None


def choose_sets(
    world: World, graspable: Callable[[int], bool], rng: random.Random
) -> list[SetTask]:
    """Every set the scene offers, as the module docstring says, each with its target: one drawn
    with `rng` first, then the others of other members in the order of their descriptions."""
    objects = truth_objects(world)
    known = {o["id"]: o for o in objects}
    specs = {s.id: s for s in world.specs}
    groups: dict[tuple[str | None, str], list[int]] = {}
    for s in world.specs:
        groups.setdefault((s.color, s.category), []).append(s.id)
        groups.setdefault((None, s.category), []).append(s.id)

    def well(i: int) -> bool:
        return i in known and known[i]["visible_fraction"] > MIN_VISIBLE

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
    if not options:
        return []
    distinct = {(first := rng.choice(options)).members: first}
    for o in options:
        distinct.setdefault(o.members, o)
    return list(distinct.values())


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
        objects = by_id(self.world)
        shown = [which(h.box, objects.values()) for h in turn.highlights]
        members = set(self.members)
        if len(shown) == len(members) and set(shown) == members:
            return "yes"
        extra = [i for i in shown if i is not None and i not in members]
        if not extra or None in shown or not members <= set(shown):
            return "no"
        return exclusion(objects[extra[0]], [objects[i] for i in members if i in objects])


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
            off = float(np.linalg.norm(np.asarray(world.object_position(i)) - before[i].position))
            why = verdict.reason if off > DISTURBED else "not moved"
            return f"{world.spec(i).color} {world.spec(i).category} {i}: {why}"
    for i, pose in before.items():
        if i in (*task.members, task.target):
            continue
        moved = float(np.linalg.norm(np.asarray(world.object_position(i)) - pose.position))
        if moved > DISTURBED:
            return f"object {i} moved {100 * moved:.0f} cm"
    return ""


def run_set(s: DialogSession, seed: int, rng: random.Random, k: int = 0) -> Task | None:
    """The scene's `k`-th set dialogue (`choose_sets`; None: the scene has no more sets); the
    verdict by `score_set`."""
    sets = choose_sets(s.world, s.robot.robot.graspable, rng)
    if k >= len(sets):
        return None
    task = sets[k]
    command, where = set_commands(task, rng if k == 0 else random.Random(f"{seed}:sets:{k}"))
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
    now = by_id(world).get(object_id)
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
