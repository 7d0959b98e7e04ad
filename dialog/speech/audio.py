"""Audio in the one layout both recognisers take: 16 kHz mono int16 samples.

audio = load_wav("command.wav")   # any PCM or float WAV, any rate, mono or stereo
"""

from __future__ import annotations

import wave
from math import gcd
from pathlib import Path

import numpy as np

from dialog.speech.errors import SpeechError

SAMPLE_RATE = 16_000
FRAME = 480  # 30 ms at 16 kHz
HOP = 16  # 1 ms: where the words begin and end is found to this (`_words`)
MIN_PEAK_DBFS = -50.0  # the loudest 30 ms of anything spoken
MIN_DYNAMICS_DB = 12.0  # speech rises that far above its pauses; steady noise does not
# The silence a recording keeps before and after its words (`trim_silence`), and what the
# recognisers decode (`even_silence`, a WAV file's as a microphone recording's): LEAD_S before
# the words' first millisecond (`_words`), and KEEP_SILENCE_S after them. Long silence before
# the words costs pocketsphinx words: with 0.3 s of it before every utterance, the speech
# bench's word error rate was 4.0 % on scenes 0-5 and 7.1 % on scenes 6-11, with none 3.3 % and
# 3.7 %. None at all makes the decode's first frame speech, from which pocketsphinx starts its
# noise estimate. Where the words begin in what is decoded matters to the millisecond: found to
# the 30 ms frame (as before 24 December 2026), the speech bench's 36 commands with 7, 17 and 27
# ms of zeros put before them were heard at 1.8, 2.9 and 1.8 %, so a microphone recording, which
# begins anywhere, was heard unlike its WAV file (`bench --suite mic`: 3.7 % at 44.1 kHz against
# 2.2 %). Found to the millisecond, the same 36 at 0, 7, 17 and 27 ms are heard alike (3.7 % each;
# en-029 3.7-4.0, against 4.8-7.0 to the frame), and through the virtual microphone 3.7 and 4.4 %
# against 3.7 %. The speech bench then: scenes 0-5 US / British 3.7 %, accents 2.6 % (to the
# frame 2.2 and 3.1 %); scenes 6-11 2.0 and 3.4 % (2.0 and 3.6 %). With the words found to the
# millisecond, 15, 30, 45 and 60 ms before them heard scenes 0-5's four voices at 3.7, 3.2, 4.4
# and 3.1 % on average. The decoder keeps its noise estimate from one utterance to the next, as
# it is meant to for one microphone; a new stream for every decode (the same audio heard alike
# whatever came before) was tried and not kept: through the virtual microphone 4.8 and 4.0 %
# against 2.2.
KEEP_SILENCE_S = 0.3
LEAD_S = 0.03


