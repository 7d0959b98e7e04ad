"""The held-out generator's typo, negation and perspective families (issue 30), for evaluation only.

    typo_phrase(target, objects, rng)      # "the bkue block": one word mistyped, and its reading
    negation_phrase(target, objects, rng)  # "the bottle that is not yellow", and whom it excludes
    perspective_phrase(target, objects, rng, eye)   # "the cup nearest the robot"

Typos are made as people make them at a keyboard: a neighbouring key, a letter dropped (words of
four letters or more), doubled, or two letters swapped, in the colour or the noun of a plain
description, never into another word we say. Negations name the target by what it is not: the
other objects of its category by their colours ("the bottle that is not yellow", "the non-red
cup", "any box except the gray one", "not the pink box, the other one", "the box that is neither
yellow nor white"), or the other objects of its colour by their categories ("the purple thing
that is not a ball"); the target is then the only object of its kind the words leave. Each
sentence carries a meaning that resolves to the target (its category and colour) and the ids of
the objects it excludes. No training code imports this module.
"""

from __future__ import annotations

import random

from sim.dataset.geometry import Obj
from sim.dataset.meaning import Meaning, resolve

# QWERTY rows; a key's neighbours are those beside it on its row and the rows above and below.
_ROWS = ("qwertyuiop", "asdfghjkl", "zxcvbnm")
_OFFSETS = (0.0, 0.25, 0.75)  # how far each row sits to the right of the one above


def _neighbours() -> dict[str, str]:
    where = {ch: (r, c + _OFFSETS[r]) for r, row in enumerate(_ROWS) for c, ch in enumerate(row)}
    out = {}
    for ch, (r, x) in where.items():
        out[ch] = "".join(
            o for o, (r2, x2) in where.items() if o != ch and abs(r2 - r) <= 1 and abs(x2 - x) < 1.3
        )
    return out


NEIGHBOURS = _neighbours()
TYPO_KINDS = ("neighbour", "dropped", "doubled", "swapped")
# Words a typo must not turn into: every word this generator says of our objects and colours.
_COLOURS = ("red", "orange", "yellow", "green", "blue", "purple", "pink", "white", "black")
_TAKEN = frozenset((
    *_COLOURS, "gray", "grey", "cup", "glass", "mug", "bottle", "can", "tin", "bowl", "box", "ball",
    "plate", "block", "cube", "one", "thing", "the", "a",
))  # fmt: skip


def mistype(word: str, rng: random.Random) -> str | None:
    """`word` with one typo of TYPO_KINDS, or None when every try made a word we say."""
    for _ in range(20):
        kind = rng.choice(TYPO_KINDS if len(word) >= 4 else ("neighbour", "doubled", "swapped"))
        i = rng.randrange(len(word))
        if kind == "neighbour":
            typed = word[:i] + rng.choice(NEIGHBOURS[word[i]]) + word[i + 1 :]
        elif kind == "dropped":
            typed = word[:i] + word[i + 1 :]
        elif kind == "doubled":
            typed = word[:i] + word[i] + word[i:]
        else:
            i = min(i, len(word) - 2)
            typed = word[:i] + word[i + 1] + word[i] + word[i + 2 :]
        if typed != word and typed not in _TAKEN:
            return typed
    return None


def _colour(name: str, rng: random.Random) -> str:
    return rng.choice(("grey", "gray")) if name in ("gray", "grey") else name


def _noun(category: str, rng: random.Random) -> str:
    return rng.choice(("cup", "glass")) if category == "cup" else category


def typo_phrase(
    target: Obj, objects: list[Obj], rng: random.Random
) -> tuple[str, Meaning, dict[str, str]] | None:
    """A plain description of `target` ("the blue block", "a purple bottle") with its colour or
    its noun mistyped, the meaning it says and the reading {typed: meant}; None when its colour
    and category do not single it out."""
    m = Meaning(category=target["category"], color=target["color"])
    if resolve(m, objects) != [target["id"]]:
        return None
    colour, noun = _colour(m.color or "", rng), _noun(m.category or "", rng)
    words = [colour, noun]
    k = rng.randrange(2)
    typed = mistype(words[k], rng)
    if typed is None:
        return None
    meant, words[k] = words[k], typed
    det = rng.choice(("the ", "the ", "a ", ""))
    return f"{det}{' '.join(words)}", m, {typed: meant}


def _one_colour(e: str, n: str, rng: random.Random, two: bool) -> str:
    forms = [
        f"the {n} that is not {e}", f"the {n} that isn't {e}", f"the non-{e} {n}",
        f"any {n} except the {e} one", f"the {n} other than the {e} one",
        f"a {n} but not the {e} one", f"any {n} but the {e} one",
    ]  # fmt: skip
    if two:
        forms.append(f"not the {e} {n}, the other one")
    return rng.choice(forms)


def _two_colours(e1: str, e2: str, n: str, rng: random.Random) -> str:
    return rng.choice((
        f"the {n} that is neither {e1} nor {e2}", f"the {n} that's neither {e1} nor {e2}",
        f"any {n} except the {e1} and the {e2} ones",
    ))  # fmt: skip


