"""A second phrasing generator, for evaluation only: no training code imports it.

It says a `Meaning` the ways people talk about objects on a table, in constructions of its own
(not those of `sim/dataset/expressions.py`, which training learns from): articles, demonstratives
or none, "one"/"thing"/"object"/"item" heads, colour as a predicate or relative clause, "-colored"
and "-ish", partitive superlatives and comparatives between two, the speaker's and the robot's
sides, "and", "between", ordinals to the fifth, the forms speech recognition prints and polite
requests, and the seed paper's own phrasings (reference/seed-paper.tex). Every sentence is tagged
with its construction family. It also finds, per target, the meanings of the kinds the split may
lack (two relations, between, a comparative, the speaker's side, the fourth and fifth), and writes
expressions that name nothing in the scene, by kind, each checked against its objects.

Version 2 of the training wording took up many of this module's first constructions ("not far
from", "to the left of you", "of the two cups, the one on the left", "could you find"); each was
replaced by another that training does not say, and tests/sim/test_heldout.py checks that the
relation, ordinal, side and request forms share none with training's.

    texts = reword(meaning, random.Random(0), objects)   # [(text, family), ...]

(`sim.dataset.heldout_scene` gathers a scene's meanings and writes its held-out set.)
"""

from __future__ import annotations

import random
import re
from collections.abc import Callable
from dataclasses import dataclass

from sim.dataset.geometry import Obj
from sim.dataset.meaning import BETWEEN, Meaning, resolve

FAMILIES = (
    "appearance-plain", "appearance-predicate", "demonstrative", "colored-suffix", "generic-head",
    "seed-paper", "relation", "two-relations", "between", "comparative", "superlative", "ordinal",
    "speaker-side", "robot-side", "asr-form", "polite", "typo", "negation", "perspective",
)  # fmt: skip
ABSENT_KINDS = ("absent-category", "absent-colour", "absent-landmark")

