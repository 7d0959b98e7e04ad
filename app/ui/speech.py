"""Speech in and out for the app: "Speak" (push-to-talk), "Upload audio", spoken replies.

Both inputs end in the same path: 16 kHz mono samples -> `dialog.speech`'s recogniser (decoding
against the command grammar, weighted towards what the robot sees) -> words handed to the
dialogue manager, marked as speech. Replies are spoken with `dialog.speech.speak` (espeak-ng).
"""

from __future__ import annotations

import tempfile
import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np
import viser

from dialog.speech import (
    PushToTalk,
    Recognizer,
    SpeechConfig,
    SpeechError,
    load_wav,
    make_recognizer,
    speak,
)
from sim import CATEGORIES, COLORS

HOLD_HZ = 5.0  # how often the browser reports "Speak" still held
RELEASED_AFTER = 1.5  # s without such a report: the button was let go (its click was lost)


def seen_objects(captions: Iterable[str]) -> tuple[tuple[str, str], ...]:
    """(category, colour) pairs named in the grounder's captions ("small red cup" -> ("cup",
    "red")): what the recogniser's grammar is weighted towards, from what the robot sees."""
    pairs: list[tuple[str, str]] = []
    for caption in captions:
        words = caption.split()
        category = next((w for w in words if w in CATEGORIES), None)
        color = next((w for w in words if w in COLORS), None)
        if category and color and (category, color) not in pairs:
            pairs.append((category, color))
    return tuple(pairs)


class SpeechInput:
    """The recogniser (asr: auto, pocketsphinx, vosk or none), the microphone and the voice.

    `available`: "Speak" can record (a recogniser and a microphone), else `reason` says why;
    `can_transcribe`: there is a recogniser (uploads work without a microphone).
    """

    def __init__(self, asr: str, speak_replies: bool) -> None:
        self.asr = asr
        self.speak_replies = speak_replies
        self.available = False
        self.reason = "speech is still loading"
        self._recognizer: Recognizer | None = None
        self._mic: PushToTalk | None = None
        self._lock = threading.Lock()
        self._held_at = 0.0
        self._scene: tuple[tuple[str, str], ...] = ()

    @property
    def can_transcribe(self) -> bool:
        return self._recognizer is not None

    def start(self) -> None:
        """Loads the recogniser and opens the microphone once to see that it works (slow: call
        it off the GUI's threads)."""
        if self.asr == "none":
            self.reason = "speech recognition is off (--asr none)"
            return
        try:
            self._recognizer = make_recognizer(SpeechConfig(asr=self.asr, scene=self._scene))
        except SpeechError as exc:
            self.reason = str(exc).rstrip(".")
            return
        mic = PushToTalk()
        try:
            mic.start()
            mic.stop()
        except SpeechError as exc:
            self.reason = str(exc).rstrip(".")
            return
        self._mic, self.available, self.reason = mic, True, ""

    def set_scene(self, captions: Iterable[str]) -> None:
        """Weights the command grammar towards the objects these captions name."""
        scene = seen_objects(captions)
        if scene != self._scene:
            self._scene = scene
            if self._recognizer is not None:
                self._recognizer.set_scene(scene)

    def wire(
        self,
        button: viser.GuiButtonHandle,
        on_audio: Callable[[np.ndarray], None],
        on_problem: Callable[[str], None],
    ) -> None:
        """Push-to-talk on `button`: recording while it is held, on_audio(samples) when let go;
        on_problem(sentence) when the microphone fails."""

        @button.on_hold(callback_hz=HOLD_HZ)
        def _(_: Any) -> None:
            with self._lock:
                self._held_at = time.monotonic()
                mic = self._mic
                if mic is None or mic.recording:
                    return
                try:
                    mic.start()
                except SpeechError as exc:
                    on_problem(f"Sorry: {exc}")
                    return
            threading.Thread(target=self._watch_release, args=(on_audio,), daemon=True).start()

        @button.on_click
        def _(_: Any) -> None:
            audio = self._stop()
            if audio is not None:
                on_audio(audio)

    def _watch_release(self, on_audio: Callable[[np.ndarray], None]) -> None:
        """Ends a recording whose release never arrived (a browser that went away)."""
        while True:
            time.sleep(0.25)
            with self._lock:
                if self._mic is None or not self._mic.recording:
                    return
                if time.monotonic() - self._held_at < RELEASED_AFTER:
                    continue
            audio = self._stop()
            if audio is not None:
                on_audio(audio)
            return

    def _stop(self) -> np.ndarray | None:
        with self._lock:
            if self._mic is None or not self._mic.recording:
                return None
            return self._mic.stop()

    def transcribe(self, audio: np.ndarray, reply: bool = False) -> str:
        """The words of (N,) int16 16 kHz samples ("" when nothing was recognised); `reply`:
        the robot has asked a question, so an answer is likely."""
        if self._recognizer is None:
            raise SpeechError(f"I cannot listen: {self.reason}.")
        return self._recognizer.transcribe(audio, reply=reply).text

    def transcribe_wav(self, wav: bytes, name: str, reply: bool = False) -> str:
        """The words of a WAV file's bytes (any rate, mono or stereo)."""
        with tempfile.TemporaryDirectory(prefix="refground-audio-") as tmp:
            path = Path(tmp) / "upload.wav"
            path.write_bytes(wav)
            try:
                audio = load_wav(path)
            except SpeechError as exc:
                raise SpeechError(f"{name} is not a WAV file I can read.") from exc
        return self.transcribe(audio, reply)

    def say(self, text: str) -> None:
        """Says a line aloud (espeak-ng, in the background) when spoken replies are on."""
        if self.speak_replies:
            speak(text)

    def close(self) -> None:
        """Stops a recording still running."""
        self._stop()
