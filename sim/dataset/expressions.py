"""Words for meanings: referring expressions with varied templates, word orders and synonyms.

`render(meaning, rng)` turns one `Meaning` into one sentence; the region descriptions for the
semantic captioner and the expressions that name nothing in a scene (absent.json) live here too.
"""

from __future__ import annotations

import random
import re

from sim.dataset.meaning import Meaning

# The wording's version: bump it when a change alters the sentences of a seed, as cached
# evaluation sets (app/commands/eval.py) are kept per version.
GENERATOR_VERSION = 3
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
GENERIC = ("object", "thing", "item", "one")
SIZE_WORDS = {"small": ("small", "little"), "large": ("large", "big")}
COLOR_WORDS = {"gray": ("gray", "grey"), "grey": ("grey", "gray")}
# Things that are never on our table, for the "nothing fits" evaluation.
UNKNOWN_NOUNS = (
    "elephant", "laptop", "banana", "phone", "scissors", "teddy bear", "book", "shoe",
    "apple", "spoon", "keyboard", "remote", "toothbrush", "umbrella", "pencil", "clock",
)  # fmt: skip

RELATION_WORDS = {
    "left_of": (
        "left of", "to the left of", "on the left of", "on the left side of", "just left of",
        "a little to the left of", "directly to the left of", "to the left side of",
    ),
    "right_of": (
        "right of", "to the right of", "on the right of", "on the right side of", "just right of",
        "a little to the right of", "directly to the right of", "to the right side of",
    ),
    "next_to": (
        "next to", "beside", "by", "alongside", "right next to", "adjacent to", "at the side of",
        "up against", "by the side of", "close beside",
    ),
    "near": (
        "near", "close to", "near to", "not far from", "close by", "in the vicinity of",
        "very close to", "nearby",
    ),
    "behind": (
        "behind", "in back of", "at the back of", "just behind", "directly behind", "right behind",
        "further back than",
    ),
    "in_front_of": (
        "in front of", "before", "just in front of", "directly in front of", "right in front of",
        "ahead of", "closer to me than",
    ),
}  # fmt: skip
# "{n}" is the noun phrase without its article: "small red cup", "red one", "object".
EXTREME_TEMPLATES = {
    "leftmost": (
        "the leftmost {n}", "the {n} on the far left", "the {n} furthest to the left",
        "the {n} most to the left", "the left most {n}",
    ),
    "rightmost": (
        "the rightmost {n}", "the {n} on the far right", "the {n} furthest to the right",
        "the {n} most to the right", "the right most {n}",
    ),
    "middle": (
        "the middle {n}", "the {n} in the middle", "the {n} in the centre", "the {n} in the center",
        "the central {n}",
    ),
    "closest": (
        "the closest {n}", "the nearest {n}", "the {n} closest to me", "the {n} nearest to me",
        "the {n} nearest to the camera", "the frontmost {n}", "the {n} at the front",
    ),
    "farthest": (
        "the farthest {n}", "the furthest {n}", "the {n} farthest from me",
        "the {n} farthest from the camera", "the {n} at the back", "the {n} furthest away",
    ),
    "biggest": ("the biggest {n}", "the largest {n}"),
    "smallest": ("the smallest {n}", "the tiniest {n}"),
}  # fmt: skip
# Comparatives between the two of a kind: {c} the comparative phrase, {n} the nominal.
COMPARATIVE_WORDS = {
    "leftmost": ("left", "one on the left"), "rightmost": ("right", "one on the right"),
    "closest": ("closer", "nearer"), "farthest": ("farther", "further"),
    "biggest": ("bigger", "larger"), "smallest": ("smaller", "littler"),
}  # fmt: skip
COMPARATIVE_TEMPLATES = (
    "the {c} {n}",
    "the {c} of the two {ns}",
    "the {c} one of the two {ns}",
    "the {c} {n} of the two",
)
COMPARATIVE_PHRASES = {
    "closest": ("the {n} nearer to me", "the {n} closer to me", "the {n} nearer to you"),
    "farthest": ("the {n} farther from me", "the {n} further away", "the {n} farther back"),
    "leftmost": ("the {n} more to the left", "the left one of the two {ns}"),
    "rightmost": ("the {n} more to the right", "the right one of the two {ns}"),
    "biggest": ("the {n} that is bigger", "the larger of the {ns}"),
    "smallest": ("the {n} that is smaller", "the smaller of the {ns}"),
}
# Where each of the two stands, for contrasts ("the cup on the left, not the one on the right")
# and fronted partitives ("of the two cups, the one on the left").
COMPARATIVE_PLACES = {
    "leftmost": ("on the left", "to the left", "on the left side"),
    "rightmost": ("on the right", "to the right", "on the right side"),
    "closest": ("in front", "at the front", "closer to me", "nearer to me"),
    "farthest": ("behind", "at the back", "further back", "farther away"),
    "biggest": ("that is bigger", "that is larger"),
    "smallest": ("that is smaller", "that is littler"),
}
COMPARATIVE_SIZES = {
    "biggest": ("big", "large", "bigger"),
    "smallest": ("small", "little", "smaller"),
}
OPPOSITE = {
    "leftmost": "rightmost", "rightmost": "leftmost", "closest": "farthest",
    "farthest": "closest", "biggest": "smallest", "smallest": "biggest",
}  # fmt: skip
CONTRAST_TEMPLATES = (
    "the {n} {p}, not the one {q}",
    "the {n} {p} and not the one {q}",
    "not the {n} {q} but the one {p}",
    "the {n} {p} rather than the one {q}",
)
PARTITIVE_TEMPLATES = (
    "of the two {ns}, the one {p}",
    "out of the two {ns}, the {c} one",
    "of the two {ns} the {c} one",
    "of both {ns}, the one {p}",
    "the one {p} of the two {ns}",
)
ORDINAL_WORDS = {
    1: ("first", "1st"), 2: ("second", "2nd"), 3: ("third", "3rd"), 4: ("fourth", "4th"),
    5: ("fifth", "5th"),
}  # fmt: skip
# Ordinals as people count: the count's start before or after the noun, or fronted ("counting
# from the left, the second cup"); {k} the number as a word or a digit ("cup number 2").
ORDINAL_TEMPLATES = (
    "the {o} {n} from the {s}",
    "the {o} {n} counting from the {s}",
    "the {o} {n} from {s}",
    "the {o} {n} on the {s}",
    "the {o} {n} if you count from the {s}",
    "the {o} {n} going from the {s}",
    "the {o} {n} as you go from the {s}",
    "the {o} {n} from the {s} end",
    "the {o} {n} from the {s} side",
    "the {n} that is {o} from the {s}",
    "the {n} {o} from the {s}",
    "counting from the {s}, the {o} {n}",
    "going from the {s}, the {o} {n}",
    "on the {s}, the {o} {n}",
    "from the {s} the {o} {n}",
    "{n} number {k} from the {s}",
    "the {n} in position {k} from the {s}",
    "{n} {k} counting from the {s}",
)
# The robot's own side, said of the robot ("your left") or of the robot as a landmark ("to the
# left of you"); the speaker's likewise ("my left", "to the left of me").
ROBOT_TEMPLATES = (
    "the {n} on your {s}", "the {n} to your {s}", "the {n} on your {s} side",
    "the {n} on your {s} hand side", "the {n} that is on your {s}", "the {n} at your {s}",
    "the {n} {s} of you", "the {n} to the {s} of you", "the {n} on the {s} of you",
    "the {n} at the {s} side of you", "the {n} that is to the {s} of you",
    "the {n} close to your {s} hand", "the {n} on your {s} hand", "the {n} near your {s} side",
    "on your {s}, the {n}", "the {n} which is on your {s} side",
)  # fmt: skip
SPEAKER_TEMPLATES = (
    "the {n} on my {s}", "the {n} to my {s}", "the {n} on my {s} side",
    "the {n} on my {s} hand side",
    "the {n} on the {s} hand side", "the {n} over on the {s}", "the {n} on the {s}",
    "the {n} at my {s}", "the {n} on the {s} side",
    "the {n} {s} of me", "the {n} to the {s} of me", "the {n} at the {s} side of me",
    "the {n} near my {s} hand", "the {n} on my {s} hand", "on my {s}, the {n}",
    "the {n} over to the {s}", "the {n} on the {s} as i look at it",
)  # fmt: skip
RELATION_TEMPLATES = (
    "{np} {r} {l}",
    "{np} that is {r} {l}",
    "{np} which is {r} {l}",
    "{np} {r} {l}",
    "{np} sitting {r} {l}",
    "{np} placed {r} {l}",
    "{np} that's {r} {l}",
    "{np} located {r} {l}",
    "{np} standing {r} {l}",
    "{np} you can see {r} {l}",
    "{np}, the one {r} {l}",
    "{np} lying {r} {l}",
    "{np} that sits {r} {l}",
)
BETWEEN_TEMPLATES = (
    "{np} between {l} and {l2}",
    "{np} that is between {l} and {l2}",
    "{np} in between {l} and {l2}",
    "{np} in the middle of {l} and {l2}",
    "{np} located between {l} and {l2}",
    "{np}, the one between {l} and {l2}",
    "{np} sitting in between {l} and {l2}",
    "{np} that's between {l} and {l2}",
    "{np} placed between {l} and {l2}",
    "{np} that stands between {l} and {l2}",
    "{np} right between {l} and {l2}",
    "{np} squeezed between {l} and {l2}",
    "{np} wedged in between {l} and {l2}",
    "{np} in the gap between {l} and {l2}",
    "{np} in the space between {l} and {l2}",
    "{np} with {l} and {l2} on either side",
    "{np} with {l} and {l2} on both sides of it",
    "between {l} and {l2}, {np}",
)
# Two relations: the second joined on ("and also ..."), or both inside one clause.
JOINS = (" and ", " and ", " and also ", " but ", ", and ", " and at the same time ")
BOTH_TEMPLATES = ("{np} that is both {r} {l} and {r2} {l2}", "{np} both {r} {l} and {r2} {l2}")
DETERMINERS = (("the", 0.7), ("that", 0.08), ("this", 0.04), ("a", 0.06), ("", 0.12))
# Words people add around a description; the networks must learn to let them pass.
OPENERS = (
    "", "", "", "", "", "please ", "um ", "find ", "i mean ", "i want ", "look for ",
    "could you find ", "can you show me ", "would you get ", "can you point to ", "i need ",
    "show me ", "could you please get ", "i would like ",
)  # fmt: skip
CLOSERS = (
    "", "", "", "", "", "", " please", " there", " on the table", " here", " over there",
    " for me", ", thanks", " for me please", ", thank you",
)  # fmt: skip
COLOR_FORMS = ("{k} {h}", "{k} colored {h}", "{k} coloured {h}", "{i} {h}", "{k} color {h}")
# "-ish" colour words as people spell them.
ISH = {
    "red": "reddish", "green": "greenish", "blue": "bluish", "yellow": "yellowish",
    "purple": "purplish", "pink": "pinkish", "white": "whitish", "black": "blackish",
    "gray": "grayish", "grey": "greyish", "brown": "brownish", "orange": "orangish",
}  # fmt: skip
COLOR_CLAUSES = (
    "{d} {h} that is {k}",
    "{d} {h} which is {k}",
    "{d} {h} in {k}",
    "{d} {h} that's {k}",
    "{d} {h} colored {k}",
    "{d} {k} {h}",
    "{d} {h} which is {k} in color",
)
NUMBER_WORDS = {"1st": "first", "2nd": "second", "3rd": "third", "4th": "fourth", "5th": "fifth"}
NUMBER_NAMES = {1: "one", 2: "two", 3: "three", 4: "four", 5: "five"}


