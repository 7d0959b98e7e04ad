"""Names people teach ("this is my mug"), each following its object, and the last object moved.

    names = Names()
    names.bind("my mug", Track(3, (0.42, 0.1, 0.05), "red mug"))
    names.use("pick up my mug")          # ("my mug", Track(...)): the name that text uses
    names.picked(3); names.released(3, (0.5, -0.1, 0.06))   # the robot's own actions
    names.seen(result.candidates)        # a new frame: the nearest proposal is the object now

How an object is followed: the robot's own actions say where it went (a pick puts it in the
hand; a place or put down says where it was let go, `ActionResult.position`), and in each new
frame the proposal nearest where it is believed to be, within `FOLLOW_WITHIN`, is it, or else
the only proposal captioned as it was. An object moved further than that among others like it,
or one hidden, is lost: the name stays, and the robot says it does not see it. A real robot
needs the same two things: where its gripper let go, and a tracker (or these rules) over its
frames.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dialog.forms import name_uses
from grounding import CATEGORY_NAMES, Candidate

Position = tuple[float, float, float]
# A proposal this near (metres, on the table) where a named object is believed to be is it.
FOLLOW_WITHIN = 0.08
# A proposal whose box's longer side is more than this many times a named object's, or less
# than its share, is something else near it (the bowl a block was let go in), when one of the
# object's size is near too; boxes of one object seen from one camera differ less.
SIZE_RATIO = 1.6
_GENERIC = ("one", "thing", "object")


@dataclass
class Track:
    """A named object: the robot's id of it, where it is believed to be (None while held or
    lost), stage 1's caption of it ("red mug") and how large it looked (`box_size`)."""

    id: int
    position: Position | None
    caption: str
    # The longer side (pixels) of its box when it was named, None when named while held.
    size: float | None = None


@dataclass
class Moved:
    """The last object the robot picked: its id, where it was picked from, its name in words,
    and where it was let go (None while held)."""

    object_id: int
    origin: Position | None
    caption: str | None
    now: Position | None = None


def _kind(noun: str) -> str:
    """The category a name's noun says ("coffee mug" -> "mug"), the noun itself when none."""
    head = noun.split()[-1] if noun else ""
    for category, names in CATEGORY_NAMES.items():
        if head in (n.split()[-1] for n in names):
            return category
    return head


def owner_and_noun(key: str) -> tuple[str, str]:
    """("my", "mug") of "my mug"."""
    owner, _, noun = key.partition(" ")
    return owner, noun


def spoken(key: str) -> str:
    """A name as the robot says it back: "my mug" -> "your mug", "anna's cup" -> "Anna's cup"."""
    owner, noun = owner_and_noun(key)
    said = {"my": "your", "your": "my", "our": "your"}.get(owner, owner.capitalize())
    return f"{said} {noun}".strip()


