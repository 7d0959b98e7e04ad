"""The held-out sentences of one scene: the meanings a split may lack (two relations, between, a
comparative, the speaker's side, the fourth and fifth), expressions that name nothing in it, by
kind, and `scene_phrases`, which re-words them all with `sim.dataset.heldout` (for evaluation
only: no training code imports either).

    phrases = scene_phrases(objects, {target_id: [meaning, ...]}, random.Random(0))
"""

from __future__ import annotations

import random
from collections.abc import Iterable
from dataclasses import replace

from sim.dataset.geometry import RELATIONS, Obj, Truth, between, relation
from sim.dataset.heldout import (
    FOREIGN,
    HEADS,
    ISH,
    LANDMARK_VISIBLE,
    Phrase,
    _appearance_families,
    _attributes,
    _paper_spatial,
    _relation,
    _typed,
    polite,
    reword,
)
from sim.dataset.heldout_words import negation_phrase, perspective_phrase, typo_phrase
from sim.dataset.meaning import BETWEEN, COMPARATIVES, MAX_ORDINAL, SIDES, Meaning, resolve

# ---- meanings the split may lack -------------------------------------------------------------

EXTRA_KINDS = ("relations", "between", "comparative", "speaker", "ordinal")


def _looks(obj: Obj) -> list[Meaning]:
    """Appearance meanings without size that fit `obj`, simplest first."""
    c, k = obj["category"], obj["color"]
    return [Meaning(category=c), Meaning(color=k, category=c), Meaning(color=k)]


def _landmarks(target: Obj, objects: list[Obj]) -> list[tuple[Obj, Meaning]]:
    """The other objects that are visible enough, each with its simplest unique description."""
    out = []
    for o in objects:
        if o["id"] == target["id"] or o["visible_fraction"] < LANDMARK_VISIBLE:
            continue
        m = next((m for m in _looks(o) if resolve(m, objects) == [o["id"]]), None)
        if m is not None:
            out.append((o, m))
    return out


def _unique(variants: Iterable[Meaning], tid: int, objects: list[Obj]) -> list[Meaning]:
    return [m for m in variants if resolve(m, objects) == [tid]]


def _group(m: Meaning, objects: list[Obj]) -> int:
    return len(resolve(_attributes(m), objects))


def extra_meanings(
    target: Obj, objects: list[Obj], rng: random.Random, kinds: Iterable[str] = EXTRA_KINDS
) -> list[Meaning]:
    """At most one unique meaning of each of `kinds` (of EXTRA_KINDS) for `target`, the simplest
    attributes first: two relations joined by "and", "between", a comparative between the two of
    its kind, the speaker's side, and the fourth or fifth from a side."""
    tid, kinds = target["id"], set(kinds)
    attrs = _looks(target)[:2]
    landmarks = _landmarks(target, objects)
    found: dict[str, list[Meaning]] = {k: [] for k in EXTRA_KINDS}
    if kinds & {"relations", "between"}:
        for (a, la), (b, lb) in ((x, y) for x in landmarks for y in landmarks if x[0] is not y[0]):
            if "between" in kinds and a["u"] < b["u"] and between(target, a, b) is Truth.TRUE:
                variants = (replace(m, relation=BETWEEN, landmark=la, landmark2=lb) for m in attrs)
                found["between"] += _unique(variants, tid, objects)[:1]
            if "relations" not in kinds:
                continue
            ra = [r for r in RELATIONS if relation(r, target, a) is Truth.TRUE]
            rb = [r for r in RELATIONS if relation(r, target, b) is Truth.TRUE]
            pairs = [(r1, r2) for r1 in ra for r2 in rb]
            if pairs and a["id"] < b["id"]:
                r1, r2 = rng.choice(pairs)
                variants = (
                    replace(m, relation=r1, landmark=la, relation2=r2, landmark2=lb) for m in attrs
                )
                found["relations"] += _unique(variants, tid, objects)[:1]
    for m in attrs:
        if "comparative" in kinds and _group(m, objects) == 2:
            found["comparative"] += _unique(
                (replace(m, comparative=c) for c in COMPARATIVES), tid, objects
            )
        if _group(m, objects) < 2:
            continue
        if "speaker" in kinds:
            found["speaker"] += _unique((replace(m, speaker_side=s) for s in SIDES), tid, objects)
        if "ordinal" in kinds:
            variants = (
                replace(m, ordinal=n, side=s)
                for n in range(4, MAX_ORDINAL + 1)
                for s in SIDES
                if _group(m, objects) >= n
            )
            found["ordinal"] += _unique(variants, tid, objects)
    return [rng.choice(found[k]) for k in EXTRA_KINDS if k in kinds and found[k]]


