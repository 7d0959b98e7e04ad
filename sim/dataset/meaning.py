"""The structured meaning behind a referring expression, and the resolver that reads it in a scene.

An expression is generated from a `Meaning` (the target's attributes that are used, plus at most
one spatial part: a relation to a landmark, an image-wide extreme, an ordinal, or the robot's side)
and kept only when `resolve` finds exactly the target.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from sim.dataset.geometry import EXTREMES, RELATIONS, Obj, Truth, extreme, nth, relation, robot_side

KINDS = ("appearance", "relation", "image", "ordinal", "robot")
SIDES = ("left", "right")
MAX_ORDINAL = 3


@dataclass(frozen=True)
class Meaning:
    """Attributes (None = not said) and at most one spatial part; a landmark has attributes only."""

    category: str | None = None
    color: str | None = None
    size: str | None = None
    relation: str | None = None
    landmark: Meaning | None = None
    extreme: str | None = None
    ordinal: int | None = None
    side: str | None = None
    robot_side: str | None = None

    def __post_init__(self) -> None:
        spatial = [self.relation, self.extreme, self.ordinal, self.robot_side]
        if sum(part is not None for part in spatial) > 1:
            raise ValueError(f"a meaning has at most one spatial part, got {self}")
        if (self.relation is None) != (self.landmark is None):
            raise ValueError("a relation needs a landmark and a landmark needs a relation")
        if self.relation is not None and self.relation not in RELATIONS:
            raise ValueError(f"unknown relation {self.relation!r}; valid: {', '.join(RELATIONS)}")
        if self.landmark is not None and self.landmark.kind != "appearance":
            raise ValueError("a landmark is described by its appearance only")
        if self.extreme is not None and self.extreme not in EXTREMES:
            raise ValueError(f"unknown extreme {self.extreme!r}; valid: {', '.join(EXTREMES)}")
        if (self.ordinal is None) != (self.side is None):
            raise ValueError("an ordinal needs a side and a side needs an ordinal")
        if self.ordinal is not None and not 1 <= self.ordinal <= MAX_ORDINAL:
            raise ValueError(f"ordinal must be 1..{MAX_ORDINAL}, got {self.ordinal}")
        for side in (self.side, self.robot_side):
            if side is not None and side not in SIDES:
                raise ValueError(f"side must be 'left' or 'right', got {side!r}")

    @property
    def kind(self) -> str:
        """Which of KINDS the expression is, by its spatial part."""
        if self.relation is not None:
            return "relation"
        if self.extreme is not None:
            return "image"
        if self.ordinal is not None:
            return "ordinal"
        if self.robot_side is not None:
            return "robot"
        return "appearance"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict without the unset fields."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        if self.landmark is not None:
            out["landmark"] = self.landmark.to_dict()
        return {k: v for k, v in out.items() if v is not None}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Meaning:
        """Inverse of `to_dict`."""
        values = dict(data)
        if "landmark" in values:
            values["landmark"] = cls.from_dict(values["landmark"])
        return cls(**values)


def _looks_like(meaning: Meaning, obj: Obj) -> Truth:
    """Whether `obj` has the meaning's attributes; a medium object is only MAYBE small or large."""
    if meaning.category not in (None, obj["category"]) or meaning.color not in (None, obj["color"]):
        return Truth.FALSE
    if meaning.size in (None, obj["size"]):
        return Truth.TRUE
    return Truth.MAYBE if "medium" in (meaning.size, obj["size"]) else Truth.FALSE


def resolve(meaning: Meaning, objects: list[Obj]) -> list[int]:
    """Ids of the objects `meaning` may refer to, sorted; [] when none surely fits.

    A borderline object (a MAYBE of a spatial test, or a medium one for "small" / "large") counts
    as a possible referent, so a single id comes back only when exactly one object surely fits
    and no other might.
    """
    looks = {o["id"]: _looks_like(meaning, o) for o in objects}
    group = [o for o in objects if looks[o["id"]] is not Truth.FALSE]
    sure: list[int]
    maybe: list[int] = []
    if meaning.relation is not None and meaning.landmark is not None:
        found = resolve(meaning.landmark, objects)
        if len(found) != 1:
            return []
        landmark = next(o for o in objects if o["id"] == found[0])
        truth = {
            o["id"]: relation(meaning.relation, o, landmark) for o in group if o is not landmark
        }
        sure = [i for i, t in truth.items() if t is Truth.TRUE]
        maybe = [i for i, t in truth.items() if t is Truth.MAYBE]
    elif meaning.extreme is not None:
        sure, maybe = extreme(meaning.extreme, group)
    elif meaning.ordinal is not None and meaning.side is not None:
        sure, maybe = nth(meaning.ordinal, meaning.side, group)
    elif meaning.robot_side is not None:
        side = meaning.robot_side
        sure = [o["id"] for o in group if robot_side(side, o) is Truth.TRUE]
        maybe = [o["id"] for o in group if robot_side(side, o) is Truth.MAYBE]
    else:
        sure = [o["id"] for o in group]
    # A member that only may have the attributes is at best a possible referent.
    maybe += [i for i in sure if looks[i] is Truth.MAYBE]
    sure = [i for i in sure if looks[i] is Truth.TRUE]
    return sorted(set(sure) | set(maybe)) if sure else []
