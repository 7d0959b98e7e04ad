"""A virtual microphone on a real audio stack: a private PulseAudio daemon whose default source
is the monitor of a null sink, so that what is played into the sink is what the microphone
hears. For the tests and the microphone bench (Debian: pulseaudio, libasound2-plugins, so that
PortAudio's ALSA "default" device reaches it).

with VirtualMic(rate=48_000, channels=2) as vm:   # this process's audio now goes through it
    mic = Microphone(); mic.open(); mic.wait_live()
    vm.say("pick up the red cup")                  # espeak-ng into the sink; returns when played
    vm.play(samples)                               # (N,) int16 16 kHz

The daemon listens on a unix socket in its own runtime folder only (no network module is
loaded), exits on its own after `exit_idle_s` without clients, and is sent SIGTERM if the
process that started it dies; leaving the block stops it and restores the environment.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import shutil
import signal
import subprocess
import tempfile
import time
from math import gcd
from pathlib import Path
from types import TracebackType

import numpy as np

from dialog.speech.audio import SAMPLE_RATE
from dialog.speech.errors import SpeechError
from dialog.speech.tts import synthesize

PULSEAUDIO = "pulseaudio"
SINK = "refground_mic"
_ENV = ("PULSE_SERVER", "PULSE_RUNTIME_PATH", "PULSE_STATE_PATH", "PULSE_SINK", "PULSE_SOURCE")


def spoken_words(text: str, voice: str = "en-us", rate: int = 160) -> np.ndarray:
    """espeak-ng's (N,) int16 16 kHz speech of `text` with its trailing silence cut, so that
    the sound ends with the last word."""
    audio = synthesize(text, voice=voice, rate=rate)
    loud = np.flatnonzero(np.abs(audio) > 64)
    return audio[: loud[-1] + 1] if len(loud) else audio


def where_is(recording: np.ndarray, words: np.ndarray) -> tuple[int, float]:
    """Where in (N,) int16 `recording` the samples of `words` (16 kHz both) correlate best, and
    their normalised correlation there ((0, 0.0) when the recording is shorter or `words`
    silent)."""
    from scipy.signal import fftconvolve

    r, w = recording.astype(np.float64), words.astype(np.float64)
    if len(r) < len(w) or not w.any():
        return 0, 0.0
    corr = fftconvolve(r, w[::-1], mode="valid")
    at = int(np.argmax(corr))
    denom = np.linalg.norm(r[at : at + len(w)]) * np.linalg.norm(w)
    return at, float(corr[at] / denom) if denom > 0 else 0.0


def holds_all_of(recording: np.ndarray, words: np.ndarray) -> bool:
    """Whether (N,) int16 `recording` holds the whole of `words` (16 kHz both): where the
    words correlate best, the recording goes on to their last sample and matches them there
    (normalised correlation above 0.9; a gap or a lost end falls far below)."""
    return where_is(recording, words)[1] > 0.9


def _die_with_parent() -> None:  # runs in the child between fork and exec
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


class VirtualMic:
    """The daemon and its null sink `SINK` at `rate` Hz with `channels` channels."""

    def __init__(self, rate: int = 48_000, channels: int = 2, exit_idle_s: int = 30) -> None:
        self.rate, self.channels, self.exit_idle_s = rate, channels, exit_idle_s
        self.dir: Path | None = None
        self._daemon: subprocess.Popen | None = None
        self._saved: dict[str, str | None] = {}
        self._module: str | None = None

    @property
    def socket(self) -> Path:
        assert self.dir is not None, "the virtual microphone is not started"
        return self.dir / "native"

    def env(self) -> dict[str, str]:
        """The environment that points PulseAudio's clients (and ALSA's pulse plugin) here."""
        assert self.dir is not None, "the virtual microphone is not started"
        return {
            "PULSE_SERVER": f"unix:{self.socket}",
            "PULSE_RUNTIME_PATH": str(self.dir / "runtime"),
            "PULSE_STATE_PATH": str(self.dir / "state"),
        }

    def start(self) -> VirtualMic:
        """Starts the daemon; one SpeechError sentence when it cannot start."""
        exe = shutil.which(PULSEAUDIO)
        if exe is None:
            raise SpeechError(f"{PULSEAUDIO} is not installed (apt-get install pulseaudio).")
        self.dir = Path(tempfile.mkdtemp(prefix="refground-pulse-"))
        for sub in ("runtime", "state"):
            (self.dir / sub).mkdir(mode=0o700)
        script = self.dir / "default.pa"
        script.write_text(
            f"load-module module-native-protocol-unix auth-anonymous=1 socket={self.socket}\n"
            f"load-module module-null-sink sink_name={SINK} rate={self.rate} "
            f"channels={self.channels}\n"
            f"set-default-sink {SINK}\nset-default-source {SINK}.monitor\n"
        )
        env = {**os.environ, **self.env(), "HOME": str(self.dir)}
        log = self.dir / "pulseaudio.log"
        self._daemon = subprocess.Popen(
            [
                exe,
                "-n",
                "-F",
                str(script),
                "--daemonize=no",
                "--use-pid-file=no",
                f"--exit-idle-time={self.exit_idle_s}",
                "--disable-shm=yes",
                "--realtime=no",
                "--high-priority=no",
                "--log-target=stderr",
                "--log-level=error",
            ],  # fmt: skip
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=log.open("wb"),
            preexec_fn=_die_with_parent,
        )
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            if self._daemon.poll() is not None:
                break
            if self.socket.exists() and self._pactl("info", check=False).returncode == 0:
                self._saved = {k: os.environ.get(k) for k in _ENV}
                os.environ.update(self.env())
                return self
            time.sleep(0.05)
        why = log.read_text(errors="replace").strip().splitlines()[-1:] or ["no reply in 10 s"]
        self.stop()
        raise SpeechError(f"PulseAudio could not start: {why[0]}")

    def _pactl(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        return subprocess.run(
            ["pactl", *args],
            env={**os.environ, **self.env()},
            capture_output=True,
            text=True,
            check=check,
            timeout=10,
        )

    def play(
        self, audio: np.ndarray, rate: int = SAMPLE_RATE, wait: bool = True
    ) -> subprocess.Popen:
        """Plays (N,) int16 mono samples at `rate` into the sink (pacat); with `wait`, returns
        once the sound has been played. They are brought to the sink's rate here (scipy's
        polyphase filter), so that the daemon does not resample them with its own default
        (speex-float-1), which a voice in front of a real microphone never goes through."""
        assert self.dir is not None, "the virtual microphone is not started"
        if rate != self.rate:
            from scipy.signal import resample_poly

            g = gcd(rate, self.rate)
            x = resample_poly(np.asarray(audio, np.float64), self.rate // g, rate // g)
            audio, rate = np.clip(np.round(x), -32768, 32767).astype(np.int16), self.rate
        proc = subprocess.Popen(
            [
                "pacat",
                "--playback",
                "--raw",
                "--format=s16le",
                f"--rate={rate}",
                "--channels=1",
                f"--device={SINK}",
                "--latency-msec=250",
            ],  # fmt: skip
            env={**os.environ, **self.env()},
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )  # 250 ms ahead: at 20 ms a loaded machine let the sink run dry (gaps inside words)
        assert proc.stdin is not None
        proc.stdin.write(np.asarray(audio, "<i2").tobytes())
        proc.stdin.close()
        if wait:
            proc.wait(timeout=60)
        return proc

    def say(self, text: str, voice: str = "en-us", rate: int = 160) -> np.ndarray:
        """Plays espeak-ng's `text` into the sink, returning once it has been played; the
        samples played (16 kHz, `spoken_words`)."""
        audio = spoken_words(text, voice, rate)
        self.play(audio)
        return audio

    def playing(self) -> int:
        """How many streams play into the daemon now (espeak-ng's voice, `play`)."""
        return len(self._pactl("list", "short", "sink-inputs").stdout.splitlines())

    def unplug(self) -> None:
        """Removes the null sink and its monitor: the microphone vanishes."""
        self._pactl("unload-module", "module-null-sink")

    def stop(self) -> None:
        """Stops the daemon, restores the environment, removes its folder."""
        for key, value in self._saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        self._saved = {}
        daemon, self._daemon = self._daemon, None
        if daemon is not None and daemon.poll() is None:
            daemon.terminate()
            try:
                daemon.wait(timeout=5)
            except subprocess.TimeoutExpired:
                daemon.kill()
                daemon.wait()
        if self.dir is not None:
            shutil.rmtree(self.dir, ignore_errors=True)
            self.dir = None

    def __enter__(self) -> VirtualMic:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()
