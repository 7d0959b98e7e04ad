"""The structured meaning behind a referring expression, and the resolver that reads it in a scene.

An expression is generated from a `Meaning` (the target's attributes that are used, plus at most
one spatial part: a relation to a landmark (or two, joined by "and"), "between" two landmarks, an
image-wide extreme, a comparative between the two of a kind, an ordinal, the robot's side or the
speaker's side) and kept only when `resolve` finds exactly the target.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from sim.dataset.geometry import (
    EXTREMES,
    RELATIONS,
    Obj,
    Truth,
    between,
    extreme,
    nth,
    relation,
    robot_side,
)

KINDS = (
    "appearance", "relation", "relations", "between", "image", "comparative", "ordinal", "robot",
    "speaker",
)  # fmt: skip
SIDES = ("left", "right")
MAX_ORDINAL = 5
BETWEEN = "between"
# A comparative is an extreme between exactly two of a kind ("the bigger of the two cups").
COMPARATIVES = tuple(e for e in EXTREMES if e != "middle")


@dataclass(frozen=True)
class Meaning:
    """Attributes (None = not said) and at most one spatial part; a landmark has attributes only.

    relation + landmark: one relation; relation2 + landmark2 beside them: a second one that must
    hold too ("right of the glass and left of the bottle"); relation "between" takes landmark and
    landmark2 (no relation2). comparative: an extreme among exactly two of a kind. side goes with
    ordinal; robot_side is the robot's own side ("your left"), speaker_side the user's ("my left",
    the image's left: the user stands behind the camera)."""

    category: str | None = None
    color: str | None = None
    size: str | None = None
    relation: str | None = None
    landmark: Meaning | None = None
    extreme: str | None = None
    ordinal: int | None = None
    side: str | None = None
    robot_side: str | None = None
    relation2: str | None = None
    landmark2: Meaning | None = None
    comparative: str | None = None
    speaker_side: str | None = None

    def __post_init__(self) -> None:
        spatial = [
            self.relation, self.extreme, self.ordinal, self.robot_side, self.comparative,
            self.speaker_side,
        ]  # fmt: skip
        if sum(part is not None for part in spatial) > 1:
            raise ValueError(f"a meaning has at most one spatial part, got {self}")
        if (self.relation is None) != (self.landmark is None):
            raise ValueError("a relation needs a landmark and a landmark needs a relation")
        if self.relation is not None and self.relation not in (*RELATIONS, BETWEEN):
            raise ValueError(f"unknown relation {self.relation!r}; valid: {', '.join(RELATIONS)}")
        if self.relation2 is not None and self.relation2 not in RELATIONS:
            raise ValueError(f"unknown relation {self.relation2!r}; valid: {', '.join(RELATIONS)}")
        needs_second = self.relation == BETWEEN or self.relation2 is not None
        if needs_second != (self.landmark2 is not None):
            raise ValueError(
                "'between' and a second relation need a second landmark, and only they"
            )
        if self.relation == BETWEEN and self.relation2 is not None:
            raise ValueError("'between' takes two landmarks and no second relation")
        for lm in (self.landmark, self.landmark2):
            if lm is not None and lm.kind != "appearance":
                raise ValueError("a landmark is described by its appearance only")
        if self.extreme is not None and self.extreme not in EXTREMES:
            raise ValueError(f"unknown extreme {self.extreme!r}; valid: {', '.join(EXTREMES)}")
        if self.comparative is not None and self.comparative not in COMPARATIVES:
            raise ValueError(
                f"unknown comparative {self.comparative!r}; valid: {', '.join(COMPARATIVES)}"
            )
        if (self.ordinal is None) != (self.side is None):
            raise ValueError("an ordinal needs a side and a side needs an ordinal")
        if self.ordinal is not None and not 1 <= self.ordinal <= MAX_ORDINAL:
            raise ValueError(f"ordinal must be 1..{MAX_ORDINAL}, got {self.ordinal}")
        for side in (self.side, self.robot_side, self.speaker_side):
            if side is not None and side not in SIDES:
                raise ValueError(f"side must be 'left' or 'right', got {side!r}")

    @property
    def kind(self) -> str:
        """Which of KINDS the expression is, by its spatial part."""
        if self.relation == BETWEEN:
            return "between"
        if self.relation2 is not None:
            return "relations"
        if self.relation is not None:
            return "relation"
        if self.extreme is not None:
            return "image"
        if self.comparative is not None:
            return "comparative"
        if self.ordinal is not None:
            return "ordinal"
        if self.robot_side is not None:
            return "robot"
        if self.speaker_side is not None:
            return "speaker"
        return "appearance"

    @property
    def landmarks(self) -> list[Meaning]:
        """The landmarks it speaks of, first one first."""
        return [m for m in (self.landmark, self.landmark2) if m is not None]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict without the unset fields."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        for key in ("landmark", "landmark2"):
            if out[key] is not None:
                out[key] = out[key].to_dict()
        return {k: v for k, v in out.items() if v is not None}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Meaning:
        """Inverse of `to_dict`."""
        values = dict(data)
        for key in ("landmark", "landmark2"):
            if key in values:
                values[key] = cls.from_dict(values[key])
        return cls(**values)


def _looks_like(meaning: Meaning, obj: Obj) -> Truth:
    """Whether `obj` has the meaning's attributes; a medium object is only MAYBE small or large."""
    if meaning.category not in (None, obj["category"]) or meaning.color not in (None, obj["color"]):
        return Truth.FALSE
    if meaning.size in (None, obj["size"]):
        return Truth.TRUE
    return Truth.MAYBE if "medium" in (meaning.size, obj["size"]) else Truth.FALSE


def _relations(meaning: Meaning, obj: Obj, landmarks: list[Obj]) -> Truth:
    """Whether `obj` stands in the meaning's relation(s) to its landmarks: the weakest of them."""
    if meaning.relation == BETWEEN:
        return between(obj, landmarks[0], landmarks[1])
    names = [n for n in (meaning.relation, meaning.relation2) if n is not None]
    return min(
        (relation(n, obj, lm) for n, lm in zip(names, landmarks, strict=True)),
        key=lambda t: t.value,
    )


def resolve(
    meaning: Meaning, objects: list[Obj], memo: dict[Meaning, list[int]] | None = None
) -> list[int]:
    """Ids of the objects `meaning` may refer to, sorted; [] when none surely fits.

    A borderline object (a MAYBE of a spatial test, or a medium one for "small" / "large") counts
    as a possible referent, so a single id comes back only when exactly one object surely fits
    and no other might. `memo` keeps the answers (landmarks' among them) for one `objects` list:
    describing a scene resolves the same landmarks thousands of times.
    """
    if memo is None:
        return _resolve(meaning, objects, None)
    if meaning not in memo:
        memo[meaning] = _resolve(meaning, objects, memo)
    return list(memo[meaning])


def _resolve(
    meaning: Meaning, objects: list[Obj], memo: dict[Meaning, list[int]] | None
) -> list[int]:
    looks = {o["id"]: _looks_like(meaning, o) for o in objects}
    group = [o for o in objects if looks[o["id"]] is not Truth.FALSE]
    sure: list[int]
    maybe: list[int] = []
    if meaning.relation is not None:
        landmarks = []
        for lm in meaning.landmarks:
            found = resolve(lm, objects, memo)
            if len(found) != 1:
                return []
            landmarks.append(next(o for o in objects if o["id"] == found[0]))
        if len({o["id"] for o in landmarks}) != len(landmarks):
            return []
        truth = {o["id"]: _relations(meaning, o, landmarks) for o in group if o not in landmarks}
        sure = [i for i, t in truth.items() if t is Truth.TRUE]
        maybe = [i for i, t in truth.items() if t is Truth.MAYBE]
    elif meaning.extreme is not None:
        sure, maybe = extreme(meaning.extreme, group)
    elif meaning.comparative is not None:
        sure, maybe = extreme(meaning.comparative, group) if len(group) == 2 else ([], [])
    elif meaning.ordinal is not None and meaning.side is not None:
        sure, maybe = nth(meaning.ordinal, meaning.side, group)
    elif meaning.robot_side is not None:
        side = meaning.robot_side
        sure = [o["id"] for o in group if robot_side(side, o) is Truth.TRUE]
        maybe = [o["id"] for o in group if robot_side(side, o) is Truth.MAYBE]
    elif meaning.speaker_side is not None:
        # The user faces the robot across the table: their left is the robot's right.
        side = "right" if meaning.speaker_side == "left" else "left"
        sure = [o["id"] for o in group if robot_side(side, o) is Truth.TRUE]
        maybe = [o["id"] for o in group if robot_side(side, o) is Truth.MAYBE]
    else:
        sure = [o["id"] for o in group]
    # A member that only may have the attributes is at best a possible referent.
    maybe += [i for i in sure if looks[i] is Truth.MAYBE]
    sure = [i for i in sure if looks[i] is Truth.TRUE]
    return sorted(set(sure) | set(maybe)) if sure else []