# Head nouns per category of sim/objects.py; "glass" and "water bottle" are the paper's words.
HEADS: dict[str, tuple[str, ...]] = {
    "cup": ("cup", "glass"),
    "mug": ("mug",),
    "bottle": ("bottle", "water bottle"),
    "can": ("can", "drink can", "tin can"),
    "bowl": ("bowl",),
    "box": ("box", "cardboard box"),
    "ball": ("ball",),
    "plate": ("plate",),
    "block": ("block", "toy block"),
}
GENERIC_HEADS = ("thing", "object", "item")
SIZES = {"small": ("tiny", "small-sized"), "large": ("huge", "large-sized")}
ISH = {
    "red": "reddish", "orange": "orangish", "yellow": "yellowish", "green": "greenish",
    "blue": "bluish", "purple": "purplish", "pink": "pinkish", "white": "whitish",
    "black": "blackish", "gray": "greyish",
}  # fmt: skip
# Things never on our table (none a name of one of our categories).
FOREIGN = (
    "toaster", "kettle", "teapot", "fork", "knife", "candle", "stapler", "sponge", "vase", "lamp",
    "wallet", "glove", "giraffe", "rubber duck", "tennis racket", "flower pot",
)  # fmt: skip
ORDINALS = {1: "first", 2: "second", 3: "third", 4: "fourth", 5: "fifth"}
NUMERALS = {1: "1st", 2: "2nd", 3: "3rd", 4: "4th", 5: "5th"}
NUMBERS = {"1": "one", "2": "two", "3": "three", "4": "four", "5": "five"}
RELATION_WORDS = {
    "left_of": (
        "off to the left of", "over to the left of", "slightly left of", "a bit to the left of",
        "on the left-hand side of",
    ),
    "right_of": (
        "off to the right of", "over to the right of", "slightly right of",
        "a bit to the right of", "on the right-hand side of",
    ),
    "next_to": ("right beside", "immediately next to", "pressed up against", "neighbouring"),
    "near": ("a short distance from", "not too far from", "quite close to", "around"),
    "behind": ("slightly behind", "a bit behind", "set back behind", "at the rear of"),
    "in_front_of": ("slightly in front of", "a bit in front of", "out in front of"),
}  # fmt: skip
# Where the target stands: "{np} {v} {r} {l}"; a verb or a clause between the noun and the relation.
RELATION_LINKS = ("resting", "that rests", "positioned", "which stands", "set", "that i see")
SUPERLATIVES = {
    "leftmost": ("the {n} at the very left", "the {n} all the way on the left", "the far-left {n}",
                 "the {n} on the extreme left", "the {n} that's leftmost"),
    "rightmost": ("the {n} at the very right", "the {n} all the way on the right",
                  "the far-right {n}", "the {n} on the extreme right", "the {n} that's rightmost"),
    "middle": ("the {n} right in the middle", "the {n} in the very middle",
               "the {n} in the middle of the row", "the {n} at the centre of the row"),
    "closest": ("the {n} nearest the front", "the {n} in the very front",
                "the {n} closest to where i am", "the {n} that's nearest of all"),
    "farthest": ("the {n} at the very back", "the most distant {n}", "the {n} farthest back",
                 "the {n} furthest from where i am"),
    "biggest": ("the biggest of the {p}", "the largest of all the {p}", "the {n} that's biggest"),
    "smallest": ("the smallest of the {p}", "the littlest {n}", "the {n} that's the smallest"),
}  # fmt: skip
# Between the two of a kind: "{p}" the plural, "{n}" the noun phrase.
COMPARATIVE_FORMS = {
    "leftmost": ("the left one in the pair of {p}", "the {n} on the left of the pair",
                 "the one of the two {p} that's on the left",
                 "the {n} on the left, not the right one"),
    "rightmost": ("the right one in the pair of {p}", "the {n} on the right of the pair",
                  "the one of the two {p} that's on the right",
                  "the {n} on the right, not the left one"),
    "closest": ("the one of the two {p} that's nearer to me", "whichever {n} is closer to me",
                "the {n} of the pair that's nearer to me",
                "the {n} up front, not the one at the back"),
    "farthest": ("the one of the two {p} that's farther from me", "whichever {n} is further back",
                 "the {n} of the pair that's farther away",
                 "the {n} at the back, not the front one"),
    "biggest": ("the one of the two {p} that's bigger", "the {n} that's the bigger of the two",
                "the bigger {n} of the pair", "the big {n} rather than the little one"),
    "smallest": ("the one of the two {p} that's smaller", "the {n} that's the smaller of the two",
                 "the smaller {n} of the pair", "the little {n} rather than the big one"),
}  # fmt: skip
# Height and width words hold only when the dimension says so too (our margin: 15 % more).
TALLER_RATIO = 1.15
SPEAKER_FORMS = (
    "the {n} over to my {s}", "the {n} by my {s} hand", "the {n} off to my {s}",
    "the {n} on the {s} from where i'm standing", "the {n} on the {s} as i see it",
    "the {n} on the {s}-hand side from me",
)  # fmt: skip
ROBOT_FORMS = (
    "the {n} over on your {s}", "the {n} you have on your {s}",
    "the {n} on the {s} from your point of view", "the {n} by your {s} hand",
    "the {n} off to your {s}",
)  # fmt: skip
ORDINAL_FORMS = (
    "the {o} {n} starting from the {s}", "beginning at the {s}, the {o} {n}",
    "the {o} {n} when you count from the {s}", "the {o} {n} in from the {s}",
    "the {o}-from-{s} {n}",
)  # fmt: skip
POLITE = (
    "would you mind finding {x}?", "please could you pick out {x}?", "can you locate {x} for me?",
    "would you kindly point at {x}?", "i'm looking for {x}, can you help?",
)  # fmt: skip
# Around a phrase that starts with "of the plates, ..." or "beginning at the left, ...", where
# a verb cannot take it as its object.
POLITE_AROUND = ("{x}, if you don't mind", "{x}, if you'd be so kind", "{x} would be great")
# The seed paper's words for relations, extremes and the two of a kind (reference/seed-paper.tex).
PAPER_RELATIONS = {
    "left_of": "left of", "right_of": "right of", "next_to": "next to", "near": "near",
    "behind": "behind", "in_front_of": "in front of",
}  # fmt: skip
PAPER_EXTREMES: dict[str, tuple[str, ...]] = {
    "leftmost": ("the leftmost {n}",), "rightmost": ("the rightmost {n}",),
    "middle": ("the {n} in the middle", "the middle {n}"), "farthest": ("the {n} at the back",),
}  # fmt: skip
PAPER_COMPARATIVES: dict[str, tuple[str, ...]] = {
    "leftmost": ("left {n}", "the left {n}"), "rightmost": ("right {n}", "the right {n}"),
    "biggest": ("the larger {n}",),
}  # fmt: skip
LANDMARK_VISIBLE = 0.5  # landmarks at least half visible, as the training generator's targets