# ---- absent ----------------------------------------------------------------------------------


def _absent_things(objects: list[Obj], rng: random.Random) -> dict[str, list[Meaning]]:
    """Per absent kind, appearance meanings that resolve to nothing in `objects`: a category no
    object has (ours or one we never make, maybe with a colour), and a colour no object of a
    present category has."""
    present = {o["category"] for o in objects}
    colours = sorted(ISH)
    categories = [Meaning(category=c) for c in [*FOREIGN, *HEADS] if c not in present]
    categories += [Meaning(category=c, color=rng.choice(colours)) for c in FOREIGN]
    recoloured = [
        Meaning(color=k, category=c)
        for c in sorted(present)
        for k in colours
        if not resolve(Meaning(color=k, category=c), objects)
    ]
    return {"absent-category": categories, "absent-colour": recoloured}


def absent_phrases(objects: list[Obj], rng: random.Random, per_kind: int = 4) -> list[Phrase]:
    """Up to `per_kind` expressions of each of ABSENT_KINDS naming nothing in `objects`: an absent
    category ("the toaster", "the green giraffe"), an absent colour on a present category ("the
    yellow cup" where cups are but none is yellow), a present target beside an absent landmark
    ("the cup next to the kettle", "the cup left of the yellow bowl")."""
    things = _absent_things(objects, rng)
    out: list[Phrase] = []
    for kind in ("absent-category", "absent-colour"):
        pool = things[kind]
        for m in rng.sample(pool, min(per_kind, len(pool))):
            renderers = [r for f, r in _appearance_families(m) if f != "generic-head"]
            text = rng.choice(renderers)(m, rng)
            if rng.random() < 0.3:
                text = polite(text, rng)
            out.append(Phrase(_typed(text, rng), kind, m, None))
    landmarks = things["absent-category"] + things["absent-colour"]
    targets = [m for o in objects for m in _looks(o)[:2] if resolve(m, objects)]
    if targets and landmarks:
        for _ in range(per_kind):
            target, landmark = rng.choice(targets), rng.choice(landmarks)
            m = replace(target, relation=rng.choice(RELATIONS), landmark=landmark)
            render = rng.choice((_relation, _paper_spatial))
            out.append(Phrase(_typed(render(m, rng) or "", rng), "absent-landmark", m, None))
    return list({p.text: p for p in out}.values())


def scene_phrases(
    objects: list[Obj],
    meanings: dict[int, list[Meaning]],
    rng: random.Random,
    extra: bool = True,
    absent_per_kind: int = 4,
    eye: tuple[float, float] | None = None,
) -> list[Phrase]:
    """Held-out sentences for the scene `objects` (scene.json dicts with `u` and `depth`): each
    target's meanings (scene id -> meanings, e.g. the data set's), with `extra` the meanings of
    EXTRA_KINDS its meanings lack, re-worded by `reword`; then the absent expressions, then per
    target a typo and a negation where one singles it out, then a measure from the robot or from
    the person at `eye` (the camera's x, y) where one does (`heldout_words`; each family drawn
    after those before it, so that their sentences are those of the generator before it)."""
    by_id = {o["id"]: o for o in objects}
    out: list[Phrase] = []
    for tid in sorted(meanings):
        said = list(dict.fromkeys(meanings[tid]))
        if extra:
            missing = [k for k in EXTRA_KINDS if all(m.kind != k for m in said)]
            said += extra_meanings(by_id[tid], objects, rng, missing)
        for m in said:
            out += [Phrase(text, family, m, tid) for text, family in reword(m, rng, objects)]
    out += absent_phrases(objects, rng, absent_per_kind)
    for tid in sorted(meanings):
        typo = typo_phrase(by_id[tid], objects, rng)
        if typo is not None:
            text, m, reading = typo
            out.append(Phrase(_typed(text, rng), "typo", m, tid, read_as=tuple(reading.items())))
        negation = negation_phrase(by_id[tid], objects, rng)
        if negation is not None:
            text, m, excluded = negation
            out.append(Phrase(_typed(text, rng), "negation", m, tid, excluded=excluded))
    for tid in sorted(meanings):
        view = perspective_phrase(by_id[tid], objects, rng, eye)
        if view is not None:
            out.append(Phrase(_typed(view[0], rng), "perspective", view[1], tid))
    return out
