"""Speech without a microphone: espeak-ng speaks at test time, sox converts, the real engines
decode. The vosk engine is tested for discovery and errors (no vosk model can be had here)."""

from __future__ import annotations

import json
import shutil
import subprocess
import time
import wave
from collections import Counter
from pathlib import Path

import jiwer
import numpy as np
import pytest
from pocketsphinx import Decoder

from app.bench.speech import bench_speech, format_report
from app.cli import main
from dialog.speech import (
    COMBINED_FORMS,
    CONTROL,
    CORRECTIONS,
    NO,
    PICK_FORMS,
    PLACE_FORMS,
    VOSK_MODEL_DIRS,
    YES,
    PushToTalk,
    SpeechConfig,
    SpeechError,
    build_grammar,
    find_vosk_model,
    load_wav,
    make_recognizer,
    save_wav,
    speak,
    synthesize,
    to_pcm16,
)
from dialog.speech.audio import KEEP_SILENCE_S, LEAD_S, even_silence, trim_silence
from dialog.speech.grammar import (
    FIRST_NAMES,
    NAME_FORMS,
    PUT_BACK,
    QUESTIONS,
    SCENE_BOOST,
    SET_CORRECTIONS,
    SET_FORMS,
    is_command,
    model_vocabulary,
    plural,
    reply_grammar,
)
from dialog.speech.sphinx import PocketSphinxRecognizer
from dialog.speech.vosk_engine import VoskRecognizer

needs_tts = pytest.mark.skipif(
    not (shutil.which("espeak-ng") and shutil.which("sox")), reason="needs espeak-ng and sox"
)
SCENE = (("cup", "red"), ("bowl", "blue"), ("box", "green"), ("mug", "yellow"))
# (text, espeak-ng voice, rate in words a minute)
SPOKEN_COMMANDS = (
    ("pick up the red cup", "en-us", 150),
    ("put it in the blue bowl", "en-gb-x-rp", 170),
    ("grab the yellow mug next to the green box", "en-us+m3", 160),
    ("can you pick up the red cup on the left", "en-us+f3", 140),
    ("pick up the red cup and put it in the blue bowl", "en-us", 190),
)
# Issue 31's forms: a set, a taught name, put it back, questions about the table.
SPOKEN_BEYOND = (
    ("put all the red cups in the blue bowl", "en-us", 150),
    ("this is my mug", "en-us", 150),
    ("what do you see", "en-gb-x-rp", 160),
    ("how many cups are there", "en-us+m3", 150),
    ("where is the green box", "en-us+f3", 150),
    ("put it back where it was", "en-us", 160),
)