def tokenize(text: str) -> list[str]:
    """Lower-case word tokens, as RefCOCO's `tokens`."""
    return re.findall(r"[a-z0-9]+", text.lower())


def _determiner(rng: random.Random) -> str:
    r, acc = rng.random(), 0.0
    for word, p in DETERMINERS:
        acc += p
        if r < acc:
            return f"{word} " if word else ""
    return "the "


def _head(m: Meaning, rng: random.Random, has_adjective: bool) -> str:
    if m.category is not None:
        return rng.choice(NOUNS.get(m.category, (m.category,)))
    if has_adjective and rng.random() < 0.7:
        return "one"
    return rng.choice(GENERIC)


def _color(m: Meaning, rng: random.Random) -> str:
    return rng.choice(COLOR_WORDS.get(m.color or "", (m.color or "",)))


def _nominal(m: Meaning, rng: random.Random) -> str:
    """The noun phrase without article: adjectives (size before colour) then the head noun."""
    words = []
    if m.size is not None:
        words.append(rng.choice(SIZE_WORDS.get(m.size, (m.size,))))
    head = _head(m, rng, m.size is not None or m.color is not None)
    if m.color is not None:
        form = rng.choice(COLOR_FORMS) if rng.random() < 0.2 else COLOR_FORMS[0]
        color = _color(m, rng)
        words.append(form.format(k=color, i=ISH.get(color, color), h=head))
    else:
        words.append(head)
    return " ".join(words)


