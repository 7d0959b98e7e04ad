"""The microphone through a real audio stack: a private PulseAudio daemon per test whose default
source is a null sink's monitor (a virtual microphone), PortAudio reaching it through ALSA's
pulse plugin, espeak-ng's speech played into it, pocketsphinx decoding what was recorded."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from dialog.speech import (
    NOT_HEARD,
    Microphone,
    SpeechError,
    find_input,
    has_speech,
    list_inputs,
    make_recognizer,
)
from dialog.speech.endpoint import END_SILENCE_S, Endpointer
from dialog.speech.recognizer import Recognizer, SpeechConfig
from dialog.speech.tts import start_speaking
from dialog.speech.virtual_mic import VirtualMic, holds_all_of, spoken_words

pytestmark = pytest.mark.skipif(
    not (shutil.which("espeak-ng") and shutil.which("sox")), reason="needs espeak-ng and sox"
)
SCENE = (("cup", "red"), ("bowl", "blue"), ("box", "green"), ("mug", "yellow"))


@pytest.fixture(scope="module")
def recognizer() -> Recognizer:
    return make_recognizer(SpeechConfig(asr="pocketsphinx", scene=SCENE))


@pytest.fixture
def mic(virtual_mic: VirtualMic) -> Iterator[Microphone]:
    """The default input (the virtual microphone), opened at its rate, samples arriving."""
    m = Microphone(rate=virtual_mic.rate, channels=virtual_mic.channels)
    m.open()
    assert m.wait_live(), m.problem
    yield m
    m.close()


# --- the endpointer, on samples ------------------------------------------------------------------


def test_endpointer_ends_half_a_second_after_the_words() -> None:
    speech = spoken_words("pick up the red cup").astype(np.float32) / 32768
    audio = np.concatenate([np.zeros(8000, np.float32), speech, np.zeros(32000, np.float32)])
    ep = Endpointer(16_000)
    ended_at = None
    for i in range(0, len(audio), 160):  # 10 ms at a time, as a stream arrives
        if ep.feed(audio[i : i + 160]) and ended_at is None:
            ended_at = (i + 160) / 16_000
    words_end = (8000 + len(speech)) / 16_000
    assert ep.heard and ended_at is not None
    assert abs(ep.end_s - words_end) < 0.1
    assert END_SILENCE_S <= ended_at - words_end <= END_SILENCE_S + 0.1


def test_endpointer_hears_nothing_in_silence_or_steady_noise() -> None:
    noise = np.random.default_rng(0).normal(0, 0.02, 48_000).astype(np.float32)
    for audio in (np.zeros(48_000, np.float32), noise):
        ep = Endpointer(16_000)
        ep.feed(audio)
        assert not ep.heard and not ep.ended


def test_endpointer_treats_muted_samples_as_silence() -> None:
    speech = spoken_words("pick up the red cup").astype(np.float32) / 32768
    ep = Endpointer(16_000)
    ep.feed(speech, muted=True)
    assert not ep.heard


# --- the virtual microphone ------------------------------------------------------------------


def test_the_virtual_microphone_is_the_default_input(virtual_mic: VirtualMic) -> None:
    device = find_input()
    assert device.is_default and device in list_inputs()
    assert device.default_rate > 0 and device.channels >= 1


def test_recording_ends_by_itself_after_the_words(
    mic: Microphone, virtual_mic: VirtualMic, recognizer: Recognizer
) -> None:
    mic.start()
    virtual_mic.play(spoken_words("pick up the red cup"))
    sound_ended = time.monotonic()
    assert mic.wait(3.0), "the recording did not end after the words"
    delay = time.monotonic() - sound_ended
    audio = mic.stop()
    assert delay <= 0.8, f"the end of the words was noticed {delay:.2f} s after the sound ended"
    assert recognizer.transcribe(audio).text == "pick up the red cup"


@pytest.mark.parametrize("virtual_mic", [(44_100, 2), (48_000, 1)], indirect=True)
def test_stopping_right_after_the_words_loses_none_of_them(
    mic: Microphone, virtual_mic: VirtualMic, recognizer: Recognizer
) -> None:
    assert (mic.rate, mic.channels) == (virtual_mic.rate, virtual_mic.channels)
    for text in ("pick up the red cup", "put it in the blue bowl"):
        words = spoken_words(text)
        mic.start(endpoint=False)
        virtual_mic.play(words)
        audio = mic.stop()  # released the moment the sound ended
        assert holds_all_of(audio, words)
        assert recognizer.transcribe(audio).text == text


def test_a_recording_without_speech_is_not_heard(mic: Microphone) -> None:
    audio = mic.record(seconds=1.0)
    assert len(audio) >= 15_000 and not mic.heard and not has_speech(audio)


def test_the_robots_own_voice_is_never_recorded(
    mic: Microphone,
    virtual_mic: VirtualMic,
    recognizer: Recognizer,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("REFGROUND_SPEAK", "1")
    line = "do you mean the blue bowl"
    # Unmuted, espeak-ng's voice reaches the virtual microphone (the echo path is real) ...
    mic.start(endpoint=False)
    voice = start_speaking(line)
    assert not isinstance(voice, str), voice
    voice.wait(timeout=10)
    assert has_speech(mic.stop())
    # ... and with `say` it is dropped: only the person's answer is heard.
    mic.start(endpoint=False)
    assert mic.say(line) is None
    deadline = time.monotonic() + 10
    while mic._mutes[-1][1] == float("inf") and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.4)
    virtual_mic.play(spoken_words("yes"))
    assert recognizer.transcribe(mic.stop(), reply=True).text == "yes"


def test_a_microphone_that_vanishes_says_so_in_one_sentence(
    mic: Microphone, virtual_mic: VirtualMic
) -> None:
    mic.start()
    virtual_mic.unplug()
    assert mic.wait(8.0)
    problem = mic.problem or ""
    named = f"the microphone {mic.info.index} {mic.info.name!r}" if mic.info else "?"
    assert problem.startswith(f"{named} stopped sending sound"), problem
    assert "\n" not in problem and problem.count(". ") == 0
    mic.stop()


def test_an_unknown_microphone_is_named_in_one_sentence(virtual_mic: VirtualMic) -> None:
    with pytest.raises(SpeechError) as err:
        Microphone("usb headset").open()
    message = str(err.value)
    assert message.startswith("the microphone 'usb headset' is ambiguous or unknown"), message
    default = find_input()
    assert f"{default.index} {default.name}" in message and "\n" not in message


# An ALSA configuration whose only device is a card that is not there: PortAudio then finds no
# input at all, whatever sound cards or audio server the machine has.
NO_CARD = "pcm.!default { type hw card 99 }\nctl.!default { type hw card 99 }\n"
NO_DEVICE = """
from dialog.speech import Microphone, SpeechError
from dialog.speech.devices import list_inputs
print(len(list_inputs()))
try:
    Microphone().open()