@pytest.fixture(autouse=True)
def _no_spoken_replies(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("REFGROUND_SPEAK", "0")


@pytest.fixture(scope="module")
def sphinx() -> PocketSphinxRecognizer:
    return PocketSphinxRecognizer("commands", SCENE)


def espeak_wav(tmp_path: Path, text: str, voice: str, rate: int, *sox_args: str) -> Path:
    """espeak-ng's WAV of `text`, converted by sox with `sox_args` (16 kHz mono by default)."""
    raw, out = tmp_path / "raw.wav", tmp_path / "speech.wav"
    subprocess.run(["espeak-ng", "-v", voice, "-s", str(rate), "-w", raw, text], check=True)
    args = sox_args or ("-r", "16000", "-c", "1", "-b", "16")
    subprocess.run(["sox", "-q", "-V1", "-D", raw, *args, out], check=True)  # -D: no dither
    return out


# --- grammar ------------------------------------------------------------------------------------


def test_grammar_accepts_every_command_form_answer_and_correction() -> None:
    g = build_grammar()
    x, y = "the small red cup left of the blue bowl", "the second plate from the right"
    for form in (*PICK_FORMS, *PLACE_FORMS, *COMBINED_FORMS):
        assert g.accepts(form.format(x=x, y=y)), form
    for text in (*YES, *NO, *CONTROL, *CORRECTIONS):
        assert g.accepts(text), text
    for x in (
        "the leftmost bottle", "the cup between the mug and the red bowl", "the ball on my left",
        "the fifth block from the left", "the biggest gray box on your right hand side",
        "the glass closest to me", "the tin which is behind the green package",
    ):  # fmt: skip
        assert g.accepts(f"pick up {x}"), x
    assert not g.accepts("pick up the")
    assert not g.accepts("launch the rocket")


def test_grammar_accepts_sets_names_put_back_and_questions() -> None:
    g = build_grammar()
    for form in SET_FORMS:
        text = form.format(xs="small red blocks", x="green ball", y="the blue bowl")
        assert g.accepts(text) and is_command(g, text), text
    plurals = (("cup", "cups"), ("glass", "glasses"), ("box", "boxes"), ("dish", "dishes"),
               ("coffee mug", "coffee mugs"), ("ball", "balls"))  # fmt: skip
    for noun, many in plurals:
        assert plural(noun) == many
        assert g.accepts(f"pick up all the {many}") and g.accepts(f"how many {many} are there")
    for text in (
        *NAME_FORMS, *PUT_BACK, *QUESTIONS, "pick up all the cups", "pick up both cups",
        "put every ball in the bowl", "put them on the plate",
        "put all the cans on the plate one by one", "pick up all the cups and put them in the bowl",
        "the red cup is not anna's", "call it tom's bowl", "put my mug back",
        "where is anna's cup", "put my mug on the plate",
    ):  # fmt: skip
        assert g.accepts(text) and is_command(g, text), text
    for name in FIRST_NAMES:
        assert g.accepts(f"this is {name}'s cup") and g.accepts(f"pick up {name}'s cup"), name
    replies = reply_grammar(g)
    assert replies is not None
    for text in SET_CORRECTIONS:
        assert replies.accepts(text) and not is_command(g, text), text
    assert g.accepts("pick up the red cup on my left")  # "my" stays spatial there too
    for text in ("this is my", "how many are there", "pick up all the", "put it back where"):
        assert not g.accepts(text), text


def test_grammar_holds_the_object_words_of_the_grounding_vocabulary() -> None:
    g = build_grammar()
    vocab = {w for w in model_vocabulary() if w.isalpha()}
    object_words = {
        "cup", "glass", "mug", "bottle", "can", "tin", "bowl", "box", "package", "plate", "dish",
        "block", "cube", "ball", "red", "gray", "leftmost",
    }  # fmt: skip
    assert object_words & vocab <= g.words()
    # The rest is spoken as a homophone (grey: gray) or is no object word ("um", "table").
    assert vocab - g.words() <= {"grey", "centre", "greyish", *g.unplaced}
    assert {"grey", "centre"} & g.words() == set()


def test_new_colour_words_of_the_vocabulary_join_the_colours() -> None:
    g = build_grammar(vocabulary=[*model_vocabulary(), "brownish", "zebra"])
    assert g.accepts("pick up the brownish cup")
    assert "zebra" in g.unplaced and not g.accepts("pick up the zebra cup")
    assert not build_grammar(vocabulary=["cup"]).accepts("pick up the brownish cup")


def test_words_the_engine_cannot_say_are_taken_out_with_their_phrases() -> None:
    decoder = Decoder(lm=None, loglevel="FATAL")  # cmudict lacks "leftmost"

    def can_say(word: str) -> bool:
        return word not in {"between", "please"} and decoder.lookup_word(word) is not None

    g = build_grammar(can_say=can_say)
    assert {"between", "leftmost", "please"} <= set(g.unsayable)
    assert g.accepts("hand me the red cup") and g.accepts("pick up the cup near the mug")
    assert not g.accepts("pick up the leftmost cup") and not g.accepts("please hand me the cup")
    assert not g.accepts("take the cup between the mug and the box")
    decoder.add_jsgf_string("pruned", g.jsgf())  # valid JSGF of words the decoder knows
    with pytest.raises(SpeechError, match="lacks every command word"):
        build_grammar(can_say=lambda w: False)


def test_scene_objects_weigh_more_in_the_jsgf() -> None:
    plain, weighted = build_grammar().jsgf(), build_grammar(scene=SCENE).jsgf()
    w = f"/{SCENE_BOOST:g}/"
    assert f"{w} cup" in weighted and f"{w} red" in weighted and "/1/ bottle" in weighted
    reddish = build_grammar(vocabulary=["reddish"], scene=SCENE).jsgf()
    assert f"{w} reddish" in reddish  # a colour-family word weighs as its colour
    assert w not in plain
    assert len(weighted) < 8000  # compact: decoding speed depends on it


def test_vosk_phrases_use_every_word_and_favour_the_scene() -> None:
    g = build_grammar(scene=(("cup", "red"),))
    phrases = g.phrases()
    assert phrases[-1] == "[unk]" and all(g.accepts(p) for p in phrases[:-1])
    assert {w for p in phrases[:-1] for w in p.split()} == g.words()
    count = Counter(w for p in phrases for w in p.split())
    assert count["cup"] > 1.3 * count["bottle"] and count["red"] > 1.3 * count["blue"]


# --- audio --------------------------------------------------------------------------------------


def test_to_pcm16_converts_floats_stereo_and_rates() -> None:
    t = np.arange(44100) / 44100
    stereo = np.stack([np.sin(2 * np.pi * 440 * t)] * 2, axis=1).astype(np.float32) * 0.5
    out = to_pcm16(stereo, 44100)
    assert out.dtype == np.int16 and out.shape == (16000,)
    assert 15000 < np.abs(out).max() < 17000
    assert np.array_equal(to_pcm16(np.array([0, 1000, -1000], np.int16)), [0, 1000, -1000])
    with pytest.raises(SpeechError):
        to_pcm16(np.zeros((2, 2, 2)))


def test_load_wav_rejects_missing_and_broken_files(tmp_path: Path) -> None:
    with pytest.raises(SpeechError, match="does not exist"):
        load_wav(tmp_path / "none.wav")
    (tmp_path / "text.wav").write_text("not audio")
    with pytest.raises(SpeechError, match="not a readable WAV"):
        load_wav(tmp_path / "text.wav")
    save_wav(tmp_path / "empty.wav", np.zeros(0, np.int16))
    with pytest.raises(SpeechError, match="no audio"):
        load_wav(tmp_path / "empty.wav")


# --- pocketsphinx on espeak-ng speech -------------------------------------------------------------


@needs_tts
def test_pocketsphinx_transcribes_commands_in_several_voices(
    sphinx: PocketSphinxRecognizer,
) -> None:
    heard = []
    for text, voice, rate in SPOKEN_COMMANDS:
        t = sphinx.transcribe(synthesize(text, voice, rate))
        heard.append(t.text)
        assert t.engine == "pocketsphinx" and t.grammar == "commands"
        assert t.decode_ms / 1000 < t.audio_s  # faster than real time even on busy cores
    assert jiwer.wer([text for text, _, _ in SPOKEN_COMMANDS], heard) <= 0.1, heard


@needs_tts
def test_pocketsphinx_hears_sets_names_put_back_and_questions() -> None:
    sphinx = PocketSphinxRecognizer("commands", SCENE)  # its own: no earlier utterance's state
    heard = [
        sphinx.transcribe(synthesize(text, voice, rate)).text for text, voice, rate in SPOKEN_BEYOND
    ]
    assert heard == [text for text, _, _ in SPOKEN_BEYOND]


@needs_tts
def test_a_file_is_decoded_with_the_silence_a_recording_keeps(
    sphinx: PocketSphinxRecognizer, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Whatever the silence around the words (espeak-ng's WAV begins 30 ms before them; a
    # recording 0.3 s or more; a file may hold seconds), the decoder gets the words from LEAD_S
    # before their first millisecond to KEEP_SILENCE_S after them: the same samples either way.
    words = synthesize("pick up the red cup", "en-us", 150)
    long = np.concatenate([np.zeros(33 * 480, np.int16), words, np.zeros(40 * 480, np.int16)])
    seen: list[np.ndarray] = []
    decode = sphinx._decode_command

    def watched(pcm: np.ndarray) -> str:
        seen.append(pcm)
        return decode(pcm)

    monkeypatch.setattr(sphinx, "_decode_command", watched)
    given = (long, words, trim_silence(long, 0.6))
    heard = [sphinx.transcribe(audio).text for audio in given]
    assert heard == ["pick up the red cup"] * len(given)
    assert all(np.array_equal(seen[0], other) for other in seen[1:])
    assert sphinx.transcribe(long).audio_s == round(len(long) / 16000, 3)  # as it was given
    voiced = trim_silence(words, 0.0)
    assert len(even_silence(words)) == len(voiced) + round((LEAD_S + KEEP_SILENCE_S) * 16000)


@needs_tts
def test_what_is_decoded_does_not_turn_on_where_the_recording_began() -> None:
    # A microphone recording begins anywhere: 7, 17 or 27 ms more silence before the same words
    # (not whole 30 ms frames) leaves the samples decoded as they were, to the millisecond.
    words = synthesize("pick the yellow block up", "en-us", 160)
    shifted = [
        even_silence(np.concatenate([np.zeros(16 * ms, np.int16), words])) for ms in (0, 7, 17, 27)
    ]
    assert all(np.array_equal(shifted[0], other) for other in shifted[1:])
    first = trim_silence(shifted[0], 0.0)
    assert np.array_equal(shifted[0][round(LEAD_S * 16000) :][: len(first)], first)


@needs_tts
def test_pocketsphinx_tells_yes_from_no(sphinx: PocketSphinxRecognizer) -> None:
    for text, voice, rate in (("yes", "en-us", 150), ("no", "en-gb-x-rp", 180),
                              ("yeah", "en", 160), ("nope", "en-us", 170)):  # fmt: skip
        heard = sphinx.transcribe(synthesize(text, voice, rate)).text
        assert (heard in YES) == (text in YES) and (heard in NO) == (text in NO), (text, heard)


@needs_tts
def test_a_3_second_command_decodes_in_well_under_a_second_of_cpu(
    sphinx: PocketSphinxRecognizer,
) -> None:
    text = "pick up the small red cup on the left and put it in the blue bowl"
    audio = synthesize(text, "en-us", 210)
    cpu = []
    for _ in range(3):  # the least of three: the decoder's own cost, less the shared cores' noise
        start = time.thread_time()
        heard = sphinx.transcribe(audio).text
        cpu.append(time.thread_time() - start)
        assert heard == text
    assert 2.5 < len(audio) / 16000 < 3.5
    assert min(cpu) < 1.0  # the bench's floor is 0.5 s; twice that here, for busy shared cores


@needs_tts
def test_an_open_question_hears_an_answer_the_command_grammar_misses() -> None:
    # espeak-ng's "en" voice: the command grammar hears nothing in this "exactly", the replies
    # hear it; a new command said while the question is open is still heard whole. A decoder of
    # its own: what it heard before moves its noise estimate (after this module's earlier
    # utterances, the command grammar of issue 31 heard "exactly" too). Without the accents'
    # pronunciations: with them, the command grammar hears this "exactly" too (its TRAP vowel as
    # AA, the British [a]).
    # Each hearing of "exactly" on a decoder of its own, none heard before it.
    exactly = synthesize("exactly", "en", 150)
    assert PocketSphinxRecognizer("commands", SCENE, accents={}).transcribe(exactly).text == ""
    assert PocketSphinxRecognizer("commands", SCENE).transcribe(exactly).text == "exactly"
    sphinx = PocketSphinxRecognizer("commands", SCENE, accents={})
    assert sphinx.transcribe(exactly, reply=True).text == "exactly"
    command = "pick up the red cup and put it in the blue bowl"
    assert sphinx.transcribe(synthesize(command, "en-us", 160), reply=True).text == command


@needs_tts
def test_an_open_question_checks_a_short_command_against_the_replies() -> None:
    # espeak-ng's New York "exactly" at 140 words a minute is heard by the command grammar as
    # the command "undo that"; with a question pending, a command of two words or fewer is
    # decoded again by the replies' grammar, which hears the answer. Fresh decoders each time.
    exactly = synthesize("exactly", "en-us-nyc", 140)
    assert PocketSphinxRecognizer("commands", ()).transcribe(exactly).text == "undo that"
    heard = PocketSphinxRecognizer("commands", ()).transcribe(exactly, reply=True).text
    assert heard == "exactly"


def test_the_grammar_of_replies_takes_answers_corrections_and_control_not_commands() -> None:
    grammar = build_grammar()
    replies = reply_grammar(grammar)
    assert replies is not None
    for text in ("yes", "nope", "no the red cup", "the other one", "cancel"):
        assert replies.accepts(text) and not is_command(grammar, text), text
    assert not replies.accepts("pick up the red cup") and is_command(grammar, "pick up the red cup")


@needs_tts
def test_the_speech_bench_reports_its_three_floors() -> None:
    report = bench_speech(
        seeds=(0,), per_scene=3, voices=("en-us",), answer_rates=1, accents=("en-029",)
    )
    assert len(report.commands) == 3 and len(report.answers) == len(YES) + len(NO)
    assert report.wer <= 0.2 and report.yes_no_rate >= 0.9
    text = format_report(report, verbose=False)
    assert "word error rate" in text and "yes/no answers" in text and "3 s utterance" in text
    # The accent's row: the same commands at the same rates in its voice, every answer.
    (row,) = report.accents
    assert row.voices == ("en-029",) and {u.voice for u in row.commands + row.answers} == {"en-029"}
    assert [(u.spoken, u.rate) for u in row.commands] == [
        (u.spoken, u.rate) for u in report.commands
    ]
    assert len(row.answers) == len(YES) + len(NO) and 0.0 <= row.wer <= 1.0
    assert "accent         en-029: word error rate" in text and "accents together" in text


@needs_tts
def test_free_dictation_uses_the_language_model() -> None:
    rec = PocketSphinxRecognizer("free")
    t = rec.transcribe(synthesize("the weather is nice today", "en-us", 150))
    assert t.grammar == "free" and t.text  # open dictation hears something, in no grammar
    assert rec.command_grammar is None


def test_silence_and_steady_noise_are_heard_as_nothing(sphinx: PocketSphinxRecognizer) -> None:
    hiss = np.random.default_rng(0).normal(0, 0.05, 16000).astype(np.float32)  # -26 dBFS
    for audio in (np.zeros(16000, np.float32), hiss, np.zeros(0, np.int16)):
        assert sphinx.transcribe(audio).text == ""


# --- refground transcribe -------------------------------------------------------------------------


@needs_tts
def test_transcribe_converts_a_44k_stereo_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    wav = espeak_wav(tmp_path, "put it in the blue bowl", "en-us", 160, "-r", "44100", "-c", "2")
    with wave.open(str(wav)) as w:
        assert (w.getframerate(), w.getnchannels()) == (44100, 2)
    assert main(["transcribe", str(wav), "--asr", "pocketsphinx", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"text", "engine", "grammar", "audio_s", "decode_ms"}
    assert out["text"] == "put it in the blue bowl"
    assert out["engine"] == "pocketsphinx" and out["grammar"] == "commands"
    assert abs(out["audio_s"] - 1.5) < 1.0


@needs_tts
def test_transcribe_weights_a_seeded_scene(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    wav = espeak_wav(tmp_path, "pick up the pink plate", "en-gb-x-rp", 150)
    assert main(["transcribe", str(wav), "--seed", "0", "--objects", "4"]) == 0
    assert capsys.readouterr().out.strip() == "pick up the pink plate"


@needs_tts
def test_transcribe_reply_listens_for_the_answer_to_a_question(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    wav = espeak_wav(tmp_path, "exactly", "en", 150)
    assert main(["transcribe", str(wav), "--reply"]) == 0
    assert capsys.readouterr().out.strip() == "exactly"


@needs_tts
def test_transcribe_refuses_a_compressed_wav(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    wav = espeak_wav(tmp_path, "yes", "en-us", 160, "-e", "u-law")
    assert main(["transcribe", str(wav)]) == 2
    err = capsys.readouterr().err.strip()
    assert "not a readable WAV" in err and "MULAW" in err and len(err.splitlines()) == 1


@pytest.mark.parametrize(
    ("setup", "args", "message"),
    [
        (None, ["transcribe", "missing.wav"], "does not exist"),
        ("text", ["transcribe", "{f}"], "not a readable WAV"),
        ("wav", ["transcribe", "{f}", "--asr", "vosk"], "no vosk model found"),
        ("wav", ["transcribe", "{f}", "--asr", "vosk", "--vosk-model", "{d}"], "not a vosk"),
        ("wav", ["transcribe", "{f}", "--asr", "julius"], "invalid choice"),
    ],
)
def test_transcribe_bad_input_is_one_line_and_exit_2(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    setup: str | None,
    args: list[str],
    message: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("VOSK_MODEL", raising=False)
    monkeypatch.setattr("dialog.speech.vosk_engine.VOSK_MODEL_DIRS", (tmp_path / "none",))
    f = tmp_path / "in.wav"
    if setup == "text":
        f.write_text("RIFF but not really")
    elif setup == "wav":
        save_wav(f, np.zeros(1600, np.int16))
    try:
        code = main([a.format(f=f, d=tmp_path) for a in args])
    except SystemExit as exit_:  # argparse's usage errors
        code = int(exit_.code or 0)
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and len(err.splitlines()) == 1, err
    assert "Traceback" not in err


# --- vosk: discovery and errors -------------------------------------------------------------------


def _fake_model(path: Path) -> Path:
    """A folder laid out like a vosk model (am/final.mdl, conf/model.conf) but with no content."""
    (path / "am").mkdir(parents=True)
    (path / "conf").mkdir()
    (path / "am" / "final.mdl").write_bytes(b"")
    (path / "conf" / "model.conf").write_text("")
    return path


def test_vosk_model_is_found_by_flag_env_and_cache(tmp_path: Path) -> None:
    given = _fake_model(tmp_path / "given")
    cached = _fake_model(tmp_path / "cache" / "vosk-model-small-en-us-0.15")
    _fake_model(tmp_path / "cache" / "vosk-model-small-de-0.15")
    env = {"VOSK_MODEL": str(given)}
    assert find_vosk_model(given, env={}) == given
    assert find_vosk_model(None, env=env) == given
    assert find_vosk_model(None, env={}, search=[tmp_path / "cache"]) == cached
    assert find_vosk_model(None, env={}, search=[tmp_path / "x"], required=False) is None


def test_no_vosk_model_names_every_place_looked(tmp_path: Path) -> None:
    with pytest.raises(SpeechError) as err:
        find_vosk_model(None, env={}, search=VOSK_MODEL_DIRS + (tmp_path,))
    text = str(err.value)
    assert "--vosk-model" in text and "$VOSK_MODEL" in text
    assert all(str(d) in text for d in VOSK_MODEL_DIRS)


def test_a_folder_that_is_no_vosk_model_is_refused(tmp_path: Path) -> None:
    with pytest.raises(SpeechError, match="not a vosk model"):
        find_vosk_model(None, env={"VOSK_MODEL": str(tmp_path)})
    with pytest.raises(SpeechError, match="not a folder"):
        find_vosk_model(tmp_path / "nowhere", env={})


def test_a_broken_vosk_model_fails_in_one_sentence(tmp_path: Path) -> None:
    with pytest.raises(SpeechError, match="vosk could not load the model") as err:
        VoskRecognizer(_fake_model(tmp_path / "vosk-model-en-broken"))
    assert "\n" not in str(err.value)


def test_auto_takes_pocketsphinx_without_a_vosk_model(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("VOSK_MODEL", raising=False)
    monkeypatch.setattr("dialog.speech.vosk_engine.VOSK_MODEL_DIRS", (tmp_path,))
    assert make_recognizer(SpeechConfig(asr="auto", grammar="free")).engine == "pocketsphinx"
    with pytest.raises(SpeechError, match="unknown speech engine"):
        SpeechConfig(asr="julius")


# --- microphone and spoken replies ---------------------------------------------------------------


def _has_microphone() -> bool:
    try:
        import sounddevice as sd

        sd.query_devices(kind="input")
    except Exception:
        return False
    return True


@pytest.mark.skipif(_has_microphone(), reason="this machine has a microphone")
def test_push_to_talk_without_a_microphone_says_so() -> None:
    mic = PushToTalk()
    with pytest.raises(SpeechError) as err:
        mic.start()
    assert "microphone" in str(err.value) and "\n" not in str(err.value)
    assert not mic.recording
    with pytest.raises(SpeechError, match="not recording"):
        mic.stop()


def test_speak_is_a_no_op_with_a_reason(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("REFGROUND_SPEAK", "0")
    assert "off" in str(speak("hello"))
    monkeypatch.setenv("REFGROUND_SPEAK", "1")
    assert "not installed" in str(speak("hello", program="espeak-ng-not-here"))
    assert speak("   ") == "nothing to say."
