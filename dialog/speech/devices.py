"""The input devices PortAudio sees, and finding one by index or name.

for d in list_inputs(): print(d.line())   # "1 default (ALSA): 32 channels, 44100 Hz"
device = find_input("pulse")               # an index, an exact name, or words of the name
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from types import ModuleType

from dialog.speech.errors import SpeechError

_lock = threading.Lock()
_open_streams = 0  # PortAudio is re-initialised (devices scanned again) only when this is 0


@dataclass(frozen=True)
class InputDevice:
    """One PortAudio input: its index, name, host API, channels and default rate [Hz]."""

    index: int
    name: str
    hostapi: str
    channels: int
    default_rate: int
    is_default: bool = False

    def line(self) -> str:
        mark = " (the default)" if self.is_default else ""
        return (
            f"{self.index} {self.name} ({self.hostapi}): {self.channels} channels, "
            f"{self.default_rate} Hz{mark}"
        )


_ALSA_ERROR = ctypes.CFUNCTYPE(
    None, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p
)
_alsa_quiet = _ALSA_ERROR(lambda *_: None)  # kept: ALSA calls it for as long as we run


def _silence_alsa() -> None:
    """ALSA's own messages ("ALSA lib pcm_pulse.c: ... Unable to create stream") go nowhere:
    what went wrong is said in one sentence instead."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libasound.so.2").snd_lib_error_set_handler(_alsa_quiet)


@contextlib.contextmanager
def quiet_stderr() -> Iterator[None]:
    """File descriptor 2 sent to /dev/null meanwhile: PortAudio prints its failed checks there
    ("Expression ... failed in pa_linux_alsa.c") beside the error it returns."""
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 2)
        os.close(devnull)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def portaudio() -> ModuleType:
    """The sounddevice module, or a SpeechError when PortAudio's library is missing."""
    try:
        import sounddevice as sd
    except OSError as exc:  # sounddevice raises OSError when libportaudio is missing
        raise SpeechError(
            f"PortAudio is missing ({exc}); install libportaudio2 to use the microphone."
        ) from exc
    _silence_alsa()
    return sd


def rescan() -> None:
    """Scans the devices again (one plugged in or an audio server started since), unless a
    stream is open (re-initialising PortAudio would close it)."""
    sd = portaudio()
    with _lock:
        if _open_streams == 0:
            with quiet_stderr():
                sd._terminate()
                sd._initialize()


def stream_opened(delta: int) -> None:
    """Counts the streams this process holds open (+1 on open, -1 on close)."""
    global _open_streams
    with _lock:
        _open_streams += delta


def list_inputs(refresh: bool = True) -> list[InputDevice]:
    """Every device with an input channel (scanned again first unless `refresh` is False)."""
    sd = portaudio()
    if refresh:
        rescan()
    try:
        default = int(sd.default.device[0])
        hostapis = [h["name"] for h in sd.query_hostapis()]
        devices = sd.query_devices()
    except sd.PortAudioError as exc:
        raise SpeechError(f"PortAudio cannot list the audio devices ({exc}).") from exc
    return [
        InputDevice(
            index=i,
            name=str(d["name"]),
            hostapi=hostapis[d["hostapi"]],
            channels=int(d["max_input_channels"]),
            default_rate=int(d["default_samplerate"]),
            is_default=i == default,
        )
        for i, d in enumerate(devices)
        if d["max_input_channels"] > 0
    ]


def describe_inputs(inputs: list[InputDevice]) -> str:
    """ "the inputs are: 0 pulse, 1 default" or "there is no input device"."""
    if not inputs:
        return "there is no input device (no microphone, and no audio server such as PulseAudio)"
    return "the inputs are: " + ", ".join(f"{d.index} {d.name}" for d in inputs)


def find_input(spec: int | str | None = None, refresh: bool = True) -> InputDevice:
    """The input `spec` names: None for the default input, an index ("3" too), an exact name,
    or words that occur in order in exactly one name ("usb mic"). A SpeechError whose first
    sentence names the device and why it cannot be had."""
    inputs = list_inputs(refresh)
    if spec is None or spec == "":
        found = [d for d in inputs if d.is_default]
        if not found:
            raise SpeechError(
                f"there is no default microphone: {describe_inputs(inputs)}; type, or upload a WAV."
            )
        return found[0]
    text = str(spec).strip()
    if text.isdigit():
        found = [d for d in inputs if d.index == int(text)]
        if not found:
            raise SpeechError(
                f"the microphone {text} does not exist or has no input: {describe_inputs(inputs)}."
            )
        return found[0]
    exact = [d for d in inputs if d.name.lower() == text.lower()]
    if len(exact) == 1:
        return exact[0]
    words = text.lower().split()

    def matches(name: str) -> bool:
        pos = 0
        for word in words:
            pos = name.lower().find(word, pos)
            if pos < 0:
                return False
            pos += len(word)
        return True

    found = [d for d in inputs if matches(d.name)]
    if len(found) == 1:
        return found[0]
    why = "no input device matches it" if not found else f"{len(found)} input devices match it"
    raise SpeechError(
        f"the microphone {text!r} is ambiguous or unknown ({why}): "
        f"{describe_inputs(found or inputs)}."
    )
