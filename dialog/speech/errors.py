"""The speech package's error type."""

from dialog.errors import DialogError


class SpeechError(DialogError):
    """Raised with one sentence that says what was wrong with the audio, engine or device."""