@dataclass(frozen=True)
class Phrase:
    """One held-out sentence: its text, construction family, the meaning it says and the scene
    id of its target (None, and a meaning that resolves to nothing, for an absent expression);
    a negation's `excluded` ids (the objects its words rule out), a typo's `read_as` pairs
    (typed, meant)."""

    text: str
    family: str
    meaning: Meaning
    target_id: int | None
    excluded: tuple[int, ...] = ()
    read_as: tuple[tuple[str, str], ...] = ()


def _an(word: str) -> str:
    return f"an {word}" if word[0] in "aeiou" else f"a {word}"


def _plural(noun: str) -> str:
    return f"{noun}es" if noun.endswith(("s", "x", "sh", "ch")) else f"{noun}s"


def _colour(name: str, rng: random.Random) -> str:
    return rng.choice(("grey", "gray")) if name in ("gray", "grey") else name


def _noun(m: Meaning, rng: random.Random) -> str | None:
    """A head noun for the meaning's category (any name outside ours is used as it is)."""
    if m.category is None:
        return None
    return rng.choice(HEADS.get(m.category, (m.category,)))


def _adjectives(m: Meaning, rng: random.Random, colour: str | None = None) -> list[str]:
    """Size then colour as prenominal words; `colour` replaces the colour's plain word."""
    words = [rng.choice(SIZES[m.size])] if m.size in SIZES else []
    if m.color is not None:
        words.append(colour or _colour(m.color, rng))
    return words


def _nominal(m: Meaning, rng: random.Random, colour: str | None = None) -> str:
    """Adjectives and head, no determiner; "one" or a generic head when no category is said."""
    words = _adjectives(m, rng, colour)
    noun = _noun(m, rng)
    if noun is None:
        noun = rng.choice(("one", *GENERIC_HEADS)) if words else rng.choice(GENERIC_HEADS)
    return " ".join([*words, noun])


def _plural_nominal(m: Meaning, rng: random.Random) -> str:
    """The plural of the nominal ("red cups"; "ones" never: "things" when no category)."""
    words = _adjectives(m, rng)
    noun = _noun(m, rng) or rng.choice(GENERIC_HEADS)
    return " ".join([*words, _plural(noun)])


def _suffixed(colour: str, rng: random.Random) -> str:
    """A colour with "-ish" and "-colored" / "-coloured" together, or "-looking" / "-painted"
    ("reddish-coloured", "blue-looking")."""
    ish = ISH.get(colour, f"{colour}ish")
    forms = (f"{ish}-coloured", f"{ish} colored", f"{colour}-looking", f"{ish}-looking")
    return rng.choice((*forms, f"{colour}-painted"))


def _target(m: Meaning, rng: random.Random) -> str:
    """The target's noun phrase before a spatial part: "the", "that" or no determiner."""
    det = rng.choices(("the ", "that ", ""), weights=(7, 2, 1))[0]
    return det + _nominal(m, rng)


def _landmark(m: Meaning, rng: random.Random) -> str:
    if m.color is not None and rng.random() < 0.2:
        return "the " + _nominal(m, rng, _suffixed(m.color, rng))
    return rng.choice(("the ", "the ", "that ")) + _nominal(m, rng)


def _attributes(m: Meaning) -> Meaning:
    return Meaning(category=m.category, color=m.color, size=m.size)


