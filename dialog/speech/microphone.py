"""Push-to-talk capture from the default microphone with sounddevice, 16 kHz mono.

mic = PushToTalk()
mic.start()          # button down
audio = mic.stop()   # button up: (N,) int16 samples, ready for Recognizer.transcribe
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from dialog.speech.audio import SAMPLE_RATE
from dialog.speech.errors import SpeechError


class PushToTalk:
    """Records between `start()` and `stop()`; at most `max_s` seconds are kept."""

    def __init__(self, device: int | str | None = None, max_s: float = 30.0) -> None:
        self.device = device
        self.max_samples = int(max_s * SAMPLE_RATE)
        self._chunks: list[np.ndarray] = []
        self._kept = 0
        self._lock = threading.Lock()
        self._stream: Any = None

    @property
    def recording(self) -> bool:
        return self._stream is not None

    def _callback(self, indata: np.ndarray, frames: int, time: Any, status: Any) -> None:
        del frames, time, status  # overflows only drop samples; the utterance goes on
        with self._lock:
            if self._kept < self.max_samples:
                chunk = indata[: self.max_samples - self._kept, 0].copy()
                self._chunks.append(chunk)
                self._kept += len(chunk)

    def start(self) -> None:
        """Open the microphone and start recording (a no-op while recording)."""
        if self._stream is not None:
            return
        try:
            import sounddevice as sd
        except OSError as exc:  # sounddevice raises OSError when libportaudio is missing
            raise SpeechError(
                f"PortAudio is missing ({exc}); install libportaudio2 to use the microphone."
            ) from exc
        try:
            sd.query_devices(self.device, kind="input")
            stream = sd.InputStream(
                samplerate=SAMPLE_RATE,
                channels=1,
                dtype="int16",
                device=self.device,
                callback=self._callback,
            )
            stream.start()
        except (sd.PortAudioError, ValueError) as exc:
            raise SpeechError(
                f"no microphone could be opened ({exc}); plug one in, or type or upload a WAV."
            ) from exc
        with self._lock:
            self._chunks, self._kept = [], 0
        self._stream = stream

    def stop(self) -> np.ndarray:
        """Stop recording: the (N,) int16 16 kHz samples since `start()` (empty if none)."""
        if self._stream is None:
            raise SpeechError("the microphone is not recording; call start() first.")
        stream, self._stream = self._stream, None
        stream.stop()
        stream.close()
        with self._lock:
            chunks = self._chunks
            self._chunks, self._kept = [], 0
        return np.concatenate(chunks) if chunks else np.zeros(0, np.int16)