class Names:
    """The taught names of one dialogue and the objects they follow."""

    def __init__(self) -> None:
        self._tracks: dict[str, Track] = {}

    def ids(self) -> dict[str, int]:
        """{name: robot id}, as `dialog --jsonl` writes `names`."""
        return {key: track.id for key, track in self._tracks.items()}

    def named(self) -> dict[str, tuple[int, Position | None]]:
        """{name: (robot id, where it is believed to be)}."""
        return {key: (t.id, t.position) for key, t in self._tracks.items()}

    def bind(self, key: str, track: Track) -> None:
        """Teach `key` for the object of `track` (a name already taught moves to it)."""
        self._tracks[key] = track

    def forget(self, key: str) -> bool:
        """Take `key` back (or the name `key` uses); whether there was one."""
        found = self._match(*owner_and_noun(key)) if key not in self._tracks else key
        if found is None:
            return False
        del self._tracks[found]
        return True

    def _match(self, owner: str, noun: str) -> str | None:
        """The taught name for (owner, noun): the same owner and a noun of the same kind ("my
        cup" for "my glass"), or any of theirs for "my one"."""
        for key in self._tracks:
            k_owner, k_noun = owner_and_noun(key)
            if k_owner != owner:
                continue
            if noun == k_noun or noun in _GENERIC or _kind(noun) == _kind(k_noun):
                return key
        return None

    def use(self, text: str) -> tuple[str, Track] | None:
        """The taught name `text` uses ("put my mug on the plate"), and its track; None when
        it uses none."""
        for owner, noun in name_uses(text):
            key = self._match(owner, noun)
            if key is not None:
                return key, self._tracks[key]
        return None

    @staticmethod
    def unknown(text: str) -> str | None:
        """A name-like phrase of `text` ("my mug") when `use` found none, else None."""
        found = name_uses(text)
        return f"{found[0][0]} {found[0][1]}" if found else None

    def picked(self, object_id: int) -> None:
        """The robot picked `object_id`: it is in the hand."""
        for track in self._tracks.values():
            if track.id == object_id:
                track.position = None

    def released(self, object_id: int, position: Position | None) -> None:
        """The robot let `object_id` go at `position`."""
        for track in self._tracks.values():
            if track.id == object_id:
                track.position = position

    def seen(self, candidates: Sequence[Candidate], held: int | None = None) -> None:
        """A new frame: each named object not in the hand is the proposal nearest where it was
        believed to be (within FOLLOW_WITHIN on the table), which is where it now is."""
        for track in self._tracks.values():
            if track.position is None or track.id == held:
                continue
            near = locate(track, candidates)
            if near is not None and near.centroid is not None:
                track.position = near.centroid


def locate(track: Track, candidates: Sequence[Candidate]) -> Candidate | None:
    """The candidate a named object is: of those within FOLLOW_WITHIN (on the table) of where
    it is believed to be, one captioned as the same kind of thing (a block let go in a bowl lies
    nearer the bowl's centre than its own), then one of the size it had (`SIZE_RATIO`), then
    the nearest. Of the caption only the kind counts: a bowl holding a yellow block may be
    captioned "yellow" for it, and the block, half hidden, as something else. With none there,
    the only proposal captioned as the object was (a ball knocked away); None when it is held,
    lost or out of view."""
    if track.position is None:
        return None
    at = np.asarray(track.position[:2], float)
    kind = _kind(track.caption)
    near = []
    for c in candidates:
        if c.centroid is None:
            continue
        gap = float(np.linalg.norm(np.asarray(c.centroid[:2], float) - at))
        if gap <= FOLLOW_WITHIN:
            near.append((_kind(c.caption) != kind, not _alike_size(track.size, c.box), gap, c))
    if near:
        return min(near, key=lambda n: n[:3])[3]
    # Not where it was believed to be (knocked, rolled): the one proposal captioned as it was.
    alike = [c for c in candidates if c.centroid is not None and c.caption == track.caption]
    return alike[0] if len(alike) == 1 else None


def box_size(box: Sequence[float]) -> float:
    """The longer side (pixels) of an XYXY box."""
    return float(max(box[2] - box[0], box[3] - box[1]))


def _alike_size(size: float | None, box: Sequence[float]) -> bool:
    """Whether a box is of the size a named object had (within SIZE_RATIO either way); True
    when that size is not known."""
    return size is None or 1.0 / SIZE_RATIO <= box_size(box) / max(size, 1.0) <= SIZE_RATIO


def complete(key: str, described: str | None, caption: str) -> str:
    """A name taught as an owner alone ("mine", "Anna's") completed with what the object is:
    the person's noun for it when they said one ("the red glass is mine" -> "my glass"),
    else its category's plain name from its caption."""
    owner, noun = owner_and_noun(key)
    if noun:
        return key
    words = re.findall(r"[a-z']+", described or "")
    heads = {n.split()[-1] for names in CATEGORY_NAMES.values() for n in names}
    said = next((w for w in words if w in heads), None)
    if said is None:
        said = next((_kind(w) for w in caption.split() if w in heads), "one")
        said = CATEGORY_NAMES.get(said, (said,))[0]
    return f"{owner} {said}"