def _an(word: str) -> str:
    return f"an {word}" if word[0] in "aeiou" else f"a {word}"


def _other_categories(k: str, excluded: list[str], rng: random.Random) -> str:
    head = rng.choice(("thing", "object", "one"))
    if len(excluded) == 2:
        a, b = excluded
        return rng.choice((f"the {k} {head} that is neither {_an(a)} nor {_an(b)}",
                           f"the {k} {head} that's not {_an(a)} or {_an(b)}"))  # fmt: skip
    (a,) = excluded
    return rng.choice((
        f"the {k} {head} that is not {_an(a)}", f"the {k} {head} that isn't {_an(a)}",
        f"any {k} {head} except the {a}", f"the {k} {head} other than the {a}",
        f"the {k} {head}, but not the {a}",
    ))  # fmt: skip


def negation_phrase(
    target: Obj, objects: list[Obj], rng: random.Random
) -> tuple[str, Meaning, tuple[int, ...]] | None:
    """A sentence that names `target` by what the other objects of its category (or of its
    colour) are and it is not, the meaning it says (the target's category and colour, unique)
    and the ids of the objects it excludes; None when no such sentence singles it out (one or
    two other colours or categories, none the target's own)."""
    c, k = target["category"], target["color"]
    m = Meaning(category=c, color=k)
    if resolve(m, objects) != [target["id"]]:
        return None
    same_kind = [o for o in objects if o["category"] == c and o["id"] != target["id"]]
    same_colour = [o for o in objects if o["color"] == k and o["id"] != target["id"]]
    options = []
    colours = sorted({o["color"] for o in same_kind})
    if same_kind and len(colours) <= 2:
        options.append(("colour", same_kind, colours))
    categories = sorted({o["category"] for o in same_colour})
    if same_colour and len(categories) <= 2:
        options.append(("category", same_colour, categories))
    if not options:
        return None
    how, others, names = rng.choice(options)
    if how == "colour":
        n = _noun(c, rng)
        said = [_colour(e, rng) for e in names]
        if len(said) == 1:
            text = _one_colour(said[0], n, rng, two=len(others) == 1)
        else:
            text = _two_colours(said[0], said[1], n, rng)
    else:
        text = _other_categories(_colour(k, rng), names, rng)
    return text, m, tuple(sorted(o["id"] for o in others))


# Perspective (issue 30): the robot ("you", whose base is the world's origin) and the person
# (behind the camera) as landmarks, "{n}" the noun. Training says "closest to me", "nearer to
# you" and "farthest from me" of the camera's depth; these forms are not its.
PERSPECTIVE_FORMS = {
    ("robot", True): (
        "the {n} nearest the robot", "the {n} that's closest to you",
        "the {n} right in front of you", "the {n} by your hand", "the {n} within your reach",
        "the {n} closest to your arm", "the {n} nearest to the robot's base",
    ),
    ("robot", False): (
        "the {n} farthest from the robot", "the {n} furthest away from you",
        "the {n} that's farthest from your hand", "the {n} most distant from the robot",
    ),
    ("person", True): (
        "the {n} right by me", "the {n} nearest my side of the table",
        "the {n} just in front of me", "the {n} nearest me",
    ),
    ("person", False): (
        "the {n} farthest away from me", "the {n} most distant from me",
        "the {n} that's furthest from my side",
    ),
}  # fmt: skip
PERSPECTIVE_MARGIN_M = 0.05  # the target nearer (farther) than every other of its kind by this


def _table_distance(obj: Obj, at: tuple[float, float]) -> float:
    x, y = obj["position"][:2]
    return ((x - at[0]) ** 2 + (y - at[1]) ** 2) ** 0.5


def perspective_phrase(
    target: Obj, objects: list[Obj], rng: random.Random, eye: tuple[float, float] | None = None
) -> tuple[str, Meaning] | None:
    """A sentence that names `target` as the one of its category nearest (or farthest from) the
    robot, or the person at `eye` (the camera's x, y: the person stands behind it), by
    PERSPECTIVE_MARGIN_M on the table, and the meaning it says of the target's looks (its
    category: where it stands is measured, not a `Meaning`); None when it is no such one or has
    no other of its category."""
    c = target["category"]
    same = [o for o in objects if o["category"] == c and o["id"] != target["id"]]
    if not same:
        return None
    options = []
    for who, at in (("robot", (0.0, 0.0)), ("person", eye)):
        if at is None:
            continue
        mine = _table_distance(target, at)
        others = [_table_distance(o, at) for o in same]
        if mine + PERSPECTIVE_MARGIN_M <= min(others):
            options.append((who, True))
        if mine - PERSPECTIVE_MARGIN_M >= max(others):
            options.append((who, False))
    if not options:
        return None
    form = rng.choice(PERSPECTIVE_FORMS[rng.choice(options)])
    return form.format(n=_noun(c, rng)), Meaning(category=c)
