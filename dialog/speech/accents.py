"""Pronunciations of other accents of English, made by rule from the dictionary's General American
ones (cmudict-en-us, ARPAbet without stress marks), for the words the command grammar uses.

    variants(("G", "R", "AE", "B"))  # {("G", "R", "AA", "B"): "England, Scotland, Caribbean",
                                     #  ("G", "R", "IH", "AH", "B"): "New York City"}

pocketsphinx's US acoustic model stays; a word may have several pronunciations in its dictionary
("black(2)"), and the grammar search takes whichever fits best. Each rule is a sound change a
phonetician states for a group of accents (Wells, Accents of English), applied to every word of
the grammar alike; each accent's rules are applied together, so a word gets one pronunciation per
accent at most (and none where the rules change nothing).

`bench --suite speech`, espeak-ng's voices of four accents saying the US/British row's commands
(scenes 0-5; without any / with the first rules (r, TRAP, LOT, New York's, TH) / with the
Caribbean's KIT, DRESS, FACE, STRUT and schwa too and bowl/ball judged on the scene,
`dialog.speech.scene_words`): en 21.2 / 2.2 / 1.1 %, en-us-nyc 10.6 / 10.3 / 5.5 %,
en-gb-scotland 23.8 / 7.3 / 2.9 %, en-029 59.7 / 50.2 / 3.3 % word error rate, yes/no answers
81.8-90.9 % / 100 % / 100 % in each; the US/British row 3.3 / 2.9 / 1.8 %. A word's new
pronunciations are every voice's to use (the decoder has one dictionary). These are synthetic
voices, not people.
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
    """NURSE as [əɪ] (traditional New York City, "thoid" for "third"), merged with CHOICE
    ("curl" as "coil"): ER before a consonant as OY ("first" as "foist"; AH IY before, which
    the voice's "first" was heard as "fourth" with, 4 of 72 commands)."""
    return tuple(
        "OY" if ph == "ER" and i + 1 < len(p) and p[i + 1] not in VOWELS else ph
        for i, ph in enumerate(p)
    )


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


# The consonants New York City's TRAP is tensed before (Labov's short-a split: voiced stops,
# front nasals, voiceless fricatives), not before voiceless stops ("black", "that" stay lax).
NYC_TENSERS = frozenset({"B", "D", "G", "M", "N", "F", "S", "TH"})


def raised_trap(p: Phones) -> Phones:
    """TRAP tensed to a centring [ɪə] before NYC_TENSERS (New York City, "grab" [gɹɪəb],
    "hand"): AE as IH AH there. With AE as EH everywhere, as before, the New York voice's "grab"
    was heard as "bring me" in 9 of the speech bench's 72 en-us-nyc commands (scenes 0-11)."""
    out: list[str] = []
    for i, ph in enumerate(p):
        tense = ph == "AE" and i + 1 < len(p) and p[i + 1] in NYC_TENSERS
        out += ["IH", "AH"] if tense else [ph]
    return tuple(out)


def _first_vowel(p: Phones) -> int | None:
    return next((i for i, ph in enumerate(p) if ph in VOWELS), None)


def tense_kit(p: Phones) -> Phones:
    """KIT as a tense [i] (the Caribbean: Jamaican and Trinidadian English's short /i/, which
    the model's IH, a lax [ɪ], is far from): IH as IY. The speech bench's en-029 commands
    (scenes 0-5), this rule added to the first ones alone: word error rate 50.2 -> 25.6 %."""
    return tuple("IY" if ph == "IH" else ph for ph in p)


def raised_dress(p: Phones) -> Phones:
    """DRESS raised to [e] (the Caribbean, where KIT has moved up to [i]): EH as IH, which KIT
    has left (`tense_kit` comes first). With General American's EH, the Caribbean voice's
    "left" was heard as "right" in 10 of the speech bench's 72 en-029 commands (scenes 0-11);
    with this rule their word error rate went 19.0 -> 6.2 % (scenes 0-5), 14.2 -> 6.8 % (6-11)."""
    return tuple("IH" if ph == "EH" else ph for ph in p)


def close_face(p: Phones) -> Phones:
    """FACE as a close monophthong [eː] (Scotland) or a rising [ie] (Jamaica) where General
    American glides [eɪ]: EY as IY, the model's nearest (the Caribbean and Scottish voices'
    "gray" was heard as "green" in 8 and 8 of the bench's 72 commands, scenes 0-11; with this
    rule en-029 6.2 -> 4.8 % and 6.8 -> 5.4 % on scenes 0-5 and 6-11)."""
    return tuple("IY" if ph == "EY" else ph for ph in p)


def back_strut(p: Phones) -> Phones:
    """STRUT backed and rounded towards [ɔ] (the Caribbean: "up" [ɔp], "one" [wɔn]): AH as AO
    in the word's first syllable where a consonant closes it. STRUT is a checked vowel that no
    word ends in, so the final AH of "the" and "a" (a schwa) is not taken for it; after r is
    dropped, NURSE's AH ("first" F AH S T) is backed with it."""
    i = _first_vowel(p)
    if i is not None and p[i] == "AH" and i + 1 < len(p) and p[i + 1] not in VOWELS:
        return (*p[:i], "AO", *p[i + 1 :])
    return p


def open_schwa(p: Phones) -> Phones:
    """Unstressed vowels as [a] (the Caribbean: "medium" [miːdiam], "carton" [kaːtan]): AH
    after the word's first syllable as AA (cmudict-en-us has no stress marks; a later AH is
    mostly a schwa)."""
    i = _first_vowel(p)
    return tuple("AA" if ph == "AH" and i is not None and j > i else ph for j, ph in enumerate(p))


def goat_monophthong(p: Phones) -> Phones:
    """GOAT as a monophthong [oː] (Scotland, the Caribbean), which the model's AO is as near as
    its OW: OW as AO. Not in ACCENT_RULES: it makes "bowl" "ball" (B AO L), and the decoder
    could not tell them apart (the speech bench's en-029 commands 19.0 -> 21.6 % word error
    rate); `dialog.speech.scene_words` uses it to know which words are confused, and judges
    them on the scene."""
    return tuple("AO" if ph == "OW" else ph for ph in p)


Rule = Callable[[Phones], Phones]
# The accents' rules, each group's applied together, in this order: LOT before TRAP and both
# before r is dropped, so that no rule changes what another made ("black" is not rounded to
# "block", START's AA before R is not taken for LOT's); the schwa opened before r is dropped and
# STRUT backed after it (NURSE's AH is backed with STRUT; a final ER is not opened to AA: with
# that too, the bench's en-029 commands went 19.0 -> 26.4 %);
# KIT, then DRESS into KIT's place, then FACE (none feeds another). Left out, as they changed
# none of the bench's en-029 results or made them worse: cluster reduction ("lef", "han"), FACE
# as EH, PRICE as AA IY (yes/no answers 100 -> 90.9 %). Scotland's FACE is the Caribbean's and
# adds no pronunciation of its own; its NURSE kept apart by spelling (ER as IH R, "first")
# gained nothing, nor did its FOOT-GOOSE merger (UH as UW); they are left out (fewer
# pronunciations, a smaller search).
ACCENT_RULES: dict[str, tuple[Rule, ...]] = {
    "England": (rounded_lot, open_trap, non_rhotic),
    "Scotland": (rounded_lot, open_trap, close_face),
    "Caribbean": (
        rounded_lot,
        open_trap,
        full_final_l,
        open_schwa,
        non_rhotic,
        back_strut,
        th_stopping,
        tense_kit,
        raised_dress,
        close_face,
    ),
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
