"""What the bench's tasks share: a task's verdict, the words the scripted person uses, and the
scene's truth (which object a highlight is)."""

from __future__ import annotations

import random
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from app.bridge.dialog_session import is_object, truth_objects
from grounding import box_iou
from sim import World
from sim.dataset.geometry import Obj

NUMBER_WORDS = (
    "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    "eleven", "twelve",
)  # fmt: skip
RELATION_WORDS = {"in": ("in", "into"), "on": ("on", "onto")}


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


def simple_name(obj: Obj, objects: Sequence[Obj], rng: random.Random) -> str | None:
    """ "the bowl" (the only one; sometimes with its colour) or "the blue bowl" (the only blue
    one), None when neither singles it out among `objects`."""
    same = [o for o in objects if o["category"] == obj["category"]]
    coloured = f"the {obj['color']} {obj['category']}"
    if len(same) == 1:
        return coloured if rng.random() < 0.5 else f"the {obj['category']}"
    return coloured if sum(o["color"] == obj["color"] for o in same) == 1 else None


# --- the scene's truth -----------------------------------------------------------------------


def by_id(world: World) -> dict[int, Obj]:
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
