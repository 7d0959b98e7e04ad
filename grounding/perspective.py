"""Perspective (issue 30): the robot and the person as landmarks with known places. "the cup
nearest the robot", "the bowl closest to you", "the block right in front of you", "the ball by
your hand", "the mug within your reach", "the can farthest from me", "the plate right by me".

    view = parse_perspective("the cup nearest the robot")
    view.positive, view.who, view.nearest        # "the cup", "robot", True
    d = distances(scene, view, relevant)         # metres on the table from the robot
    key, sure = by_distance(key, d, view.nearest)   # the relevant candidates, nearest first

A rule layer over the networks, which learnt "closest" and "farthest" as the camera's depth and
nothing of the robot: "you", "your hand", "the robot", "the arm" are the robot, whose base is the
world's origin (CONTRACT.md); "me" and "myself" are the person, who stands behind the camera. The
positive part ("the cup") is grounded as a query of its own; of the candidates it names (those
whose rank key is within NAMED_NATS of the best) the nearest to the landmark on the table (or
the farthest) comes first, the others keep their order after them. When the two nearest are
about as near (within TIE_M), how sure the answer is halves. Left to the networks: the robot's
or the person's left and right ("the cup on your left", "by my left hand"), which they learnt.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from grounding.ranking import NAMED_NATS
from grounding.text import tokenize

if TYPE_CHECKING:
    from grounding.grounder import SceneState

ROBOT, PERSON = "robot", "person"
# Words that are the robot or the person on their own, and after "your" / "my" / "the".
_SELF = {"you": ROBOT, "yourself": ROBOT, "u": ROBOT, "me": PERSON, "myself": PERSON}
_ROBOT_PARTS = frozenset((
    "hand", "hands", "arm", "gripper", "fingers", "base", "reach", "side", "shoulder", "body",
))  # fmt: skip
_PERSON_PARTS = frozenset(("side", "end", "seat", "chair", "place", "spot"))
_ROBOT_NOUNS = frozenset(("robot", "arm", "gripper", "manipulator", "mico"))
# Cue words before the landmark: near or far; connectors between the cue and the landmark.
_NEAR = frozenset((
    "nearest", "closest", "nearer", "closer", "near", "close", "next", "by", "beside", "within",
    "front",
))  # fmt: skip
_FAR = frozenset(("farthest", "furthest", "farther", "further", "far", "away", "distant", "out"))
_CONNECT = frozenset(("to", "from", "of", "the", "in", "right", "just", "most", "as", "possible"))
# Words that lead into the cue's clause ("the cup that is closest to you").
_LEADS = frozenset(("that", "which", "is", "s", "are", "thats", "whichever", "who"))
_SIDES = frozenset(("left", "right", "lefthand", "righthand"))
TIE_M = 0.03  # m: the two nearest about as near
_AHEAD = 100.0  # nats over the best key that put the named candidates before the others
_STEP = 5.0  # nats between one named candidate and the next farther (nearer) one


@dataclass(frozen=True)
class Perspective:
    """A query that measures from the robot or the person: `positive` the text to ground without
    the measure, `who` ROBOT or PERSON, `nearest` True (nearest) or False (farthest)."""

    positive: str
    who: str
    nearest: bool


def _landmark(tokens: list[str], i: int) -> tuple[str, int] | None:
    """(who, length) of a landmark starting at tokens[i] ("you", "your hand", "the robot's
    arm", "me", "my side"), None when none does."""
    word = tokens[i]
    after = tokens[i + 1] if i + 1 < len(tokens) else ""
    if word in _SELF:
        return (_SELF[word], 1) if after not in _SIDES else None
    if word == "your" and after in _ROBOT_PARTS:
        return ROBOT, 2
    if word == "my" and after in _PERSON_PARTS:
        return PERSON, 2
    n = 2 if word == "the" and after in _ROBOT_NOUNS else 1 if word in _ROBOT_NOUNS else 0
    if not n:
        return None
    if tokens[i + n : i + n + 1] == ["s"] and tokens[i + n + 1 : i + n + 2] != []:
        n += 2 if tokens[i + n + 1] in _ROBOT_PARTS else 1  # "the robot's hand"
    return ROBOT, n


def parse_perspective(text: str) -> Perspective | None:
    """The query's measure from the robot or the person (`Perspective`), or None when it has
    none (a landmark with no near / far cue before it, such as "left of you", is not one)."""
    tokens = tokenize(text)
    for i in range(len(tokens)):
        found = _landmark(tokens, i)
        if found is None:
            continue
        who, n = found
        j = i - 1
        while j >= 0 and tokens[j] in _CONNECT:
            j -= 1
        if j < 0 or tokens[j] not in _NEAR | _FAR:
            continue
        if tokens[j] == "front" and not (j > 0 and tokens[j - 1] == "in"):
            continue  # "the front of you" is a side, not a measure
        start = j - 1 if tokens[j] == "front" else j
        while start > 0 and tokens[start - 1] in _NEAR | _FAR | _LEADS | _CONNECT - {"the"}:
            start -= 1  # "farthest away from", "that is right by", "as close as possible to"
        nearest = not _FAR & set(tokens[start : j + 1])
        before = tokens[:start]
        rest = tokens[i + n :]
        if rest[:1] == ["than"]:
            continue  # "closer to me than the bowl": a comparison with a thing, the networks'
        if rest[:3] == ["of", "the", "table"]:  # "my side of the table"
            rest = rest[3:]
        words = before + rest
        if not any(w.isalpha() for w in words):
            continue
        return Perspective(" ".join(words), who, nearest)
    return None


def landmark_point(who: str, eye: np.ndarray | None) -> np.ndarray | None:
    """(2,) where the landmark is on the table (x, y, metres): the robot's base at the origin,
    the person at the camera (behind it); None when the camera's place is not known."""
    if who == ROBOT:
        return np.zeros(2)
    return None if eye is None else np.asarray(eye, dtype=np.float64)[:2]


def distances(scene: SceneState, view: Perspective, indices: np.ndarray) -> np.ndarray:
    """(R,) for the scene's proposals `indices` their distance on the table (x, y, metres) from
    the robot or the person `view` measures from; nan without depth."""
    at = landmark_point(view.who, scene.eye)
    out = np.full(len(indices), np.nan)
    for k, i in enumerate(indices):
        c = scene.proposals[int(i)].centroid
        if at is not None and c is not None:
            out[k] = float(np.hypot(c[0] - at[0], c[1] - at[1]))
    return out


def by_distance(key: np.ndarray, distances: np.ndarray, nearest: bool) -> tuple[np.ndarray, float]:
    """(rank keys, how sure the first is the one meant) for the relevant candidates' `key` (R,)
    and their `distances` (R,) from the landmark (nan where unknown): the candidates the positive
    part names (within NAMED_NATS of the best key, with a distance) nearest first (or farthest),
    before the others in their order."""
    named = (key >= key.max() - NAMED_NATS) & np.isfinite(distances)
    if not named.any():
        return key, 1.0
    d = np.where(named, distances, np.inf if nearest else -np.inf)
    signed = d if nearest else -d
    order = np.argsort(signed, kind="stable")
    new = key.astype(np.float64).copy()
    top = float(key.max()) + _AHEAD
    for rank, i in enumerate(order[: int(named.sum())]):
        new[i] = top - _STEP * rank
    sure = 1.0
    if named.sum() > 1 and abs(d[order[1]] - d[order[0]]) < TIE_M:
        sure = 0.5
    return new, sure
