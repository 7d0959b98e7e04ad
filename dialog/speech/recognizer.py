"""The one interface both engines implement, and the choice between them.

rec = make_recognizer(SpeechConfig(asr="auto", scene=(("cup", "red"),)))
print(rec.transcribe(load_wav("command.wav")).text)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from dialog.speech.errors import SpeechError

ENGINES = ("auto", "pocketsphinx", "vosk")
GRAMMARS = ("commands", "free")


@dataclass(frozen=True)
class Transcript:
    """What an engine heard: `text` lower case ("" for nothing), the engine and grammar used,
    the audio's length [s] and the decoding time [ms]."""

    text: str
    engine: str
    grammar: str
    audio_s: float
    decode_ms: float

    def to_json(self) -> dict:
        """The `refground transcribe --json` object."""
        return asdict(self)


class Recognizer(Protocol):
    """A speech recogniser: 16 kHz mono audio in, a Transcript out."""

    engine: str
    grammar: str

    def transcribe(self, audio: np.ndarray, reply: bool = False) -> Transcript:
        """Decode one utterance: (N,) int16 or float32 [-1, 1] samples, 16 kHz mono. `reply`:
        a question is pending (an answer is likely; a command is still heard)."""
        ...

    def set_scene(self, scene: Sequence[tuple[str, str]]) -> None:
        """Weight the command grammar towards these (category, colour) objects."""
        ...


@dataclass(frozen=True)
class SpeechConfig:
    """Which engine and grammar; `vosk_model` a model folder (else VOSK_MODEL or the usual
    places); `scene` (category, colour) pairs that weight the command grammar."""

    asr: str = "auto"
    grammar: str = "commands"
    vosk_model: str | Path | None = None
    scene: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if self.asr not in ENGINES:
            raise SpeechError(f"unknown speech engine {self.asr!r}; valid: {', '.join(ENGINES)}.")
        if self.grammar not in GRAMMARS:
            raise SpeechError(f"unknown grammar {self.grammar!r}; valid: {', '.join(GRAMMARS)}.")


def make_recognizer(config: SpeechConfig | None = None) -> Recognizer:
    """The engine `config.asr` names; "auto" takes vosk when a model is found, else
    pocketsphinx. Its transcripts' words that sound alike ("bowl" and "ball" in Scotland and
    the Caribbean) are judged on the scene (`dialog.speech.scene_words`). Errors (no vosk model
    where vosk is asked for, ...) are SpeechErrors."""
    config = config or SpeechConfig()
    # Imported here: the engines' modules import Transcript from this one.
    from dialog.speech.scene_words import SceneJudged
    from dialog.speech.sphinx import PocketSphinxRecognizer
    from dialog.speech.vosk_engine import VoskRecognizer, find_vosk_model

    engine: Recognizer
    if config.asr != "pocketsphinx":
        model = find_vosk_model(config.vosk_model, required=config.asr == "vosk")
        if model is not None:
            engine = VoskRecognizer(model, config.grammar, config.scene)
            return SceneJudged(engine, config.scene)
    engine = PocketSphinxRecognizer(config.grammar, config.scene)
    return SceneJudged(engine, config.scene)