def to_pcm16(audio: np.ndarray, rate: int = SAMPLE_RATE) -> np.ndarray:
    """(N,) int16 at 16 kHz from `audio`: (N,) or (N, channels) samples at `rate` Hz, either
    integers (int16/int32/uint8 full scale) or floats in [-1, 1]. Channels are averaged and
    other rates resampled with scipy's polyphase resampler."""
    x = np.asarray(audio)
    if x.ndim not in (1, 2):
        raise SpeechError(f"audio must be (N,) or (N, channels) samples, got shape {x.shape}.")
    if x.dtype == np.uint8:
        f = (x.astype(np.float64) - 128.0) / 128.0
    elif x.dtype.kind == "i":
        f = x.astype(np.float64) / float(np.iinfo(x.dtype).max + 1)
    elif x.dtype.kind == "f":
        f = x.astype(np.float64)
    else:
        raise SpeechError(f"audio samples must be integers or floats, got {x.dtype}.")
    if f.ndim == 2:
        f = f.mean(axis=1)
    if rate <= 0:
        raise SpeechError(f"sample rate must be positive, got {rate}.")
    if rate != SAMPLE_RATE and f.size:
        from scipy.signal import resample_poly

        g = gcd(SAMPLE_RATE, rate)
        f = resample_poly(f, SAMPLE_RATE // g, rate // g)
    return np.clip(np.round(f * 32768.0), -32768, 32767).astype(np.int16)


def has_speech(pcm: np.ndarray) -> bool:
    """Whether (N,) int16 16 kHz samples may hold speech: their loudest 30 ms frame reaches
    MIN_PEAK_DBFS and stands MIN_DYNAMICS_DB above the quietest tenth of the frames. Silence
    and steady noise fail (the command grammar would otherwise hear "no" in them)."""
    n = len(pcm) // FRAME
    if n == 0:
        return False
    db = _frame_db(pcm[: n * FRAME].astype(np.float64) / 32768.0, n)
    return bool(db.max() >= MIN_PEAK_DBFS and db.max() - np.percentile(db, 10) >= MIN_DYNAMICS_DB)


def _frame_db(x: np.ndarray, n: int) -> np.ndarray:
    """(n,) dBFS of the n 30 ms frames of `x`, (n * FRAME,) samples in [-1, 1]."""
    return 10 * np.log10(np.mean(x.reshape(n, FRAME) ** 2, axis=1) + 1e-12)


def trim_silence(pcm: np.ndarray, keep_s: float = KEEP_SILENCE_S) -> np.ndarray:
    """(N,) int16 16 kHz samples with the silence before and after the words cut to `keep_s`
    (a frame is a word's when it passes `has_speech`'s two rules); unchanged when no frame is.
    pocketsphinx heard "pick up the red carton" for "pick up the red cup" with 0.9 s of silence
    before the words and 0.8 s after them, and "cup" with 0.6 s and 0.8 s (espeak-ng, 150 wpm)."""
    n = len(pcm) // FRAME
    if n == 0:
        return pcm
    span = _words(pcm, n)
    if span is None:
        return pcm
    keep = round(keep_s * SAMPLE_RATE)
    return pcm[max(0, span[0] - keep) : min(len(pcm), span[1] + keep)]


def _words(pcm: np.ndarray, n: int) -> tuple[int, int] | None:
    """(first, end) sample of the words in the first `n` 30 ms frames, or None when no frame is
    a word's (`has_speech`'s two rules set the level). To the millisecond, not to the frame: the
    first and last 30 ms window, slid by HOP samples, at the words' level, so that where the
    words begin in what is decoded does not turn on where the recording began."""
    x = pcm[: n * FRAME].astype(np.float64) / 32768.0
    db = _frame_db(x, n)
    level = max(MIN_PEAK_DBFS, float(np.percentile(db, 10)) + MIN_DYNAMICS_DB)
    if not (db >= level).any():
        return None
    energy = np.concatenate([[0.0], np.cumsum(x**2)])
    starts = np.arange(0, len(x) - FRAME + 1, HOP)
    window_db = 10 * np.log10((energy[starts + FRAME] - energy[starts]) / FRAME + 1e-12)
    loud = starts[window_db >= level]
    return int(loud[0]), int(loud[-1]) + FRAME


def even_silence(
    pcm: np.ndarray, before_s: float = LEAD_S, after_s: float = KEEP_SILENCE_S
) -> np.ndarray:
    """(N,) int16 16 kHz samples with `before_s` of silence before the words and `after_s` after
    them, to the millisecond: longer silence cut (`trim_silence`'s rule of which frames are the
    words'), shorter silence lengthened with zeros. Unchanged when no frame is a word's."""
    n = len(pcm) // FRAME
    if n == 0:
        return pcm
    span = _words(pcm, n)
    if span is None:
        return pcm
    lead, tail = round(before_s * SAMPLE_RATE), round(after_s * SAMPLE_RATE)
    begin, end = span
    words = pcm[max(0, begin - lead) : min(len(pcm), end + tail)]
    before, after = max(0, lead - begin), max(0, end + tail - len(pcm))
    if not (before or after):
        return words
    return np.concatenate([np.zeros(before, pcm.dtype), words, np.zeros(after, pcm.dtype)])


def load_wav(path: str | Path) -> np.ndarray:
    """(N,) int16 16 kHz mono samples of a WAV file (PCM 8/16/24/32-bit or float, any rate,
    any channel count); one sentence naming the file when it is missing or not a WAV."""
    path = Path(path)
    if path.is_dir():
        raise SpeechError(f"{path} is a folder; give a WAV file.")
    if not path.is_file():
        raise SpeechError(f"audio file {path} does not exist.")
    from scipy.io import wavfile

    try:
        rate, data = wavfile.read(path)
    except (ValueError, EOFError, OSError, wave.Error) as exc:
        raise SpeechError(f"{path} is not a readable WAV file ({exc}).") from exc
    if data.size == 0:
        raise SpeechError(f"{path} holds no audio samples.")
    return to_pcm16(data, int(rate))


def save_wav(path: str | Path, audio: np.ndarray) -> None:
    """Write (N,) int16 16 kHz mono samples as a PCM WAV file."""
    with wave.open(str(path), "wb") as out:
        out.setnchannels(1)
        out.setsampwidth(2)
        out.setframerate(SAMPLE_RATE)
        out.writeframes(np.asarray(audio, dtype="<i2").tobytes())
