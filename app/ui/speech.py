"""Speech in and out for the app: "Speak" (click, or hold), "Upload audio", spoken replies.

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
    NOT_HEARD,
    Microphone,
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
CLICK_S = 0.6  # "Speak" let go sooner than this was clicked: listen until the words end
LISTEN_S = 10.0  # a clicked recording ends this long after the click at the latest
METER_STEPS = 8  # the level meter's bars, from -60 to 0 dBFS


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


def meter(level_db: float) -> str:
    """ "listening... ▮▮▮▯▯▯▯▯": the newest 30 ms frame's level, -60 dBFS (none) to 0 (all)."""
    lit = max(0, min(METER_STEPS, round((level_db + 60.0) / 60.0 * METER_STEPS)))
    return "listening... " + "\u25ae" * lit + "\u25af" * (METER_STEPS - lit)


class SpeechInput:
    """The recogniser (asr: auto, pocketsphinx, vosk or none), the microphone and the voice.

    `available`: "Speak" can record (a recogniser and a microphone), else `reason` says why;
    `can_transcribe`: there is a recogniser (uploads work without a microphone). `device` is
    the input device (None: the default; else an index or words of its name).
    """

    def __init__(self, asr: str, speak_replies: bool, device: int | str | None = None) -> None:
        self.asr = asr
        self.speak_replies = speak_replies
        self.device = device
        self.available = False
        self.reason = "speech is still loading"
        self._recognizer: Recognizer | None = None
        self._mic: Microphone | None = None
        self._lock = threading.Lock()
        self._held_at = 0.0
        self._started_at = 0.0
        self._mode = ""  # "hold" or "click" while recording
        self._hold_done = False  # the words ended while "Speak" was still held
        self._scene: tuple[tuple[str, str], ...] = ()

    @property
    def can_transcribe(self) -> bool:
        return self._recognizer is not None

    def start(self) -> None:
        """Loads the recogniser and opens the microphone, which stays open (slow: call it off
        the GUI's threads)."""
        if self.asr == "none":
            self.reason = "speech recognition is off (--asr none)"
            return
        try:
            self._recognizer = make_recognizer(SpeechConfig(asr=self.asr, scene=self._scene))
        except SpeechError as exc:
            self.reason = str(exc).rstrip(".")
            return
        mic = Microphone(self.device)
        try:
            mic.open()
            if not mic.wait_live():
                raise SpeechError(mic.problem or f"{mic.name} sends no sound.")
        except SpeechError as exc:
            mic.close()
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
        on_listening: Callable[[str | None], None] | None = None,
    ) -> None:
        """ "Speak" on `button`: held, it records until let go; clicked, until the words end or
        a second click (and a held recording ends with the words too). on_audio(samples) with
        what was said; on_problem(sentence) when nothing was heard or the microphone failed;
        on_listening("listening... ▮▮▯") while recording, None when done."""
        show = on_listening or (lambda _: None)

        @button.on_hold(callback_hz=HOLD_HZ)
        def _(_: Any) -> None:
            now = time.monotonic()
            with self._lock:
                if self._hold_done and now - self._held_at > RELEASED_AFTER:
                    self._hold_done = False  # that hold's release was lost
                self._held_at = now
                if self._mic is None or self._mic.recording or self._hold_done:
                    return
                if not self._begin("hold", on_problem):
                    return
            self._watch(on_audio, on_problem, show)

        @button.on_click
        def _(_: Any) -> None:
            with self._lock:
                if self._mic is None:
                    return
                if self._mic.recording:
                    if self._mode == "hold" and time.monotonic() - self._started_at < CLICK_S:
                        self._mode = "click"  # a click, not a hold: listen on
                        return
                elif self._hold_done:
                    self._hold_done = False  # the release of a hold whose words had ended
                    return
                else:
                    if self._begin("click", on_problem):
                        self._watch(on_audio, on_problem, show)
                    return
            self._finish(on_audio, on_problem, show)

    def _begin(self, mode: str, on_problem: Callable[[str], None]) -> bool:
        """Starts a recording (under the lock); False, with the sentence said, if it cannot."""
        assert self._mic is not None
        try:
            self._mic.start()
        except SpeechError as exc:
            on_problem(f"Sorry: {exc}")
            return False
        self._mode, self._started_at = mode, time.monotonic()
        return True

    def _watch(
        self,
        on_audio: Callable[[np.ndarray], None],
        on_problem: Callable[[str], None],
        show: Callable[[str | None], None],
    ) -> None:
        """Ends the recording when the words end, the device fails, a click's time is up or a
        hold's release never arrived (a browser that went away); shows the meter meanwhile."""

        def watch() -> None:
            mic = self._mic
            assert mic is not None
            while mic.recording:
                if mic.wait(1.0 / HOLD_HZ):
                    if self._mode == "hold":
                        self._hold_done = True
                    break
                now = time.monotonic()
                if self._mode == "click" and now - self._started_at > LISTEN_S:
                    break
                if self._mode == "hold" and now - self._held_at > RELEASED_AFTER:
                    break
                show(meter(mic.level_db))
            self._finish(on_audio, on_problem, show)

        threading.Thread(target=watch, daemon=True, name="refground-listen").start()

    def _finish(
        self,
        on_audio: Callable[[np.ndarray], None],
        on_problem: Callable[[str], None],
        show: Callable[[str | None], None],
    ) -> None:
        """Stops the recording (once) and hands on what was heard, or says why nothing was."""
        with self._lock:
            mic = self._mic
            if mic is None or not mic.recording:
                return
            audio = mic.stop(drain=not mic.ended)
            heard, problem = mic.heard, mic.problem
        show(None)
        if problem is not None:
            on_problem(f"Sorry: {problem}")
        if heard:
            on_audio(audio)
        elif problem is None:
            on_problem(NOT_HEARD)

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
        """Says a line aloud (espeak-ng, in the background) when spoken replies are on; what the
        microphone hears meanwhile is dropped (the robot never takes its own words for yours)."""
        if self.speak_replies:
            if self._mic is not None:
                self._mic.say(text)
            else:
                speak(text)

    def close(self) -> None:
        """Drops a recording still running and closes the microphone."""
        if self._mic is not None:
            self._mic.close()
