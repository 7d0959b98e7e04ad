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
MIN_PEAK_DBFS = -50.0  # the loudest 30 ms of anything spoken
MIN_DYNAMICS_DB = 12.0  # speech rises that far above its pauses; steady noise does not
# The silence a recording keeps before and after its words (`trim_silence`), and what the
# recognisers decode (`even_silence`, a WAV file's as a microphone recording's): the words from
# LEAD_S before their first sample (`onset`) to KEEP_SILENCE_S after their last 30 ms frame.
# Silence before the words costs pocketsphinx words: with 0.3 s of it before every utterance, the
# speech bench's word error rate was 4.0 % on scenes 0-5 and 7.1 % on scenes 6-11, with none
# 3.3 % and 3.7 % (0.3 s after the words each time; 0.5 s after them: 3.3 % and 7.1 %).
# Where the cut before the words falls matters to the sample, and it used to be a 30 ms frame
# counted from the start of the file or recording: the same 36 commands of the speech bench
# cut on that grid with 0-455 samples of silence before them gave 2.9-7.7 % (mean 5.7 %), and
# through the virtual microphone (`bench --suite mic`) 4.0-7.0 % against 2.9 % from the WAVs.
# Cut LEAD_S before the sample-precise onset, the cut lies where the words are, not where the
# recording began: the onset found in a recording is within 2 samples of the WAV's in 95 % of
# them, and the WAVs gave 2.2 % with 0.075 s, 2.2 % through the microphone at 44.1 kHz stereo and
# 48 kHz mono (two recordings of each, 2.6 % each); 0.03-0.2 s gave 1.8-3.7 % (mean 2.7 %).
KEEP_SILENCE_S = 0.3
LEAD_S = 0.075
# When an answer is expected (a question pending: `transcribe(reply=True)`), the decoder gets the
# words from their first 30 ms frame (`frame_silence`, the rule before the sample-precise cut):
# short answers are as chaotic to the cut, and every sample-precise rule tried lost answers the
# frame rule hears (of the speech bench's 220 yes / no answers in all its voices, heard as the
# wrong kind: 1 on the frame grid; 12 with 0.075 s before the words' first sample, mostly "not
# that one" as "that's not your one"; 5 with 0.05 s; 3 with 0-0.03 s and the cut after the
# words sample-precise too, one of them en-us-nyc's "exactly" as "undo that").
# The words' first sample: the first within ONSET_SEARCH_FRAMES 30 ms frames before their first
# voiced frame whose magnitude exceeds ONSET_FRACTION of the loudest sample (-26 dB; 8 at least).
ONSET_FRACTION, ONSET_SEARCH_FRAMES = 0.05, 2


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
    frames = pcm[: n * FRAME].astype(np.float64).reshape(n, FRAME) / 32768.0
    db = 10 * np.log10(np.mean(frames**2, axis=1) + 1e-12)
    return bool(db.max() >= MIN_PEAK_DBFS and db.max() - np.percentile(db, 10) >= MIN_DYNAMICS_DB)


def trim_silence(pcm: np.ndarray, keep_s: float = KEEP_SILENCE_S) -> np.ndarray:
    """(N,) int16 16 kHz samples with the silence before and after the words cut to `keep_s`
    (a frame is a word's when it passes `has_speech`'s two rules); unchanged when no frame is.
    pocketsphinx heard "pick up the red carton" for "pick up the red cup" with 0.9 s of silence
    before the words and 0.8 s after them, and "cup" with 0.6 s and 0.8 s (espeak-ng, 150 wpm)."""
    n = len(pcm) // FRAME
    if n == 0:
        return pcm
    voiced = _voiced(pcm, n)
    if len(voiced) == 0:
        return pcm
    keep = round(keep_s * SAMPLE_RATE)
    return pcm[max(0, voiced[0] * FRAME - keep) : min(len(pcm), (voiced[-1] + 1) * FRAME + keep)]


def _voiced(pcm: np.ndarray, n: int) -> np.ndarray:
    """The indices of the first `n` 30 ms frames that are a word's (`has_speech`'s two rules)."""
    frames = pcm[: n * FRAME].astype(np.float64).reshape(n, FRAME) / 32768.0
    db = 10 * np.log10(np.mean(frames**2, axis=1) + 1e-12)
    return np.flatnonzero(db >= max(MIN_PEAK_DBFS, np.percentile(db, 10) + MIN_DYNAMICS_DB))


def onset(pcm: np.ndarray) -> int | None:
    """The index of the words' first sample in (N,) int16 16 kHz samples (`edges`)."""
    found = edges(pcm)
    return None if found is None else found[0]


def edges(pcm: np.ndarray) -> tuple[int, int] | None:
    """The indices of the words' first and last samples in (N,) int16 16 kHz samples: from
    ONSET_SEARCH_FRAMES frames before the first 30 ms frame that is a word's (`trim_silence`'s
    rule) to as many after the last, the first and the last sample whose magnitude exceeds
    ONSET_FRACTION of the loudest one. The same words give the same edges wherever they lie in
    a file or recording (None: no words)."""
    n = len(pcm) // FRAME
    voiced = _voiced(pcm, n) if n else np.zeros(0, np.intp)
    if len(voiced) == 0:
        return None
    size = np.abs(pcm.astype(np.int32))
    low = max(0, int(voiced[0]) - ONSET_SEARCH_FRAMES) * FRAME
    high = min(len(pcm), (int(voiced[-1]) + 1 + ONSET_SEARCH_FRAMES) * FRAME)
    loud = np.flatnonzero(size[low:high] > max(8.0, ONSET_FRACTION * float(size.max())))
    return low + int(loud[0]), low + int(loud[-1])


def even_silence(
    pcm: np.ndarray, before_s: float = LEAD_S, after_s: float = KEEP_SILENCE_S
) -> np.ndarray:
    """(N,) int16 16 kHz samples from `before_s` before the words' first sample to `after_s`
    after their last (`edges`), missing silence made of zeros: one rule, so that a WAV file and
    a recording of the same words give the decoder the same samples. Unchanged when no frame is
    a word's."""
    found = edges(pcm)
    if found is None:
        return pcm
    begin = found[0] - round(before_s * SAMPLE_RATE)
    end = found[1] + 1 + round(after_s * SAMPLE_RATE)
    words = pcm[max(0, begin) : min(len(pcm), end)]
    before, after = max(0, -begin), max(0, end - len(pcm))
    if not (before or after):
        return words
    return np.concatenate([np.zeros(before, pcm.dtype), words, np.zeros(after, pcm.dtype)])


def frame_silence(pcm: np.ndarray, after_s: float = KEEP_SILENCE_S) -> np.ndarray:
    """(N,) int16 16 kHz samples from the words' first 30 ms frame (counted from the first
    sample) to `after_s` after their last, missing silence made of zeros; unchanged when no
    frame is a word's. How an answer is cut (the notes above KEEP_SILENCE_S say why)."""
    n = len(pcm) // FRAME
    voiced = _voiced(pcm, n) if n else np.zeros(0, np.intp)
    if len(voiced) == 0:
        return pcm
    begin, end = (
        int(voiced[0]) * FRAME,
        (int(voiced[-1]) + 1) * FRAME + round(after_s * SAMPLE_RATE),
    )
    words = pcm[begin : min(len(pcm), end)]
    after = max(0, end - len(pcm))
    return np.concatenate([words, np.zeros(after, pcm.dtype)]) if after else words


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
