"""Push-to-talk on the microphone (`capture.Microphone`: the device's own rate and channels,
resampled to 16 kHz mono, drained when let go).

mic = PushToTalk()
mic.start()          # button down (the device is opened the first time and stays open)
audio = mic.stop()   # button up: (N,) int16 samples, ready for Recognizer.transcribe
"""

from __future__ import annotations

from dialog.speech.capture import Microphone


class PushToTalk(Microphone):
    """Records between `start()` and `stop()`; at most `max_s` seconds are kept."""

    def __init__(self, device: int | str | None = None, max_s: float = 30.0) -> None:
        super().__init__(device=device, max_s=max_s)