# ---- appearance ------------------------------------------------------------------------------


def _plain(m: Meaning, rng: random.Random) -> str:
    """The control: the plainest forms, which the training generator says too."""
    n = _nominal(m, rng)
    return rng.choice((_an(n), n))


def _predicate(m: Meaning, rng: random.Random) -> str:
    head = _noun(m, rng) or rng.choice(("one", *GENERIC_HEADS))
    size = rng.choice(SIZES[m.size]) if m.size in SIZES else None
    if m.color is None:
        return f"the {head} {rng.choice(('that looks', 'whose size is', 'that seems'))} {size}"
    colour = _colour(m.color, rng)
    if size is not None and rng.random() < 0.5:
        return f"the {head} that's {size} and {colour}"
    head = f"{size} {head}" if size else head
    forms = (
        f"the {head} whose colour is {colour}", f"the {head} that looks {colour}",
        f"the {head} that has a {colour} colour", f"the {head} of a {colour} colour",
        f"the {head} painted {colour}",
    )  # fmt: skip
    return rng.choice(forms)


def _demonstrative(m: Meaning, rng: random.Random) -> str:
    n = _nominal(m, rng)
    forms = (f"that {n} right there", f"this {n} right here", f"that {n} just there",
             f"that one, the {n}", f"this very {n}")  # fmt: skip
    return rng.choice(forms)


def _suffix(m: Meaning, rng: random.Random) -> str:
    assert m.color is not None
    n = _nominal(m, rng, _suffixed(m.color, rng))
    return rng.choice((n, _an(n), f"the {n}"))


def _generic(m: Meaning, rng: random.Random) -> str:
    words = " ".join(_adjectives(m, rng))
    head = rng.choice(("one", *GENERIC_HEADS))
    if m.category is None:
        return rng.choice((f"something {words}", f"the only {words} {rng.choice(GENERIC_HEADS)}"))
    plural = _plural(_noun(m, rng) or "thing")
    return rng.choice(
        (f"the {words} {head} among the {plural}", f"of the {plural}, the {words} one",
         f"the {_noun(m, rng)}, the {words} one")
    )  # fmt: skip


def _paper_appearance(m: Meaning, rng: random.Random) -> str | None:
    """The paper's: "blue colored bottle", "a blue bottle on the table", "the blue bottle",
    "blue colored water bottle", "water bottle"."""
    if m.category is None:
        return None
    n = _nominal(m, rng)
    forms = [f"{_an(n)} on the table", f"the {n}"]
    if m.color is not None:
        forms.append(_nominal(m, rng, f"{_colour(m.color, rng)} colored"))
    elif m.size is None:
        forms.append(n)
    return rng.choice(forms)


# ---- spatial ---------------------------------------------------------------------------------


def _relation(m: Meaning, rng: random.Random) -> str:
    assert m.relation is not None and m.landmark is not None
    r = rng.choice(RELATION_WORDS[m.relation])
    np, lm = _target(m, rng), _landmark(m.landmark, rng)
    if rng.random() < 0.2:
        return f"{np} that you'll find {r} {lm}"
    return f"{np} {rng.choice(RELATION_LINKS)} {r} {lm}"


def _two_relations(m: Meaning, rng: random.Random) -> str:
    assert m.relation and m.relation2 and m.landmark and m.landmark2
    one = f"{rng.choice(RELATION_WORDS[m.relation])} {_landmark(m.landmark, rng)}"
    two = f"{rng.choice(RELATION_WORDS[m.relation2])} {_landmark(m.landmark2, rng)}"
    np = _target(m, rng)
    forms = (
        f"{np} {one} as well as {two}", f"{np} resting {one} and {two}",
        f"{np} {one} while also {two}", f"{np} which is {one} and which is also {two}",
    )  # fmt: skip
    return rng.choice(forms)


