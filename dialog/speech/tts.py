"""Speech out through espeak-ng: spoken replies (`speak`) and test speech (`synthesize`).

speak("Do you mean the red cup?")            # a reason string back when it cannot speak
audio = synthesize("pick up the red cup", voice="en-gb-x-rp", rate=170)
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from dialog.speech.audio import SAMPLE_RATE, load_wav
from dialog.speech.errors import SpeechError

ESPEAK = "espeak-ng"
SOX = "sox"
# Set to 0 to silence `speak` (the tests do; the app may offer it as a switch).
SPEAK_ENV = "REFGROUND_SPEAK"


def speak(text: str, voice: str = "en-us", rate: int = 160, program: str = ESPEAK) -> str | None:
    """Say `text` aloud in the background through espeak-ng; None when it was started, else
    the reason it was not (espeak-ng missing, switched off by REFGROUND_SPEAK=0, no text)."""
    started = start_speaking(text, voice, rate, program)
    return started if isinstance(started, str) else None


def start_speaking(
    text: str, voice: str = "en-us", rate: int = 160, program: str = ESPEAK
) -> subprocess.Popen | str:
    """`speak`, returning the espeak-ng process (it ends when the words have been played), or
    the reason nothing was started."""
    if os.environ.get(SPEAK_ENV, "1") == "0":
        return f"spoken replies are off ({SPEAK_ENV}=0)."
    if not text.strip():
        return "nothing to say."
    exe = shutil.which(program)
    if exe is None:
        return f"{program} is not installed (apt-get install espeak-ng), so replies are not spoken."
    return subprocess.Popen(
        [exe, "-v", voice, "-s", str(rate), "--", text],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def synthesize(text: str, voice: str = "en-us", rate: int = 160) -> np.ndarray:
    """(N,) int16 16 kHz mono speech of `text` made by espeak-ng (`voice`, `rate` words per
    minute), converted to 16 kHz mono 16-bit by sox when it is installed (else scipy)."""
    exe = shutil.which(ESPEAK)
    if exe is None:
        raise SpeechError(f"{ESPEAK} is not installed (apt-get install espeak-ng).")
    with tempfile.TemporaryDirectory(prefix="refground-tts-") as tmp:
        raw, out = Path(tmp) / "raw.wav", Path(tmp) / "16k.wav"
        done = subprocess.run(
            [exe, "-v", voice, "-s", str(rate), "-w", str(raw), "--", text],
            capture_output=True,
            text=True,
        )
        if done.returncode != 0 or not raw.is_file():
            raise SpeechError(
                f"{ESPEAK} could not speak with voice {voice!r}: {done.stderr.strip()}"
            )
        sox = shutil.which(SOX)
        if sox is None:
            return load_wav(raw)
        # -D: no dither, so the same text gives the same samples (with sox's default dither,
        # "nope" at 170 wpm was heard as "no the cup" in 8 of 40 syntheses).
        args = [sox, "-q", "-V1", "-D", str(raw), "-r", str(SAMPLE_RATE), "-c", "1", "-b", "16"]
        subprocess.run([*args, str(out)], check=True, capture_output=True)
        return load_wav(out)
