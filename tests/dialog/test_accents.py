"""The accents' pronunciations: each rule on ARPAbet phones, the grammar's words given them
in pocketsphinx's dictionary, and espeak-ng's Caribbean voice heard with them."""

from __future__ import annotations

import shutil

import pytest

from dialog.speech import SpeechConfig, make_recognizer, synthesize
from dialog.speech.accents import (
    ACCENT_RULES,
    back_strut,
    close_face,
    curl_coil,
    full_final_l,
    goat_monophthong,
    non_rhotic,
    open_schwa,
    open_trap,
    raised_dress,
    raised_trap,
    rounded_lot,
    tense_kit,
    th_stopping,
    variants,
)
from dialog.speech.sphinx import PocketSphinxRecognizer

needs_tts = pytest.mark.skipif(
    not (shutil.which("espeak-ng") and shutil.which("sox")), reason="needs espeak-ng and sox"
)


def phones(text: str) -> tuple[str, ...]:
    return tuple(text.split())


def test_non_rhotic_drops_r_after_a_vowel_but_keeps_it_before_one() -> None:
    assert non_rhotic(phones("L AA R JH")) == phones("L AA JH")  # large
    assert non_rhotic(phones("F ER S T")) == phones("F AH S T")  # first
    assert non_rhotic(phones("AO R AH N JH")) == phones("AO R AH N JH")  # orange: r before a vowel
    assert non_rhotic(phones("R EH D")) == phones("R EH D")  # red: r begins the word
    assert non_rhotic(phones("AH DH ER")) == phones("AH DH ER")  # other: a final ER is kept


def test_the_vowel_rules_and_th_stopping() -> None:
    assert open_trap(phones("B L AE K")) == phones("B L AA K")  # black
    assert rounded_lot(phones("B L AA K")) == phones("B L AO K")  # block
    assert rounded_lot(phones("L AA R JH")) == phones("L AA R JH")  # START is not LOT
    assert th_stopping(phones("DH AH")) == phones("D AH") and th_stopping(
        phones("TH R IY")
    ) == phones("T R IY")


def test_an_accents_rules_apply_together_and_feed_none_of_each_other() -> None:
    # "black": TRAP opened to AA is not then rounded to "block"'s AO.
    assert phones("B L AO K") not in variants(phones("B L AE K"))
    assert phones("B L AA K") in variants(phones("B L AE K"))
    # England: LOT rounded and r dropped together; START's vowel kept.
    made = variants(phones("L AA R JH"))
    assert phones("L AA JH") in made and "England" in made[phones("L AA JH")]
    assert variants(phones("P IH K")) == {phones("P IY K"): "Caribbean"}  # only KIT tensed
    assert variants(phones("G R IY N")) == {}  # "green": no rule changes it
    assert set(ACCENT_RULES) >= {"England", "Scotland", "Caribbean", "New York City"}


def test_the_grammars_words_have_their_accents_pronunciations() -> None:
    rec = PocketSphinxRecognizer("commands", (("bowl", "black"),))
    assert "L AA JH" in rec.pronunciations("large")  # non-rhotic
    assert "D AH" in rec.pronunciations("the")  # TH-stopping
    assert rec.pronunciations("large")[0] == "L AA R JH"  # the dictionary's own first
    plain = PocketSphinxRecognizer("commands", (("bowl", "black"),), accents={})
    assert plain.pronunciations("large") == ["L AA R JH"]