def _between(m: Meaning, rng: random.Random) -> str:
    assert m.landmark is not None and m.landmark2 is not None
    pair = [_landmark(m.landmark, rng), _landmark(m.landmark2, rng)]
    rng.shuffle(pair)
    np = _target(m, rng)
    a, b = pair
    if rng.random() < 0.25:
        return f"{np} with {a} on one side and {b} on the other"
    if rng.random() < 0.25:
        return f"{np} flanked by {a} and {b}"
    where = rng.choice(("sandwiched between", "halfway between", "resting between"))
    return f"{np} {where} {a} and {b}"


def _superlative(m: Meaning, rng: random.Random) -> str:
    assert m.extreme is not None
    form = rng.choice(SUPERLATIVES[m.extreme])
    return form.format(n=_nominal(m, rng), p=_plural_nominal(m, rng))


def _two_of_a_kind(m: Meaning, objects: list[Obj]) -> tuple[Obj, Obj] | None:
    """(target, other) of a comparative meaning in `objects`, or None when it does not hold."""
    ids = resolve(_attributes(m), objects)
    found = resolve(m, objects)
    if len(ids) != 2 or len(found) != 1:
        return None
    by_id = {o["id"]: o for o in objects}
    return by_id[found[0]], by_id[next(i for i in ids if i != found[0])]


def _comparative(m: Meaning, rng: random.Random, objects: list[Obj]) -> str:
    assert m.comparative is not None
    forms = list(COMPARATIVE_FORMS[m.comparative])
    pair = _two_of_a_kind(m, objects)
    if pair is not None and m.comparative in ("biggest", "smallest"):
        (target, other), bigger = pair, m.comparative == "biggest"
        tall = target["dims"][2] / other["dims"][2]
        wide = max(target["dims"][:2]) / max(other["dims"][:2])
        for ratio, more, less in ((tall, "taller", "shorter"), (wide, "wider", "narrower")):
            if bigger and ratio >= TALLER_RATIO:
                forms.append(f"the {more} {{n}}")
            elif not bigger and ratio <= 1.0 / TALLER_RATIO:
                forms.append(f"the {less} {{n}}")
    return rng.choice(forms).format(n=_nominal(m, rng), p=_plural_nominal(m, rng))


def _ordinal(m: Meaning, rng: random.Random) -> str:
    assert m.ordinal is not None and m.side is not None
    o = rng.choice((ORDINALS, NUMERALS))[m.ordinal]
    k = rng.choice((str(m.ordinal), NUMBERS[str(m.ordinal)]))
    return rng.choice(ORDINAL_FORMS).format(o=o, k=k, n=_nominal(m, rng), s=m.side)


def _speaker(m: Meaning, rng: random.Random) -> str:
    assert m.speaker_side is not None
    return rng.choice(SPEAKER_FORMS).format(n=_nominal(m, rng), s=m.speaker_side)


def _robot(m: Meaning, rng: random.Random) -> str:
    assert m.robot_side is not None
    return rng.choice(ROBOT_FORMS).format(n=_nominal(m, rng), s=m.robot_side)


def _paper_spatial(m: Meaning, rng: random.Random) -> str | None:
    """The paper's own spatial phrasings, where the meaning has one: "the water bottle next to
    the green glass", "the bottle behind the glass", "the first bottle from the left", "the
    second man on the left", "the leftmost blue bottle", "the blue bottle in the middle", "the
    orange cup at the back", "the larger bottle", "left bottle", "bottle on my left", "cup on the
    right", "bottle on your right", "the cup right of the green glass and left of the blue
    bottle"."""
    n, words = _nominal(m, rng), PAPER_RELATIONS
    if m.landmark2 is not None and m.relation2 is not None and m.relation != BETWEEN:
        assert m.relation is not None and m.landmark is not None
        return (
            f"the {n} {words[m.relation]} the {_nominal(m.landmark, rng)} and "
            f"{words[m.relation2]} the {_nominal(m.landmark2, rng)}"
        )
    if m.relation is not None and m.relation != BETWEEN and m.landmark is not None:
        return f"{rng.choice(('the ', ''))}{n} {words[m.relation]} the {_nominal(m.landmark, rng)}"
    if m.ordinal is not None:
        o = ORDINALS[m.ordinal]
        return rng.choice((f"the {o} {n} from the {m.side}", f"the {o} {n} on the {m.side}"))
    if m.extreme in PAPER_EXTREMES:
        return rng.choice(PAPER_EXTREMES[m.extreme]).format(n=n)
    if m.comparative in PAPER_COMPARATIVES:
        return rng.choice(PAPER_COMPARATIVES[m.comparative]).format(n=n)
    if m.speaker_side is not None:
        return rng.choice((f"{n} on my {m.speaker_side}", f"{n} on the {m.speaker_side}"))
    if m.robot_side is not None:
        return f"{n} on your {m.robot_side}"
    return None


