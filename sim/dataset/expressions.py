"""Words for meanings: referring expressions with varied templates, word orders and synonyms.

`render(meaning, rng)` turns one `Meaning` into one sentence; the region descriptions for the
semantic captioner and the expressions that name nothing in a scene (absent.json) live here too.
"""

from __future__ import annotations

import random
import re

from sim.dataset.meaning import Meaning

# Names people use for each category of sim/objects.py, the first being the plain one.
NOUNS: dict[str, tuple[str, ...]] = {
    "cup": ("cup", "glass", "tumbler"),
    "mug": ("mug", "coffee mug"),
    "bottle": ("bottle",),
    "can": ("can", "tin", "soda can"),
    "bowl": ("bowl",),
    "box": ("box", "carton", "package"),
    "ball": ("ball",),
    "plate": ("plate", "dish"),
    "block": ("block", "cube"),
}
GENERIC = ("object", "thing", "item")
SIZE_WORDS = {"small": ("small", "little"), "large": ("large", "big")}
COLOR_WORDS = {"gray": ("gray", "grey"), "grey": ("grey", "gray")}
# Things that are never on our table, for the "nothing fits" evaluation.
UNKNOWN_NOUNS = (
    "elephant", "laptop", "banana", "phone", "scissors", "teddy bear", "book", "shoe",
    "apple", "spoon", "keyboard", "remote", "toothbrush", "umbrella", "pencil", "clock",
)  # fmt: skip

RELATION_WORDS = {
    "left_of": ("left of", "to the left of", "on the left of"),
    "right_of": ("right of", "to the right of", "on the right of"),
    "next_to": ("next to", "beside", "by"),
    "near": ("near", "close to"),
    "behind": ("behind", "in back of"),
    "in_front_of": ("in front of",),
}
# "{n}" is the noun phrase without its article: "small red cup", "red one", "object".
EXTREME_TEMPLATES = {
    "leftmost": ("the leftmost {n}", "the {n} on the far left", "the {n} furthest to the left"),
    "rightmost": ("the rightmost {n}", "the {n} on the far right", "the {n} furthest to the right"),
    "middle": (
        "the middle {n}", "the {n} in the middle", "the {n} in the centre", "the {n} in the center",
    ),
    "closest": (
        "the closest {n}", "the nearest {n}", "the {n} closest to me", "the {n} nearest to me",
        "the {n} nearest to the camera", "the frontmost {n}",
    ),
    "farthest": (
        "the farthest {n}", "the furthest {n}", "the {n} farthest from me",
        "the {n} farthest from the camera", "the {n} at the back",
    ),
    "biggest": ("the biggest {n}", "the largest {n}"),
    "smallest": ("the smallest {n}", "the tiniest {n}"),
}  # fmt: skip
ORDINAL_WORDS = {1: ("first", "1st"), 2: ("second", "2nd"), 3: ("third", "3rd")}
ORDINAL_TEMPLATES = ("the {o} {n} from the {s}", "the {o} {n} counting from the {s}")
ROBOT_TEMPLATES = (
    "the {n} on your {s}", "the {n} to your {s}", "the {n} on your {s} side",
    "the {n} on your {s} hand side", "the {n} that is on your {s}",
)  # fmt: skip
RELATION_TEMPLATES = ("{np} {r} {l}", "{np} that is {r} {l}", "{np} which is {r} {l}")


def tokenize(text: str) -> list[str]:
    """Lower-case word tokens, as RefCOCO's `tokens`."""
    return re.findall(r"[a-z0-9]+", text.lower())


def _nominal(m: Meaning, rng: random.Random) -> str:
    """The noun phrase without article: adjectives (size before colour) then the head noun."""
    words = []
    if m.size is not None:
        words.append(rng.choice(SIZE_WORDS.get(m.size, (m.size,))))
    if m.color is not None:
        words.append(rng.choice(COLOR_WORDS.get(m.color, (m.color,))))
    if m.category is not None:
        words.append(rng.choice(NOUNS.get(m.category, (m.category,))))
    else:
        words.append("one" if words else rng.choice(GENERIC))
    return " ".join(words)


def _appearance(m: Meaning, rng: random.Random) -> str:
    if m.color is not None and m.category is not None and rng.random() < 0.15:
        size = f"{rng.choice(SIZE_WORDS[m.size])} " if m.size in SIZE_WORDS else ""
        noun = rng.choice(NOUNS.get(m.category, (m.category,)))
        color = rng.choice(COLOR_WORDS.get(m.color, (m.color,)))
        return f"the {size}{noun} that is {color}"
    article = "the " if rng.random() < 0.8 else ""
    return article + _nominal(m, rng)


def render(m: Meaning, rng: random.Random) -> str:
    """One sentence for `m`, its template and synonyms drawn from `rng`."""
    n = _nominal(m, rng)
    if m.relation is not None and m.landmark is not None:
        np = ("the " if rng.random() < 0.85 else "") + n
        landmark = "the " + _nominal(m.landmark, rng)
        r = rng.choice(RELATION_WORDS[m.relation])
        return rng.choice(RELATION_TEMPLATES).format(np=np, r=r, l=landmark)
    if m.extreme is not None:
        return rng.choice(EXTREME_TEMPLATES[m.extreme]).format(n=n)
    if m.ordinal is not None:
        o = rng.choice(ORDINAL_WORDS[m.ordinal])
        return rng.choice(ORDINAL_TEMPLATES).format(o=o, n=n, s=m.side)
    if m.robot_side is not None:
        return rng.choice(ROBOT_TEMPLATES).format(n=n, s=m.robot_side)
    return _appearance(m, rng)


def region_descriptions(category: str, color: str, size: str) -> list[str]:
    """Short visual descriptions of one object, most specific first ("small red cup", "red cup")."""
    nouns = NOUNS.get(category, (category,))
    sized = [f"{SIZE_WORDS[size][0]} {color} {nouns[0]}"] if size in SIZE_WORDS else []
    plain = [f"{color} {noun}" for noun in nouns]
    bare = [f"{SIZE_WORDS[size][0]} {nouns[0]}"] if size in SIZE_WORDS else []
    return sized + plain + bare + [nouns[0]]


def absent_sentences(
    present: set[tuple[str, str]],
    categories: list[str],
    colors: list[str],
    rng: random.Random,
    count: int = 4,
) -> list[str]:
    """`count` expressions naming nothing in a scene whose (category, colour) pairs are `present`.

    Half name a colour and category of ours that the scene lacks ("the green mug"), half a
    thing we never make ("the purple elephant", "the laptop").
    """
    missing = [(c, k) for c in categories for k in colors if (c, k) not in present]
    out: list[str] = []
    for i in range(count):
        if i % 2 == 0 and missing:
            category, color = rng.choice(missing)
            out.append(f"the {color} {rng.choice(NOUNS.get(category, (category,)))}")
        else:
            noun = rng.choice(UNKNOWN_NOUNS)
            out.append(f"the {rng.choice(colors)} {noun}" if rng.random() < 0.5 else f"the {noun}")
    return list(dict.fromkeys(out))
