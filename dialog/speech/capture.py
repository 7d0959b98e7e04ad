"""The microphone as an ear that stays open: recordings are stretches of its stream.

mic = Microphone(device=None)        # the default input; or an index, a name, words of a name
mic.open()                           # at the device's default rate, its first channel
mic.start()                          # a recording begins (with PREROLL_S from before)
audio = mic.stop()                   # drained: everything up to now; (N,) int16 16 kHz mono
audio = mic.record(seconds=10)       # from now until the words end (or 10 s)
mic.say("Do you mean the red cup?")  # spoken; what the microphone hears meanwhile is dropped

Why the stream stays open: an audio server delivers a new stream's first samples 0 to 2 s
late (PulseAudio through ALSA, measured) and what was said meanwhile is lost; and it delivers
in bursts, so what was said just before a recording is stopped may still be on its way.
Every sample is therefore placed on the wall clock (`_clock`: the earliest any sample of the
stream could have been captured) and a recording is stopped only once the samples from the
moment of stopping have arrived. The same clock drops what was captured while the robot spoke.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from dialog.speech.audio import to_pcm16, trim_silence
from dialog.speech.devices import (
    InputDevice,
    find_input,
    portaudio,
    quiet_stderr,
    stream_opened,
)
from dialog.speech.endpoint import END_SILENCE_S, Endpointer
from dialog.speech.errors import SpeechError
from dialog.speech.tts import start_speaking

PREROLL_S = 0.3  # kept from before start(): the first word is often begun with the click
DRAIN_MARGIN_S = 0.1  # past the stop, on top of the stream's own latency
DRAIN_TIMEOUT_S = 3.0  # the longest a stop waits for late samples
STALL_S = 3.0  # no samples this long: the device has gone
FIRST_SAMPLES_S = 4.0  # a new stream's first samples may take 2 s (PulseAudio)
ECHO_TAIL_S = 0.3  # dropped after the robot's voice ends (the room's echo, jitter)
NOT_HEARD = "I did not hear anything."


class Microphone:
    """One input device, opened at a rate and channel count it offers (`rate` None: its default
    rate; `channels` None: mono, else its first channel of two), resampled to 16 kHz mono.

    `level_db` is the newest 30 ms frame's level (a meter); `heard` whether the recording has
    speech; `problem` the sentence saying why the device stopped, if it did.
    """

    def __init__(
        self,
        device: int | str | None = None,
        rate: int | None = None,
        channels: int | None = None,
        max_s: float = 30.0,
        end_silence_s: float = END_SILENCE_S,
    ) -> None:
        self.device = device
        self.want_rate = rate
        self.want_channels = channels
        self.max_s = max_s
        self.end_silence_s = end_silence_s
        self.info: InputDevice | None = None
        self.rate = 0
        self.channels = 0
        self.problem: str | None = None
        self.overflows = 0  # times the device had more samples than the stream could take
        self._stream: Any = None
        self._lock = threading.Lock()
        self._arrived = threading.Condition(self._lock)
        self._reset_stream()
        self._mutes: list[list[float]] = []  # [start, end] on time.monotonic(); end inf: ongoing
        self._recording = False
        self._chunks: list[np.ndarray] = []
        self._kept = 0
        self._endpointer: Endpointer | None = None
        self._ended = threading.Event()

    def _reset_stream(self) -> None:
        self._k = 0  # samples received
        self._clock: float | None = None  # the earliest capture time of sample 0 [monotonic s]
        self._last_arrival = 0.0
        self._opened_at = 0.0
        self._finished = False
        self._ring: deque[tuple[int, np.ndarray]] = deque()

    # ---- the stream ---------------------------------------------------------------------------

    @property
    def name(self) -> str:
        """ "the microphone 1 'default'" (or what was asked for, before it is found)."""
        if self.info is None:
            asked = "" if self.device is None else f" {self.device!r}"
            return f"the microphone{asked}" if asked else "the default microphone"
        return f"the microphone {self.info.index} {self.info.name!r}"

    @property
    def is_open(self) -> bool:
        return self._stream is not None

    @property
    def live(self) -> bool:
        """Samples are arriving."""
        return self._clock is not None

    def open(self) -> InputDevice:
        """Opens the device (a no-op while it is open). One SpeechError sentence naming the
        device and why when it cannot be had."""
        if self._stream is not None:
            return self.info  # type: ignore[return-value]
        sd = portaudio()
        self.info = info = find_input(self.device)
        rate = self.want_rate or info.default_rate
        tries = [self.want_channels] if self.want_channels else [1, min(info.channels, 2)]
        error: Exception | None = None
        for channels in dict.fromkeys(tries):
            try:
                with quiet_stderr():
                    stream = sd.InputStream(
                        device=info.index,
                        samplerate=rate,
                        channels=channels,
                        dtype="float32",
                        callback=self._callback,
                        finished_callback=self._on_finished,
                    )
            except (sd.PortAudioError, ValueError) as exc:
                error = exc
                continue
            break
        else:
            raise SpeechError(
                f"{self.name} could not be opened at {rate} Hz with {tries[-1]} channel(s) "
                f"({error}); type, or upload a WAV."
            )
        with self._lock:
            self._reset_stream()
            self.problem = None
            self._opened_at = time.monotonic()
        try:
            with quiet_stderr():
                stream.start()
        except sd.PortAudioError as exc:
            stream.close()
            raise SpeechError(
                f"{self.name} could not be started ({exc}); type, or upload a WAV."
            ) from exc
        stream_opened(+1)
        self._stream, self.rate, self.channels = stream, int(rate), int(channels)
        return info

    def close(self) -> None:
        """Stops a recording (dropped) and closes the device."""
        with self._lock:
            self._recording = False
            stream, self._stream = self._stream, None
        if stream is not None:
            try:
                with quiet_stderr():
                    stream.abort()
                    stream.close()
            except Exception:  # a device that vanished may fail to close; it is gone either way
                pass
            stream_opened(-1)

    def wait_live(self, timeout: float = FIRST_SAMPLES_S) -> bool:
        """Waits until samples arrive; False (and `problem` set) when none came in `timeout`."""
        with self._arrived:
            self._arrived.wait_for(lambda: self._clock is not None or self._finished, timeout)
        if self._clock is None:
            self._fail("sends no sound")
        return self._clock is not None

    def _on_finished(self) -> None:
        with self._arrived:
            self._finished = True
            self._arrived.notify_all()

    def _callback(self, indata: np.ndarray, frames: int, _time: Any, status: Any) -> None:
        now = time.monotonic()
        if status.input_overflow:
            self.overflows += 1
        x = np.array(indata[:, 0], dtype=np.float32)
        with self._arrived:
            k0, self._k = self._k, self._k + frames
            clock = now - self._k / self.rate
            self._clock = clock if self._clock is None else min(self._clock, clock)
            self._last_arrival = now
            muted = self._muted(k0, frames)
            x[muted] = 0.0
            self._ring.append((k0, x))
            while (
                self._ring
                and self._ring[0][0] + len(self._ring[0][1])
                < self._k - (PREROLL_S + 0.2) * self.rate
            ):
                self._ring.popleft()
            if self._recording:
                self._keep(x, muted)
            self._arrived.notify_all()

    def _muted(self, k0: int, n: int) -> np.ndarray:
        """Which of samples k0..k0+n-1 were captured while the robot spoke."""
        mask = np.zeros(n, bool)
        if not self._mutes or self._clock is None:
            return mask
        t = self._clock + (k0 + np.arange(n)) / self.rate
        for start, end in self._mutes:
            mask |= (t >= start) & (t <= end)
        return mask

    def _keep(self, x: np.ndarray, muted: np.ndarray) -> None:
        room = int(self.max_s * self.rate) - self._kept
        if room <= 0:
            self._ended.set()
            return
        x, muted = x[:room], muted[:room]
        self._chunks.append(x)
        self._kept += len(x)
        if self._endpointer is not None:
            edges = np.flatnonzero(np.diff(muted.astype(np.int8))) + 1
            for part, m in zip(np.split(x, edges), np.split(muted, edges), strict=True):
                if len(part) and self._endpointer.feed(part, muted=bool(m[0])):
                    self._ended.set()

    def _fail(self, why: str) -> None:
        if self.problem is None:
            self.problem = (
                f"{self.name} {why} (unplugged, or its audio server stopped); "
                "type, or upload a WAV."
            )
        self._ended.set()

    def check(self) -> str | None:
        """`problem`, after looking whether the stream has stopped or stalled."""
        stream = self._stream  # close() may run meanwhile on another thread
        if stream is not None and self.problem is None:
            now = time.monotonic()
            if self._finished or not stream.active:
                self._fail("stopped sending sound")
            elif self._clock is None and now - self._opened_at > FIRST_SAMPLES_S:
                self._fail("sends no sound")
            elif self._clock is not None and now - self._last_arrival > STALL_S:
                self._fail("stopped sending sound")
        return self.problem

    # ---- recordings ---------------------------------------------------------------------------

    @property
    def recording(self) -> bool:
        return self._recording

    @property
    def heard(self) -> bool:
        return self._endpointer is not None and self._endpointer.heard

    @property
    def level_db(self) -> float:
        return self._endpointer.level_db if self._endpointer is not None else -100.0

    @property
    def ended(self) -> bool:
        """The words have ended (or the recording is full, or the device failed)."""
        return self._ended.is_set()

    def start(self, endpoint: bool = True) -> None:
        """Begins a recording, opening the device first if it is not open (or has failed);
        `endpoint`: watch for the end of the words (`ended`, `wait`)."""
        if self.check() is not None:
            self.close()
        self.open()
        with self._lock:
            self._chunks, self._kept = [], 0
            self._ended.clear()
            self._endpointer = Endpointer(self.rate, self.end_silence_s) if endpoint else None
            if self._clock is not None:
                first = self._k - int(PREROLL_S * self.rate)
                for k0, x in self._ring:
                    part = x[max(0, first - k0) :]
                    if len(part):
                        muted = self._muted(k0 + len(x) - len(part), len(part))
                        self._keep(part, muted)
            self._recording = True

    def wait(self, timeout: float | None = None) -> bool:
        """Waits until the words end (or the recording is full, or the device failed), at
        most `timeout` s; whether they did."""
        deadline = math.inf if timeout is None else time.monotonic() + timeout
        while not self._ended.is_set():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self._ended.wait(min(0.1, left))
            self.check()
        return True

    def stop(self, drain: bool = True, trim: bool = True) -> np.ndarray:
        """Ends the recording: (N,) int16 16 kHz mono samples. `drain`: first waits (at most
        DRAIN_TIMEOUT_S) for the samples captured up to now that are still on their way;
        `trim`: the silence before and after the words cut to 0.3 s (`trim_silence`: long
        silence around the words changes what the recogniser hears)."""
        if not self._recording:
            raise SpeechError("the microphone is not recording; call start() first.")
        if drain and not self._ended.is_set():
            self._drain(time.monotonic())
        with self._lock:
            self._recording = False
            chunks, self._chunks, self._kept = self._chunks, [], 0
        if not chunks:
            return np.zeros(0, np.int16)
        audio = to_pcm16(np.concatenate(chunks), self.rate)
        return trim_silence(audio) if trim else audio

    def _drain(self, now: float) -> None:
        latency = float(getattr(self._stream, "latency", 0.0) or 0.0)
        until = now + latency + DRAIN_MARGIN_S
        deadline = time.monotonic() + DRAIN_TIMEOUT_S
        with self._arrived:
            while time.monotonic() < deadline and not self._finished:
                if self._clock is not None and self._clock + self._k / self.rate >= until:
                    return
                self._arrived.wait(0.05)
        self.check()

    def record(self, seconds: float = 10.0) -> np.ndarray:
        """A recording from now until the words end, or `seconds` at most (the device opened
        if need be and its first samples awaited): (N,) int16 16 kHz mono."""
        self.start()
        if not self.wait_live():
            raise SpeechError(self.problem or f"{self.name} sends no sound.")
        self.wait(seconds)
        audio = self.stop(drain=not self._ended.is_set())
        if self.problem is not None and not self.heard:
            raise SpeechError(self.problem)
        return audio

    # ---- the robot's own voice --------------------------------------------------------------

    def mute(self, start: float, end: float = math.inf) -> list[float]:
        """Drops what is captured from `start` to `end` [time.monotonic() s]; the interval is
        returned (set its end when it is known)."""
        span = [start, end]
        with self._lock:
            now = time.monotonic()
            self._mutes = [m for m in self._mutes if m[1] > now - 60.0]
            self._mutes.append(span)
        return span

    def say(self, text: str, **voice: Any) -> str | None:
        """Says `text` with espeak-ng (`speak`'s voice and rate) and drops what the microphone
        captures meanwhile and ECHO_TAIL_S after; None, or why nothing was said."""
        span = self.mute(time.monotonic() - 0.05)
        started = start_speaking(text, **voice)
        if isinstance(started, str):
            span[1] = time.monotonic()
            return started
        latency = float(getattr(self._stream, "latency", 0.0) or 0.0)

        def unmute(proc: Any = started) -> None:
            proc.wait()
            with self._lock:
                span[1] = time.monotonic() + ECHO_TAIL_S + latency

        threading.Thread(target=unmute, daemon=True, name="refground-voice").start()
        return None


def wait_heard(mic: Microphone, on_end: Callable[[], None], poll_s: float = 0.05) -> None:
    """Calls on_end() once the recording of `mic` has ended (words over, full, or failed),
    from a thread of its own; returns at once. Nothing is called if the recording is stopped
    first."""

    def watch() -> None:
        while mic.recording:
            if mic.wait(poll_s):
                if mic.recording:
                    on_end()
                return

    threading.Thread(target=watch, daemon=True, name="refground-endpoint").start()
