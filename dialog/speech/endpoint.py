"""When the words are over: a small energy endpointer fed with the microphone's samples.

ep = Endpointer(rate=48_000)
ep.feed(samples)          # (N,) float32 [-1, 1], any chunking, in arrival order
ep.heard, ep.ended        # speech has begun; it has been followed by END_SILENCE_S of silence

A 30 ms frame is voiced when it reaches MIN_PEAK_DBFS and stands MIN_DYNAMICS_DB above the
noise floor (the same two rules `has_speech` applies to a whole recording), the floor being the
quietest frame lately (it rises FLOOR_RISE_DB_S, so that a room that gets louder is followed).
Speech begins with ONSET_S of voiced frames in a row; once it has begun, a frame 6 dB under the
threshold still counts as voiced (soft word endings). It ends after END_SILENCE_S without a
voiced frame: longer than the pauses between words, short enough that the recording stops
within 0.8 s of the last word once the audio's own delivery delay is added.
"""

from __future__ import annotations

import numpy as np

from dialog.speech.audio import MIN_DYNAMICS_DB, MIN_PEAK_DBFS

FRAME_S = 0.03
ONSET_S = 0.09
END_SILENCE_S = 0.5
FLOOR_RISE_DB_S = 3.0
HANGOVER_DB = 6.0
SILENT_DBFS = -100.0  # what digital silence reads as


class Endpointer:
    """Streaming voice-activity rule over (N,) float32 samples at `rate` Hz."""

    def __init__(self, rate: int, end_silence_s: float = END_SILENCE_S) -> None:
        if rate <= 0:
            raise ValueError(f"rate must be positive, got {rate}")
        self.rate = rate
        self.frame = max(1, round(FRAME_S * rate))
        self.end_frames = max(1, round(end_silence_s / FRAME_S))
        self.onset_frames = max(1, round(ONSET_S / FRAME_S))
        self._rest = np.zeros(0, np.float32)
        self.floor_db: float | None = None
        self.level_db = SILENT_DBFS  # the newest frame's level
        self.frames = 0  # frames seen
        self.heard = False
        self.ended = False
        self.speech_start = -1  # first voiced frame of the speech
        self.last_voiced = -1  # newest voiced frame since speech began
        self._run = 0  # voiced frames in a row before speech began

    @property
    def end_s(self) -> float:
        """Where the speech ended [s from the first sample fed] (-1 before it has)."""
        return (self.last_voiced + 1) * FRAME_S if self.ended else -1.0

    def feed(self, samples: np.ndarray, muted: bool = False) -> bool:
        """Takes the next samples (`muted`: known not to be the person, e.g. the robot's own
        voice; they count as silence and leave the floor alone). Returns `ended`."""
        x = np.concatenate([self._rest, np.asarray(samples, np.float32)])
        n = len(x) // self.frame
        self._rest = x[n * self.frame :]
        if n == 0:
            return self.ended
        power = np.mean(x[: n * self.frame].reshape(n, self.frame).astype(np.float64) ** 2, axis=1)
        for db in np.maximum(10 * np.log10(power + 1e-12), SILENT_DBFS):
            self._frame(float(db), muted)
        return self.ended

    def _frame(self, db: float, muted: bool) -> None:
        i, self.frames = self.frames, self.frames + 1
        self.level_db = SILENT_DBFS if muted else db
        if self.ended:
            return
        if muted:
            voiced = False
        else:
            rise = FLOOR_RISE_DB_S * FRAME_S
            self.floor_db = db if self.floor_db is None else min(db, self.floor_db + rise)
            threshold = max(MIN_PEAK_DBFS, self.floor_db + MIN_DYNAMICS_DB)
            voiced = db >= threshold - (HANGOVER_DB if self.heard else 0.0)
        if not self.heard:
            self._run = self._run + 1 if voiced else 0
            if self._run >= self.onset_frames:
                self.heard, self.speech_start, self.last_voiced = True, i - self._run + 1, i
            return
        if voiced:
            self.last_voiced = i
        elif i - self.last_voiced >= self.end_frames:
            self.ended = True
