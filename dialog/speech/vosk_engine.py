"""vosk, used when a vosk model folder is found: `--vosk-model DIR`, else `VOSK_MODEL`, else
the first English model in the usual places (VOSK_MODEL_DIRS).

    rec = VoskRecognizer(find_vosk_model(None), "commands")

Written against vosk's documented Python API (vosk-api python/vosk/__init__.py): `Model(path)`,
`KaldiRecognizer(model, rate, grammar_json)` where the grammar is a JSON list of phrases (vosk
estimates a bigram model from them; "[unk]" lets words outside them through), then
`AcceptWaveform(bytes)` and `FinalResult()` -> JSON with "text".
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np

from dialog.speech.audio import SAMPLE_RATE, even_silence, has_speech, to_pcm16
from dialog.speech.errors import SpeechError
from dialog.speech.grammar import build_grammar
from dialog.speech.recognizer import Transcript

ENV = "VOSK_MODEL"
# Where vosk's own Model(model_name=...) looks (vosk-api python/vosk/__init__.py MODEL_DIRS),
# and the Debian-style /usr/share/vosk/models.
VOSK_MODEL_DIRS: tuple[Path, ...] = (
    Path.home() / ".cache" / "vosk",
    Path("/usr/share/vosk/models"),
    Path("/usr/share/vosk"),
)


def is_vosk_model(path: Path) -> bool:
    """Whether `path` holds an unpacked vosk model, by the files vosk's Model checks for
    (vosk-api src/model.cc): `am/final.mdl` and `conf/model.conf`, or in older models
    `final.mdl` and `mfcc.conf`."""
    v2 = (path / "am" / "final.mdl").is_file() and (path / "conf" / "model.conf").is_file()
    return v2 or ((path / "final.mdl").is_file() and (path / "mfcc.conf").is_file())


def _where(search: Sequence[Path]) -> str:
    folders = ", ".join(str(d) for d in search)
    return f"--vosk-model DIR, ${ENV}, or an unpacked vosk-model-*en* folder in {folders}"


def find_vosk_model(
    explicit: str | Path | None,
    env: Mapping[str, str] | None = None,
    search: Sequence[Path] | None = None,
    required: bool = True,
) -> Path | None:
    """The vosk model folder to use: `explicit`, else $VOSK_MODEL, else the first
    `vosk-model*` folder with "en" in its name under `search`. A folder named but not a model
    is an error; none found is an error naming the places looked in when `required`, else None.
    `search` defaults to VOSK_MODEL_DIRS."""
    env = os.environ if env is None else env
    search = VOSK_MODEL_DIRS if search is None else search
    for given, how in ((explicit, "--vosk-model"), (env.get(ENV), f"${ENV}")):
        if given:
            path = Path(given).expanduser()
            if not path.is_dir():
                raise SpeechError(f"{how} {path} is not a folder; give an unpacked vosk model.")
            if not is_vosk_model(path):
                raise SpeechError(
                    f"{how} {path} is not a vosk model (no am/final.mdl with conf/model.conf); "
                    "unpack a model from https://alphacephei.com/vosk/models there."
                )
            return path
    for folder in search:
        if folder.is_dir():
            for path in sorted(folder.glob("vosk-model*")):
                if "-en" in path.name and is_vosk_model(path):
                    return path
    if required:
        raise SpeechError(f"no vosk model found; give one with {_where(search)}.")
    return None


@contextlib.contextmanager
def _captured_stderr(sink: list[str]) -> Iterator[None]:
    """Collect what C code writes to file descriptor 2 (Kaldi logs its errors there even at
    log level -1) into `sink`, so a failure is reported as one line of ours."""
    with tempfile.TemporaryFile(mode="w+") as tmp:
        saved = os.dup(2)
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            sink.extend(line.strip() for line in tmp if line.strip())


class VoskRecognizer:
    """A vosk Model and, per utterance, a KaldiRecognizer over the grammar's phrase list."""

    engine = "vosk"

    def __init__(
        self, model_dir: Path, grammar: str = "commands", scene: Sequence[tuple[str, str]] = ()
    ) -> None:
        try:
            import vosk
        except (ImportError, OSError) as exc:
            raise SpeechError(
                f"vosk is not installed or cannot load ({exc}); pip install vosk."
            ) from exc
        vosk.SetLogLevel(-1)
        log: list[str] = []
        try:
            with _captured_stderr(log):
                self._model = vosk.Model(str(model_dir))
        except Exception as exc:  # vosk raises a bare Exception("Failed to create a model")
            why = log[-1].split(") ", 1)[-1] if log else str(exc)
            raise SpeechError(f"vosk could not load the model in {model_dir}: {why}") from exc
        self._vosk = vosk
        self.grammar = grammar
        self.phrases: list[str] | None = None
        self.set_scene(scene)

    def can_say(self, word: str) -> bool:
        """Whether the model's word list has `word` (vosk_model_find_word gives -1 if not)."""
        return self._model.vosk_model_find_word(word) != -1

    def set_scene(self, scene: Sequence[tuple[str, str]]) -> None:
        """Use the command phrases weighted towards these (category, colour) objects."""
        if self.grammar == "commands":
            self.phrases = build_grammar(scene=scene, can_say=self.can_say).phrases()

    def transcribe(self, audio: np.ndarray, reply: bool = False) -> Transcript:
        """Decode one whole utterance: (N,) int16 or float32 [-1, 1] samples at 16 kHz.
        The silence around the words is evened out as pocketsphinx's is (`even_silence`).
        `reply` changes nothing here: vosk's phrase list is a bigram model over commands and
        answers together, not a grammar that must match whole (pocketsphinx's second pass)."""
        pcm = to_pcm16(audio)
        start = time.perf_counter()
        text = self._decode(even_silence(pcm)) if has_speech(pcm) else ""
        return Transcript(
            text=text,
            engine=self.engine,
            grammar=self.grammar,
            audio_s=round(len(pcm) / SAMPLE_RATE, 3),
            decode_ms=round(1000 * (time.perf_counter() - start), 1),
        )

    def _decode(self, pcm: np.ndarray) -> str:
        if self.phrases is None:
            rec = self._vosk.KaldiRecognizer(self._model, SAMPLE_RATE)
        else:
            rec = self._vosk.KaldiRecognizer(self._model, SAMPLE_RATE, json.dumps(self.phrases))
        rec.AcceptWaveform(pcm.tobytes())
        text = json.loads(rec.FinalResult()).get("text", "")
        return " ".join(w for w in text.split() if w != "[unk]")
