"""The app's "Speak" (SpeechInput) on a virtual microphone: clicked, it listens until the words
end; held, until let go; the robot's own spoken line is never heard as the person's. The button
is pressed as the browser reports it (hold events at HOLD_HZ, a click on release)."""

from __future__ import annotations

import queue
import shutil
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

from app.ui import speech as app_speech
from app.ui.speech import HOLD_HZ, SpeechInput
from dialog.speech import NOT_HEARD
from dialog.speech.virtual_mic import VirtualMic

pytestmark = pytest.mark.skipif(
    not (shutil.which("espeak-ng") and shutil.which("sox")), reason="needs espeak-ng and sox"
)


class Button:
    """What SpeechInput.wire needs of viser's button: its hold and click callbacks."""

    def __init__(self) -> None:
        self.hold: Callable[[Any], None] | None = None
        self.click: Callable[[Any], None] | None = None

    def on_hold(self, callback_hz: float) -> Callable:
        def register(fn: Callable[[Any], None]) -> Callable[[Any], None]:
            self.hold = fn
            return fn

        return register

    def on_click(self, fn: Callable[[Any], None]) -> Callable[[Any], None]:
        self.click = fn
        return fn

    def press(self, held_s: float = 0.0) -> None:
        """Press, hold events while held, release (a click)."""
        assert self.hold is not None and self.click is not None
        end = time.monotonic() + held_s
        while time.monotonic() < end:
            self.hold(None)
            time.sleep(1 / HOLD_HZ)
        self.click(None)


class Heard:
    """What the wired callbacks received, in order: ("audio", samples) or ("problem", text);
    and every meter line shown."""

    def __init__(self) -> None:
        self.events: queue.Queue[tuple[str, Any]] = queue.Queue()
        self.meters: list[str | None] = []

    def next(self, timeout: float = 15.0) -> tuple[str, Any]:
        return self.events.get(timeout=timeout)


@pytest.fixture
def speak(virtual_mic: VirtualMic) -> Iterator[tuple[SpeechInput, Button, Heard]]:
    speech = SpeechInput("pocketsphinx", speak_replies=True)
    speech.start()
    assert speech.available, speech.reason
    button, heard = Button(), Heard()
    speech.wire(
        button,  # type: ignore[arg-type]
        lambda audio: heard.events.put(("audio", audio)),
        lambda text: heard.events.put(("problem", text)),
        heard.meters.append,
    )
    yield speech, button, heard
    speech.close()


def test_a_click_listens_until_the_words_end(
    speak: tuple[SpeechInput, Button, Heard], virtual_mic: VirtualMic
) -> None:
    speech, button, heard = speak
    button.press()
    virtual_mic.say("pick up the red cup")
    sound_ended = time.monotonic()
    kind, audio = heard.next()
    delay = time.monotonic() - sound_ended
    assert kind == "audio", audio
    assert speech.transcribe(audio) == "pick up the red cup"
    assert delay <= 0.8 + 1 / HOLD_HZ, f"the recording ended {delay:.2f} s after the words"
    assert (
        any(m and m.startswith("listening...") for m in heard.meters) and heard.meters[-1] is None
    )


def test_holding_records_until_let_go(
    speak: tuple[SpeechInput, Button, Heard], virtual_mic: VirtualMic
) -> None:
    speech, button, heard = speak
    player = threading.Timer(0.3, virtual_mic.say, args=("put it in the blue bowl",))
    player.start()
    assert button.hold is not None and button.click is not None
    while not player.finished.is_set():
        button.hold(None)
        time.sleep(1 / HOLD_HZ)
    player.join()
    button.click(None)  # let go the moment the sound ended
    kind, audio = heard.next()
    assert kind == "audio" and speech.transcribe(audio) == "put it in the blue bowl"
    assert heard.events.empty()


def test_a_click_without_speech_says_nothing_was_heard(
    speak: tuple[SpeechInput, Button, Heard], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(app_speech, "LISTEN_S", 1.0)
    _, button, heard = speak
    button.press()
    assert heard.next() == ("problem", NOT_HEARD)


def test_the_robots_spoken_reply_is_never_heard(
    speak: tuple[SpeechInput, Button, Heard],
    virtual_mic: VirtualMic,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("REFGROUND_SPEAK", "1")
    speech, button, heard = speak
    button.press()
    speech.say("Do you mean the red cup?")  # espeak-ng plays into the virtual microphone too
    time.sleep(2.5)
    virtual_mic.say("yes")
    kind, audio = heard.next()
    assert kind == "audio", audio
    assert speech.transcribe(audio, reply=True) == "yes"
    assert np.abs(audio).max() > 0


def test_speak_opens_the_device_named(virtual_mic: VirtualMic) -> None:
    speech = SpeechInput("pocketsphinx", speak_replies=False, device="pulse")
    speech.start()
    try:
        assert speech.available, speech.reason
        assert speech._mic is not None and speech._mic.info is not None
        assert speech._mic.info.name == "pulse"
    finally:
        speech.close()
    missing = SpeechInput("pocketsphinx", speak_replies=False, device="usb headset")
    missing.start()
    assert not missing.available and missing.reason.startswith("the microphone 'usb headset'")


def test_a_microphone_that_vanishes_while_listening_is_one_sentence(
    speak: tuple[SpeechInput, Button, Heard], virtual_mic: VirtualMic
) -> None:
    speech, button, heard = speak
    button.press()
    virtual_mic.unplug()
    kind, text = heard.next()
    assert kind == "problem" and text.startswith("Sorry: the microphone "), text
    assert "stopped sending sound" in text and "\n" not in text
    assert heard.events.empty()  # nothing was said, so nothing else is handed on
    button.press()  # the next click: the device is looked for again, one sentence again
    kind, text = heard.next()
    assert kind == "problem" and "\n" not in text, text
    assert speech.can_transcribe  # typing and uploads go on