def test_the_caribbean_vowels_kit_strut_and_the_unstressed_schwa() -> None:
    assert tense_kit(phones("P IH K")) == phones("P IY K")  # pick [piːk]
    assert back_strut(phones("AH P")) == phones("AO P")  # up [ɔp]
    assert back_strut(phones("W AH N")) == phones("W AO N")  # one
    assert back_strut(phones("DH AH")) == phones("DH AH")  # the: a schwa, no consonant after it
    assert back_strut(phones("M IY D IY AH M")) == phones("M IY D IY AH M")  # not 1st syllable
    assert open_schwa(phones("M IY D IY AH M")) == phones("M IY D IY AA M")  # medium [miːdiam]
    assert open_schwa(phones("K AH P")) == phones("K AH P")  # cup: the first syllable's AH stays
    # The front vowels each a step up: DRESS into KIT's old place, FACE to FLEECE's.
    assert raised_dress(phones("L EH F T")) == phones("L IH F T")  # left [left]
    assert close_face(phones("G R EY")) == phones("G R IY")  # gray [greː]
    assert variants(phones("IH T"))[phones("IY T")] == "Caribbean"  # KIT not lowered back
    assert variants(phones("R EH D"))[phones("R IH D")] == "Caribbean"  # nor DRESS raised twice
    assert goat_monophthong(phones("B OW L")) == phones("B AO L")  # bowl as ball: not a rule
    assert goat_monophthong not in {r for group in ACCENT_RULES.values() for r in group}
    caribbean = {p for p, names in variants(phones("F ER S T")).items() if "Caribbean" in names}
    assert caribbean == {phones("F AO S T")}  # r dropped, then NURSE's AH backed with STRUT


# espeak-ng's Caribbean voice (en-029) at the speech bench's rates, in the bench's scenes (seeds 0,
# 1 and 3's objects): none heard right by a fresh decoder with the dictionary's words and the
# first accent rules (no KIT, STRUT, DRESS, FACE or schwa of the Caribbean's), each word for word
# now.
SEED_0 = (
    ("plate", "pink"), ("bottle", "gray"), ("bowl", "red"), ("ball", "blue"), ("bowl", "gray"),
    ("bowl", "black"), ("ball", "purple"), ("bottle", "white"),
)  # fmt: skip
SEED_1 = (
    ("bowl", "purple"), ("block", "yellow"), ("bowl", "white"), ("bottle", "red"),
    ("bottle", "purple"), ("bottle", "blue"), ("can", "red"), ("box", "pink"),
)  # fmt: skip
SEED_3 = (
    ("plate", "red"), ("bottle", "yellow"), ("box", "purple"), ("ball", "gray"),
    ("bottle", "blue"), ("ball", "purple"), ("box", "yellow"), ("plate", "green"),
)  # fmt: skip
CARIBBEAN = (
    ("pick the yellow block up", 140, SEED_1),  # before: "take the little black block"
    ("put it on the pink plate", 140, SEED_0),  # before: nothing
    ("pick the yellow bottle on your left up", 180, SEED_3),  # before: nothing
)


@needs_tts
def test_the_caribbean_voice_is_heard_with_its_vowels() -> None:
    before = {
        **ACCENT_RULES,
        "Caribbean": (rounded_lot, open_trap, full_final_l, non_rhotic, th_stopping),
    }
    for text, rate, scene in CARIBBEAN:
        audio = synthesize(text, voice="en-029", rate=rate)
        plain = PocketSphinxRecognizer("commands", scene, accents=before)
        assert plain.transcribe(audio).text != text
        rec = make_recognizer(SpeechConfig("pocketsphinx", scene=scene))
        assert rec.transcribe(audio).text == text


def test_new_york_tenses_trap_before_its_consonants_and_merges_curl_with_coil() -> None:
    assert raised_trap(phones("G R AE B")) == phones("G R IH AH B")  # grab: a voiced stop
    assert raised_trap(phones("HH AE N D")) == phones("HH IH AH N D")  # hand: a nasal
    assert raised_trap(phones("B L AE K")) == phones("B L AE K")  # black: a voiceless stop, lax
    assert raised_trap(phones("DH AE T")) == phones("DH AE T")  # that
    assert curl_coil(phones("F ER S T")) == phones("F OY S T")  # first as "foist"
    assert curl_coil(phones("AH DH ER")) == phones("AH DH ER")  # other: a final ER is kept
