"""Which meanings to say about each object of a scene: every one checked unique by the resolver.

Per target: the simplest appearance-only description when one is unique, then one meaning of each
spatial kind that holds (relation, image, ordinal, robot), then more spatial ones up to a cap, so
every form is learnt. Targets that cannot get `MIN_SENTENCES` unique expressions are skipped.
"""

from __future__ import annotations

import random
from collections.abc import Iterable
from dataclasses import dataclass, replace

from sim.dataset.expressions import render
from sim.dataset.geometry import EXTREMES, RELATIONS, Obj, Truth, between, relation, robot_side
from sim.dataset.meaning import BETWEEN, COMPARATIVES, MAX_ORDINAL, SIDES, Meaning, resolve

MIN_VISIBLE = 0.5  # targets and landmarks must be at least half visible (issue: skip occluded ones)
MIN_SENTENCES = 3
MAX_SENTENCES = 7
SPATIAL_KINDS = (
    "relation", "relations", "between", "image", "comparative", "ordinal", "robot", "speaker",
)  # fmt: skip
# At most this many two-landmark meanings are tried per target (they grow with the square).
MAX_PAIRS_TRIED = 12


@dataclass(frozen=True)
class Sentence:
    """One kept expression: its text, the meaning it was said from, and its landmarks' ids."""

    text: str
    meaning: Meaning
    landmark_id: int | None
    landmark2_id: int | None = None


@dataclass(frozen=True)
class Referral:
    """The expressions about one target object (scene id)."""

    target_id: int
    sentences: list[Sentence]


def attribute_sets(obj: Obj) -> list[Meaning]:
    """Appearance-only meanings that fit `obj`, simplest first ("cup", "red cup", ...)."""
    c, k, s = obj["category"], obj["color"], obj["size"]
    sets = [Meaning(category=c), Meaning(color=k, category=c)]
    if s != "medium":
        sets += [Meaning(size=s, category=c), Meaning(size=s, color=k, category=c)]
    return [*sets, Meaning(color=k)]


class _Scene:
    """The objects with what every target's candidates share: landmark descriptions, group sizes."""

    def __init__(self, objects: list[Obj]) -> None:
        self.objects = objects
        self._memo: dict[Meaning, list[int]] = {}
        self.landmarks = {
            o["id"]: m
            for o in objects
            if o["visible_fraction"] >= MIN_VISIBLE
            and (m := self.simplest_description(o)) is not None
        }

    def resolve(self, m: Meaning) -> list[int]:
        """`meaning.resolve` among these objects, each meaning worked out once."""
        return resolve(m, self.objects, self._memo)

    def simplest_description(self, obj: Obj) -> Meaning | None:
        """The first of `attribute_sets(obj)` that picks out `obj` alone, or None."""
        return next((m for m in attribute_sets(obj) if self.resolve(m) == [obj["id"]]), None)

    def group_size(self, m: Meaning) -> int:
        """How many objects have the attributes of `m` (surely or maybe)."""
        return len(self.resolve(Meaning(category=m.category, color=m.color, size=m.size)))