except SpeechError as exc:
    print(exc)
"""


def test_no_audio_server_and_no_device_is_one_sentence(tmp_path: Path) -> None:
    config = tmp_path / "alsa.conf"
    config.write_text(NO_CARD)
    env = {**os.environ, "ALSA_CONFIG_PATH": str(config)}
    run = subprocess.run(
        [sys.executable, "-c", NO_DEVICE], env=env, capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stderr
    count, message = run.stdout.split("\n", 1)
    assert count == "0", run.stdout
    assert message.startswith("there is no default microphone"), message
    assert message.strip().count("\n") == 0 and "microphone" in message


# --- refground transcribe --mic ------------------------------------------------------------------


def test_transcribe_list_mics(virtual_mic: VirtualMic, capsys: pytest.CaptureFixture) -> None:
    assert main(["transcribe", "--list-mics"]) == 0
    out = capsys.readouterr().out
    assert "default (ALSA)" in out and "(the default)" in out


class _Stderr:
    """sys.stderr for one test: what was written, and an event set when "listening" is."""

    def __init__(self) -> None:
        self.text = ""
        self.listening = threading.Event()

    def write(self, text: str) -> int:
        self.text += text
        if "listening" in self.text:
            self.listening.set()
        return len(text)

    def flush(self) -> None:
        pass


def test_transcribe_mic_prints_what_was_heard(
    virtual_mic: VirtualMic, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    stderr = _Stderr()
    monkeypatch.setattr(sys, "stderr", stderr)
    codes: list[int] = []
    argv = ["transcribe", "--mic", "--seconds", "8", "--asr", "pocketsphinx"]
    cli = threading.Thread(target=lambda: codes.append(main(argv)))
    cli.start()
    assert stderr.listening.wait(20), stderr.text
    virtual_mic.play(spoken_words("pick up the red cup"))
    cli.join(20)
    assert codes == [0], stderr.text
    assert capsys.readouterr().out.strip() == "pick up the red cup"


def test_transcribe_mic_without_speech_says_it_heard_nothing(
    virtual_mic: VirtualMic, capsys: pytest.CaptureFixture
) -> None:
    assert main(["transcribe", "--mic", "--seconds", "1", "--asr", "pocketsphinx"]) == 2
    assert NOT_HEARD in capsys.readouterr().err


@pytest.mark.slow
def test_the_mic_bench_reports_its_floors_on_one_command() -> None:
    from app.bench.mic import SETTINGS, bench_mic, format_report

    reports = bench_mic(seeds=[0], per_scene=1)  # PulseAudio not starting fails the test
    assert [(r.rate, r.channels) for r in reports] == list(SETTINGS)
    for r in reports:
        assert r.whole == [True] and r.via_mic == r.direct and r.end_delays[0] <= 0.8
        assert r.at_wav == r.direct  # the same samples, cut where the WAV's lie
    assert "word error rate" in format_report(reports) and "cut where the WAV" in format_report(
        reports
    )


def test_app_with_an_unknown_mic_is_refused_in_one_line(
    virtual_mic: VirtualMic, capsys: pytest.CaptureFixture
) -> None:
    started = time.monotonic()
    assert main(["app", "--mic", "usb headset", "--port", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("refground: error: the microphone 'usb headset' is ambiguous or unknown")
    assert "\n" not in err and time.monotonic() - started < 5