def _plural(nominal: str) -> str:
    if nominal.endswith(("box", "dish", "glass")):
        return nominal + "es"
    return nominal + "s"


def _appearance(m: Meaning, rng: random.Random) -> str:
    if m.color is not None and rng.random() < 0.25:
        size = f"{rng.choice(SIZE_WORDS[m.size])} " if m.size in SIZE_WORDS else ""
        head = _head(m, rng, m.size is not None)
        text = rng.choice(COLOR_CLAUSES).format(d=_determiner(rng), h=size + head, k=_color(m, rng))
        return text.strip()
    return (_determiner(rng) + _nominal(m, rng)).strip()


def _spatial(m: Meaning, rng: random.Random) -> str:
    n = _nominal(m, rng)
    if m.relation is not None and m.landmark is not None:
        np = (_determiner(rng) + n).strip()
        landmark = rng.choice(("the ", "the ", "the ", "a ", "that ")) + _nominal(m.landmark, rng)
        if m.landmark2 is not None:
            landmark2 = "the " + _nominal(m.landmark2, rng)
        if m.relation == "between" and m.landmark2 is not None:
            return rng.choice(BETWEEN_TEMPLATES).format(np=np, l=landmark, l2=landmark2)
        r = rng.choice(RELATION_WORDS[m.relation])
        if m.relation2 is not None and m.landmark2 is not None:
            r2 = rng.choice(RELATION_WORDS[m.relation2])
            if rng.random() < 0.2:
                return rng.choice(BOTH_TEMPLATES).format(
                    np=np, r=r, l=landmark, r2=r2, l2=landmark2
                )
            text = rng.choice(RELATION_TEMPLATES).format(np=np, r=r, l=landmark)
            return text + rng.choice(JOINS) + f"{r2} {landmark2}"
        return rng.choice(RELATION_TEMPLATES).format(np=np, r=r, l=landmark)
    if m.extreme is not None:
        return rng.choice(EXTREME_TEMPLATES[m.extreme]).format(n=n)
    if m.comparative is not None:
        plain = Meaning(category=m.category, color=m.color, size=m.size)
        ns = _plural(_nominal(plain, rng)) if m.category is not None else ""
        draw = rng.random()
        if draw < 0.15:
            p = rng.choice(COMPARATIVE_PLACES[m.comparative])
            q = rng.choice(COMPARATIVE_PLACES[OPPOSITE[m.comparative]])
            if m.comparative in COMPARATIVE_SIZES and rng.random() < 0.5:
                big = rng.choice(COMPARATIVE_SIZES[m.comparative])
                small = rng.choice(COMPARATIVE_SIZES[OPPOSITE[m.comparative]])
                return f"the {big} {n}, not the {small} one"
            return rng.choice(CONTRAST_TEMPLATES).format(n=n, p=p, q=q)
        if draw < 0.3 and ns:
            p = rng.choice(COMPARATIVE_PLACES[m.comparative])
            c = rng.choice(COMPARATIVE_WORDS[m.comparative]).split()[-1]
            c = c if c not in ("left", "right") else f"{c}-hand"
            return rng.choice(PARTITIVE_TEMPLATES).format(ns=ns, p=p, c=c)
        if draw < 0.55:
            phrases = [t for t in COMPARATIVE_PHRASES[m.comparative] if ns or "{ns}" not in t]
            return rng.choice(phrases).format(n=n, ns=ns)
        c = rng.choice(COMPARATIVE_WORDS[m.comparative])
        templates = COMPARATIVE_TEMPLATES if ns else COMPARATIVE_TEMPLATES[:1]
        return rng.choice(templates).format(c=c, n=n, ns=ns)
    if m.ordinal is not None:
        o = rng.choice(ORDINAL_WORDS[m.ordinal])
        k = rng.choice((str(m.ordinal), NUMBER_NAMES[m.ordinal]))
        return rng.choice(ORDINAL_TEMPLATES).format(o=o, k=k, n=n, s=m.side)
    if m.robot_side is not None:
        return rng.choice(ROBOT_TEMPLATES).format(n=n, s=m.robot_side)
    if m.speaker_side is not None:
        return rng.choice(SPEAKER_TEMPLATES).format(n=n, s=m.speaker_side)
    return _appearance(m, rng)


