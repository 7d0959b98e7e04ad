"""The held-out generator's support relations (issue 30), for evaluation only: sentences about
scenes with objects resting in and on others (`sim.dataset.stacked`, scene.json's `rests_on`).

    phrases = support_phrases(objects, random.Random(0))   # [Phrase, ...]

- "support": the object that lies in or on another, named by it ("the cup in the blue bowl",
  "the block on top of the plate", "the thing sitting in the bowl"); its `excluded` the one it
  lies in or on (the answer must not be the landmark itself).
- "support-carrier": the one that carries it ("the plate with the mug on it", "the bowl holding
  the ball", "the box under the red can"); `excluded` what it carries.
- "absent-support": a relation that holds for nothing in view ("the thing on the green plate"
  with nothing on it, "the cup in the bowl" with no cup in it): nothing fits.

The landmark is named by its category, or its colour and category, whichever singles it out;
the target by its category where it has a look-alike (so that the relation must tell them
apart), else by its category or a generic head. No training code imports this module.
"""

from __future__ import annotations

import random

from sim.dataset.geometry import Obj
from sim.dataset.heldout import LANDMARK_VISIBLE, Phrase
from sim.dataset.meaning import Meaning
from sim.support import IN, place_relation

SUPPORT_FAMILIES = ("support", "support-carrier")
SUPPORT_ABSENT = ("absent-support",)
TARGET_VISIBLE = 0.8  # a target at least this visible (a landmark: LANDMARK_VISIBLE)
CARRIED_FORMS = {
    "in": ("the {n} in the {l}", "the {n} inside the {l}", "the {n} sitting in the {l}",
           "the {n} that's in the {l}", "the {n} lying in the {l}"),
    "on": ("the {n} on the {l}", "the {n} on top of the {l}", "the {n} resting on the {l}",
           "the {n} that is on the {l}", "the {n} sitting on the {l}"),
}  # fmt: skip
CARRIER_FORMS = {
    "in": ("the {n} with the {l} in it", "the {n} holding the {l}", "the {n} that has a {c} in it",
           "the {n} containing the {l}"),
    "on": ("the {n} with the {l} on it", "the {n} holding the {l}", "the {n} that has a {c} on it",
           "the {n} under the {l}"),
}  # fmt: skip
EMPTY_FORMS = ("the thing {r} the {l}", "the object {r} the {l}", "the {c} {r} the {l}")


def _name(obj: Obj, objects: list[Obj]) -> str | None:
    """ "bowl" when it is the only one, "blue bowl" when it is the only blue one, else None."""
    same = [o for o in objects if o["category"] == obj["category"]]
    if len(same) == 1:
        return str(obj["category"])
    if sum(o["color"] == obj["color"] for o in same) == 1:
        return f"{obj['color']} {obj['category']}"
    return None


def _head(obj: Obj, objects: list[Obj], rng: random.Random) -> str:
    siblings = sum(o["category"] == obj["category"] for o in objects) > 1
    return str(obj["category"]) if siblings else rng.choice((obj["category"], "thing", "object"))


def _relation(carrier: Obj) -> str:
    return "in" if place_relation(carrier["category"]) == IN else "on"


def support_phrases(objects: list[Obj], rng: random.Random) -> list[Phrase]:
    """The scene's support sentences (module docstring), each with its truth."""
    by_id = {o["id"]: o for o in objects}
    out: list[Phrase] = []
    carriers = set()
    for a in objects:
        b = by_id.get(a.get("rests_on"))  # type: ignore[arg-type]
        if b is None:
            continue
        carriers.add(b["id"])
        r = _relation(b)
        lone = sum(
            o["category"] == a["category"] and o.get("rests_on") == b["id"] for o in objects
        ) == 1  # fmt: skip
        b_name, a_name = _name(b, objects), _name(a, objects)
        seen = a["visible_fraction"] >= TARGET_VISIBLE, b["visible_fraction"] >= LANDMARK_VISIBLE
        if b_name and lone and all(seen):
            text = rng.choice(CARRIED_FORMS[r]).format(n=_head(a, objects, rng), l=b_name)
            out.append(Phrase(text, "support", Meaning(category=a["category"]), a["id"],
                              excluded=(b["id"],)))  # fmt: skip
        carried_by = [o for o in objects if o.get("rests_on") == b["id"]]
        seen = b["visible_fraction"] >= LANDMARK_VISIBLE, a["visible_fraction"] >= LANDMARK_VISIBLE
        if a_name and len(carried_by) == 1 and all(seen):
            form = rng.choice(CARRIER_FORMS[r])
            text = form.format(n=_head(b, objects, rng), l=a_name, c=a["category"])
            out.append(Phrase(text, "support-carrier", Meaning(category=b["category"]), b["id"],
                              excluded=(a["id"],)))  # fmt: skip
    empty = [
        o for o in objects
        if o["id"] not in carriers and place_relation(o["category"]) is not None
        and o["visible_fraction"] >= TARGET_VISIBLE and _name(o, objects)
    ]  # fmt: skip
    for c in rng.sample(empty, min(2, len(empty))):
        others = sorted({o["category"] for o in objects if o["id"] != c["id"]})
        form = rng.choice(EMPTY_FORMS)
        text = form.format(r=_relation(c), l=_name(c, objects), c=rng.choice(others or ["thing"]))
        out.append(Phrase(text, "absent-support", Meaning(category="nothing"), None))
    return out