def _spatial_candidates(target: Obj, scene: _Scene, rng: random.Random) -> dict[str, list]:
    """Unique spatial meanings for `target` by kind, each with the simplest attributes that work."""
    tid, objects = target["id"], scene.objects
    attrs = [m for m in attribute_sets(target) if m.size is None] + [Meaning()]
    found: dict[str, list[Meaning]] = {kind: [] for kind in SPATIAL_KINDS}

    def first_unique(variants: Iterable[Meaning], min_group: int = 1) -> Meaning | None:
        for m in variants:
            if scene.group_size(m) >= min_group and scene.resolve(m) == [tid]:
                return m
        return None

    held: list[tuple[str, Obj, Meaning]] = []
    for other in objects:
        landmark = scene.landmarks.get(other["id"])
        if other["id"] == tid or landmark is None:
            continue
        order = attrs[::-1] if rng.random() < 0.2 else attrs
        for rel in RELATIONS:
            if relation(rel, target, other) is Truth.TRUE:
                held.append((rel, other, landmark))
                m = first_unique(replace(a, relation=rel, landmark=landmark) for a in order)
                if m is not None:
                    found["relation"].append(m)
    pairs = [(x, y) for i, x in enumerate(held) for y in held[i + 1 :] if x[1] is not y[1]]
    rng.shuffle(pairs)
    for (rel, _, lm), (rel2, _, lm2) in pairs[:MAX_PAIRS_TRIED]:
        m = first_unique(
            replace(a, relation=rel, landmark=lm, relation2=rel2, landmark2=lm2) for a in attrs
        )
        if m is not None:
            found["relations"].append(m)
    sides = {o["id"]: o for rel, o, _ in held if rel in ("left_of", "right_of")}
    for a_id, a in sides.items():
        for b_id, b in sides.items():
            if a_id < b_id and between(target, a, b) is Truth.TRUE:
                lm, lm2 = scene.landmarks[a_id], scene.landmarks[b_id]
                m = first_unique(
                    replace(x, relation=BETWEEN, landmark=lm, landmark2=lm2) for x in attrs
                )
                if m is not None:
                    found["between"].append(m)
    sized = attribute_sets(target) + [Meaning()]
    for ext in EXTREMES:
        pool = attrs if ext in ("biggest", "smallest") else sized
        m = first_unique((replace(a, extreme=ext) for a in pool), min_group=2)
        if m is not None:
            found["image"].append(m)
    for comp in COMPARATIVES:
        pool = attrs if comp in ("biggest", "smallest") else sized
        m = first_unique((replace(a, comparative=comp) for a in pool), min_group=2)
        if m is not None:
            found["comparative"].append(m)
    for n in range(1, MAX_ORDINAL + 1):
        for side in SIDES:
            variants = (replace(a, ordinal=n, side=side) for a in attrs)
            m = first_unique(variants, min_group=max(2, n))
            if m is not None:
                found["ordinal"].append(m)
    for side in SIDES:
        if robot_side(side, target) is Truth.TRUE:
            m = first_unique(replace(a, robot_side=side) for a in attrs)
            if m is not None:
                found["robot"].append(m)
        # The user's left is the robot's right (they face each other across the table).
        mirrored = "right" if side == "left" else "left"
        if robot_side(mirrored, target) is Truth.TRUE:
            m = first_unique(replace(a, speaker_side=side) for a in attrs)
            if m is not None:
                found["speaker"].append(m)
    return found


def describe_target(target: Obj, scene: _Scene, rng: random.Random) -> Referral | None:
    """Up to MAX_SENTENCES unique expressions for `target`, or None when it cannot get enough."""
    if target["visible_fraction"] < MIN_VISIBLE:
        return None
    appearance = [m for m in attribute_sets(target) if scene.resolve(m) == [target["id"]]]
    spatial = _spatial_candidates(target, scene, rng)
    chosen: list[Meaning] = appearance[:1]
    kinds = list(SPATIAL_KINDS)
    rng.shuffle(kinds)
    for kind in kinds:
        if spatial[kind] and len(chosen) < MAX_SENTENCES:
            chosen.append(spatial[kind].pop(rng.randrange(len(spatial[kind]))))
    rest = [m for kind in SPATIAL_KINDS for m in spatial[kind]] + appearance[1:]
    rng.shuffle(rest)
    chosen += rest[: max(0, MAX_SENTENCES - len(chosen))]
    sentences: dict[str, Sentence] = {}
    for m in chosen:
        text = render(m, rng)
        if text not in sentences:
            ids = [scene.resolve(lm)[0] for lm in m.landmarks] + [None, None]
            sentences[text] = Sentence(text, m, ids[0], ids[1])
    if len(sentences) < MIN_SENTENCES:
        return None
    return Referral(target["id"], list(sentences.values()))


def describe_scene(objects: list[Obj], rng: random.Random) -> list[Referral]:
    """Referrals for every object of a scene that can be described well enough, in id order."""
    scene, out = _Scene(objects), []
    for target in sorted(objects, key=lambda o: o["id"]):
        referral = describe_target(target, scene, rng)
        if referral is not None:
            out.append(referral)
    return out