# ---- families --------------------------------------------------------------------------------

Renderer = Callable[[Meaning, random.Random], str]


def _spatial_family(m: Meaning, objects: list[Obj]) -> tuple[str, Renderer] | None:
    """The family of the meaning's spatial part and its renderer; None for appearance only."""
    kind = m.kind
    if kind == "comparative":
        return "comparative", lambda m, rng: _comparative(m, rng, objects)
    table: dict[str, tuple[str, Renderer]] = {
        "relation": ("relation", _relation),
        "relations": ("two-relations", _two_relations),
        "between": ("between", _between),
        "image": ("superlative", _superlative),
        "ordinal": ("ordinal", _ordinal),
        "speaker": ("speaker-side", _speaker),
        "robot": ("robot-side", _robot),
    }
    return table.get(kind)


def _appearance_families(m: Meaning) -> list[tuple[str, Renderer]]:
    out: list[tuple[str, Renderer]] = [
        ("appearance-plain", _plain),
        ("demonstrative", _demonstrative),
    ]
    if m.color is not None or m.size in SIZES:
        out += [("appearance-predicate", _predicate), ("generic-head", _generic)]
    if m.color is not None:
        out.append(("colored-suffix", _suffix))
    return out


def asr_form(text: str) -> str:
    """What speech recognition prints: lower case, no punctuation, numbers as words."""
    text = text.lower()
    for n, numeral in NUMERALS.items():
        text = re.sub(rf"\b{numeral}\b", ORDINALS[n], text)
    text = re.sub(r"\b[1-5]\b", lambda hit: NUMBERS[hit.group()], text)
    text = re.sub(r"[^a-z' ]+", " ", text)
    return " ".join(text.split())


def polite(text: str, rng: random.Random) -> str:
    """A polite request for `text` ("could you find the red cup?", "the red cup, please")."""
    fronted = text.startswith(("of ", "beginning "))
    return rng.choice(POLITE_AROUND if fronted else POLITE + POLITE_AROUND).format(x=text)


def _typed(text: str, rng: random.Random) -> str:
    """As typed: now and then a capital and a full stop (a question mark after a question)."""
    if rng.random() >= 0.3:
        return text
    end = "" if text.endswith("?") else "."
    return text[0].upper() + text[1:] + end


def reword(m: Meaning, rng: random.Random, objects: list[Obj]) -> list[tuple[str, str]]:
    """(text, family) sentences for `m`, about the target it resolves to in `objects`: the
    family of its spatial part (or two appearance families), then one of the seed paper's
    phrasing, the speech recogniser's form and a polite request."""
    spatial = _spatial_family(m, objects)
    if spatial is not None:
        base = [spatial]
        paper = _paper_spatial(m, rng)
    else:
        base = rng.sample(_appearance_families(m), 2)
        paper = _paper_appearance(m, rng)
    out = [(family, render(m, rng)) for family, render in base]
    extras = ["asr-form", "polite"] + (["seed-paper"] if paper is not None else [])
    extra = rng.choice(extras)
    # The plain control is left bare: spoken or asked politely it would be a training form.
    family, render = rng.choice([b for b in base if b[0] != "appearance-plain"] or base)
    if extra == "seed-paper":
        assert paper is not None
        out.append(("seed-paper", paper))
    elif extra == "asr-form":
        out.append(("asr-form", render(m, rng)))
    else:
        out.append(("polite", polite(render(m, rng), rng)))
    return [(asr_form(t) if f == "asr-form" else _typed(t, rng), f) for f, t in out]