def spoken(text: str) -> str:
    """The sentence as speech recognition writes it: lower case, no punctuation, number words."""
    words = [NUMBER_WORDS.get(w, w) for w in tokenize(text)]
    return " ".join(words)


def render(m: Meaning, rng: random.Random) -> str:
    """One sentence for `m`, its template, synonyms and surrounding words drawn from `rng`."""
    text = _spatial(m, rng)
    if rng.random() < 0.25:
        text = rng.choice(OPENERS) + text + rng.choice(CLOSERS)
    if rng.random() < 0.15:
        text = spoken(text)
    return re.sub(r"\s+", " ", text).strip()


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
    count: int = 8,
) -> list[tuple[str, Meaning | None]]:
    """`count` expressions naming nothing in a scene whose (category, colour) pairs are `present`,
    a quarter of each kind: a colour no object of a present category has ("the yellow cup" among
    red and blue cups), a category of ours the scene lacks, a relation to a landmark that is not
    there ("the cup left of the green bowl"), and a thing we never make ("the purple elephant"),
    each with the meaning it was said from (None for the things we never make)."""
    have = {c for c, _ in present}
    recolored = [(c, k) for c in sorted(have) for k in colors if (c, k) not in present]
    missing = [c for c in categories if c not in have]
    absent_pairs = [(c, k) for c in categories for k in colors if (c, k) not in present]
    out: dict[str, Meaning | None] = {}
    for i in range(count):
        kind = i % 4
        m: Meaning | None = None
        if kind == 0 and recolored:
            category, color = rng.choice(recolored)
            m = Meaning(category=category, color=color)
        elif kind == 1 and missing:
            category = rng.choice(missing)
            hue = rng.choice(colors) if rng.random() < 0.5 else None
            m = Meaning(category=category, color=hue)
        elif kind == 2 and have and absent_pairs:
            category, color = rng.choice(absent_pairs)
            target = Meaning(category=rng.choice(sorted(have)))
            rel = rng.choice(("left_of", "right_of", "next_to", "near", "behind", "in_front_of"))
            lm = Meaning(category=category, color=color if rng.random() < 0.7 else None)
            if (category, color) in present or (lm.color is None and category in have):
                continue
            m = Meaning(category=target.category, relation=rel, landmark=lm)
        if m is not None:
            out.setdefault(render(m, rng), m)
            continue
        noun = rng.choice(UNKNOWN_NOUNS)
        out.setdefault(f"the {rng.choice(colors)} {noun}" if rng.random() < 0.5 else f"the {noun}")
    return list(out.items())
