"""Words that sound alike, judged on the scene: which object words the accents' rules confuse,
the judge's reading of a transcript, and the recogniser that make_recognizer gives applying it
to espeak-ng's Caribbean voice."""

from __future__ import annotations

import shutil

import pytest

from dialog.speech import SpeechConfig, make_recognizer, synthesize
from dialog.speech.scene_words import (
    SceneJudge,
    SceneJudged,
    confusable_nouns,
    dictionary_pronunciations,
)
from dialog.speech.sphinx import PocketSphinxRecognizer

needs_tts = pytest.mark.skipif(
    not (shutil.which("espeak-ng") and shutil.which("sox")), reason="needs espeak-ng and sox"
)


@pytest.fixture(scope="module")
def judge() -> SceneJudge:
    said = dictionary_pronunciations(["bowl", "ball", "bowls", "balls", "block", "cup", "plate"])
    return SceneJudge(confusable_nouns(lambda w: said.get(w, [])))


def test_bowl_and_ball_are_confused_by_the_goat_monophthong_alone() -> None:
    said = dictionary_pronunciations(["bowl", "ball", "bowls", "balls"])
    assert said["bowl"] == ["B OW L"] and said["ball"] == ["B AO L"]
    confused = confusable_nouns(lambda w: said.get(w, []))
    assert confused["bowl"] == {"ball"} and confused["balls"] == {"bowls"}
    assert confusable_nouns(lambda w: said.get(w, []), rules={}) == {}


def test_a_word_that_names_nothing_on_the_table_is_read_as_the_one_that_does(
    judge: SceneJudge,
) -> None:
    no_ball = (("bowl", "black"), ("cup", "red"))
    assert judge("pick up the black ball", no_ball) == "pick up the black bowl"
    assert judge("grab all the balls", no_ball) == "grab all the bowls"
    # The colour heard: a black ball and a white bowl, "the black bowl" is the ball.
    assert judge("pick up the black bowl", (("bowl", "white"), ("ball", "black"))) == (
        "pick up the black ball"
    )
    assert judge("pick up the black ball", ()) == "pick up the black ball"  # no scene: as heard


def test_both_on_the_table_a_place_to_put_into_is_the_container(judge: SceneJudge) -> None:
    both = (("bowl", "black"), ("ball", "black"))
    assert judge("put it in the black ball", both) == "put it in the black bowl"
    assert judge("pick up the ball and put it into the ball", both) == (
        "pick up the ball and put it into the bowl"
    )
    # A tie keeps what was heard: picking either is a command that makes sense.
    assert judge("pick up the black ball", both) == "pick up the black ball"
    assert judge("pick up the black bowl", both) == "pick up the black bowl"
    assert judge("put it on the black ball", both) == "put it on the black ball"


@needs_tts
def test_the_caribbean_bowl_heard_as_ball_is_the_bowl_on_the_table() -> None:
    # Speech bench seed 2's objects; en-029 says "bowl" [boːl], the decoder hears "ball".
    scene = (
        ("plate", "yellow"), ("plate", "yellow"), ("ball", "pink"), ("cup", "purple"),
        ("box", "pink"), ("cup", "purple"), ("bowl", "black"), ("box", "red"),
    )  # fmt: skip
    audio = synthesize("drop it in the black bowl", voice="en-029", rate=160)
    assert PocketSphinxRecognizer("commands", scene).transcribe(audio).text == (
        "drop it in the black ball"
    )
    rec = make_recognizer(SpeechConfig("pocketsphinx", scene=scene))
    assert isinstance(rec, SceneJudged) and rec.engine == "pocketsphinx"
    assert rec.transcribe(audio).text == "drop it in the black bowl"
    rec.set_scene((("ball", "black"), ("plate", "white")))  # now only a ball: no bowl to read
    assert rec.transcribe(audio).text != "drop it in the black bowl"
