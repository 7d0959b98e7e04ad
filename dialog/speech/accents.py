"""Pronunciations of other accents of English, made by rule from the dictionary's General American
ones (cmudict-en-us, ARPAbet without stress marks), for the words the command grammar uses.

    variants(("B", "L", "AE", "K"))  # {("B", "L", "AA", "K"): "England, Scotland, Caribbean",
                                     #  ("B", "L", "EH", "K"): "New York City"}

pocketsphinx's US acoustic model stays; a word may have several pronunciations in its dictionary
("black(2)"), and the grammar search takes whichever fits best. Each rule is a sound change a
phonetician states for a group of accents (Wells, Accents of English), applied to every word of
the grammar alike; each accent's rules are applied together, so a word gets one pronunciation per
accent at most (and none where the rules change nothing).

`bench --suite speech`, espeak-ng's voices of four accents saying the US/British row's commands
(scenes 0-5; without / with these pronunciations): en 21.2 / 2.2 %, en-us-nyc 10.6 / 10.3 %,
en-gb-scotland 23.8 / 7.3 %, en-029 59.7 / 50.2 % word error rate, yes/no answers 81.8-90.9 % /
100 % in each. These are synthetic voices, not people.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping

Phones = tuple[str, ...]

VOWELS = frozenset(
    ("AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH", "UW")
)


def non_rhotic(p: Phones) -> Phones:
    """r only before a vowel (England, New York City, the Caribbean): R after a vowel and not
    before one is dropped, and the r-coloured NURSE vowel ER before a consonant loses its colour
    (AH: "first" F AH S T). A word-final ER (lettER) keeps the model's ER: with AH there too, the
    short words it made ("other" AH DH AH) were heard between "the" and a noun in US voices (the
    speech bench's US/British word error rate 3.3 % became 6.6 %)."""
    out: list[str] = []
    for i, ph in enumerate(p):
        after = p[i + 1] if i + 1 < len(p) else None
        if ph == "R" and out and out[-1] in VOWELS and after not in VOWELS:
            continue
        out.append(ph)
    return tuple(
        "AH" if ph == "ER" and i + 1 < len(out) and out[i + 1] not in VOWELS else ph
        for i, ph in enumerate(out)
    )


def curl_coil(p: Phones) -> Phones:
    """NURSE as [əɪ] (traditional New York City, "thoid" for "third"): ER before a consonant as
    AH IY."""
    out: list[str] = []
    for i, ph in enumerate(p):
        if ph == "ER" and i + 1 < len(p) and p[i + 1] not in VOWELS:
            out += ["AH", "IY"]
        else:
            out.append(ph)
    return tuple(out)


def full_final_l(p: Phones) -> Phones:
    """The vowel of a final -le / -el not reduced, [ɛl] (the Caribbean: "bottle" [bɒtɛl]): a
    word-final AH L as EH L."""
    if len(p) >= 3 and p[-2:] == ("AH", "L"):
        return (*p[:-2], "EH", "L")
    return p


def open_trap(p: Phones) -> Phones:
    """TRAP as open front [a] (northern England, Scotland, the Caribbean): AE, General American's
    raised [æ], is nearer the model's AA."""
    return tuple("AA" if ph == "AE" else ph for ph in p)


def rounded_lot(p: Phones) -> Phones:
    """LOT rounded, [ɒ] (Britain, Scotland, the Caribbean): General American's unrounded AA not
    before R (START keeps its [ɑː]) is nearer the model's AO."""
    return tuple(
        "AO" if ph == "AA" and (i + 1 == len(p) or p[i + 1] != "R") else ph
        for i, ph in enumerate(p)
    )


def th_stopping(p: Phones) -> Phones:
    """TH-stopping (the Caribbean, parts of New York): the dental fricatives as stops, TH as T,
    DH as D."""
    return tuple({"TH": "T", "DH": "D"}.get(ph, ph) for ph in p)


def raised_trap(p: Phones) -> Phones:
    """TRAP raised and tensed, [ɛə] (New York City): AE as EH."""
    return tuple("EH" if ph == "AE" else ph for ph in p)


Rule = Callable[[Phones], Phones]
# The accents' rules, each group's applied together, in this order: LOT before TRAP and both
# before r is dropped, so that no rule changes what another made ("black" is not rounded to
# "block", START's AA before R is not taken for LOT's). Scotland's FACE and GOAT monophthongs
# (EY as EH) and its FOOT-GOOSE merger (UH as UW) changed none of the speech bench's results and
# are left out (fewer pronunciations, a smaller search).
ACCENT_RULES: dict[str, tuple[Rule, ...]] = {
    "England": (rounded_lot, open_trap, non_rhotic),
    "Scotland": (rounded_lot, open_trap),
    "Caribbean": (rounded_lot, open_trap, full_final_l, non_rhotic, th_stopping),
    "New York City": (raised_trap, curl_coil, non_rhotic),
}


def variants(
    phones: Iterable[str], rules: Mapping[str, tuple[Rule, ...]] = ACCENT_RULES
) -> dict[Phones, str]:
    """The pronunciations the accents' rules make of `phones` that differ from it, each with
    the accents that say it so."""
    base = tuple(phones)
    out: dict[Phones, list[str]] = {}
    for accent, group in rules.items():
        p = base
        for rule in group:
            p = rule(p)
        if p != base:
            out.setdefault(p, []).append(accent)
    return {p: ", ".join(names) for p, names in out.items()}
