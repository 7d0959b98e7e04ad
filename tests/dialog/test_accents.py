"""The accents' pronunciations: each rule on ARPAbet phones, and the grammar's words given them
in pocketsphinx's dictionary."""

from __future__ import annotations

from dialog.speech.accents import (
    ACCENT_RULES,
    non_rhotic,
    open_trap,
    rounded_lot,
    th_stopping,
    variants,
)
from dialog.speech.sphinx import PocketSphinxRecognizer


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
    assert variants(phones("P IH K")) == {}  # "pick": no rule changes it
    assert set(ACCENT_RULES) >= {"England", "Scotland", "Caribbean", "New York City"}


def test_the_grammars_words_have_their_accents_pronunciations() -> None:
    rec = PocketSphinxRecognizer("commands", (("bowl", "black"),))
    assert "L AA JH" in rec.pronunciations("large")  # non-rhotic
    assert "D AH" in rec.pronunciations("the")  # TH-stopping
    assert rec.pronunciations("large")[0] == "L AA R JH"  # the dictionary's own first
    plain = PocketSphinxRecognizer("commands", (("bowl", "black"),), accents={})
    assert plain.pronunciations("large") == ["L AA R JH"]
