"""`refground transcribe FILE.wav`: the recognised text of a WAV file (or of the microphone),
on one line.

    refground transcribe cmd.wav                          # pocketsphinx, command grammar
    refground transcribe cmd.wav --seed 3 --json          # weighted towards scene 3's objects
    refground transcribe cmd.wav --grammar free           # open dictation
    refground transcribe yes.wav --reply                  # the answer to "is this it?"
    refground transcribe cmd.wav --asr vosk --vosk-model ~/models/vosk-model-small-en-us-0.15
    refground transcribe --mic                            # until the words end (10 s at most)
    refground transcribe --mic "usb mic" --seconds 5      # that input device, 5 s at most
    refground transcribe --list-mics

Any rate, mono or stereo, PCM or float WAV is converted to 16 kHz mono. A missing or broken
file, or no vosk model where vosk is asked for, is one error line and exit 2. The microphone is
recorded at its own rate and channels and converted the same way; "listening..." goes to stderr
once its samples arrive, and a recording without speech is "I did not hear anything." (exit 2).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dialog.speech import (
    ENGINES,
    GRAMMARS,
    NOT_HEARD,
    Microphone,
    SpeechConfig,
    SpeechError,
    Transcript,
    list_inputs,
    load_wav,
    make_recognizer,
)
from dialog.speech.devices import quiet_stderr


@dataclass(frozen=True)
class TranscribeConfig:
    """The WAV file (or `mic`: the input device, "" the default; recorded until the words end,
    `seconds` at most), the engine and grammar, the scene (seed and object count) that weights
    the grammar, a vosk model folder, and whether a question is open (`reply`)."""

    wav: Path | None = None
    asr: str = "auto"
    grammar: str = "commands"
    seed: int | None = None
    objects: int = 8
    vosk_model: Path | None = None
    reply: bool = False
    mic: str | None = None
    seconds: float = 10.0

    def __post_init__(self) -> None:
        if (self.wav is None) == (self.mic is None):
            raise SpeechError("give either a WAV file or --mic (not both).")
        if not 0.5 <= self.seconds <= 120:
            raise SpeechError(f"--seconds must be from 0.5 to 120, got {self.seconds}.")


def record(device: str, seconds: float) -> np.ndarray:
    """(N,) int16 16 kHz samples from the microphone `device` ("" the default) until the words
    end or `seconds` pass; NOT_HEARD as a SpeechError when nothing was said."""
    mic = Microphone(device or None)
    try:
        mic.open()
        if not mic.wait_live():
            raise SpeechError(mic.problem or f"{mic.name} sends no sound.")
        print(f"listening... ({mic.name}, {mic.rate} Hz)", file=sys.stderr, flush=True)
        with quiet_stderr():  # PortAudio's own lines when a device fails; ours says it
            audio = mic.record(seconds)
            heard = mic.heard
            mic.close()
    finally:
        mic.close()
    if not heard:
        raise SpeechError(NOT_HEARD)
    return audio


def scene_objects(seed: int, objects: int) -> tuple[tuple[str, str], ...]:
    """(category, colour) of each object of scene `seed`, from its scene.json record."""
    from app.bridge.frames import render_seed

    record = render_seed(seed, objects)[1]
    return tuple((o["category"], o["color"]) for o in record["objects"])


def transcribe(cfg: TranscribeConfig) -> Transcript:
    """Load, convert and decode the file (the audio is read first: a bad file fails fast), or
    the recording (the recogniser is loaded first: the words are decoded as soon as they end)."""
    audio = load_wav(cfg.wav) if cfg.wav is not None else None
    scene = scene_objects(cfg.seed, cfg.objects) if cfg.seed is not None else ()
    speech = SpeechConfig(asr=cfg.asr, grammar=cfg.grammar, vosk_model=cfg.vosk_model, scene=scene)
    recognizer = make_recognizer(speech)
    if audio is None:
        assert cfg.mic is not None
        audio = record(cfg.mic, cfg.seconds)
    return recognizer.transcribe(audio, reply=cfg.reply)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "transcribe",
        help="print the recognised text of a WAV file or of the microphone",
        description="Decodes a WAV file (converted to 16 kHz mono) against the command grammar "
        "built from the command forms and the grounding vocabulary, or with open dictation.",
    )
    parser.add_argument("wav", type=Path, nargs="?", metavar="FILE.wav", help="the audio file")
    parser.add_argument(
        "--mic",
        nargs="?",
        const="",
        metavar="DEVICE",
        help="record from the microphone instead (the default input, or DEVICE: an index or "
        "words of its name, see --list-mics) until the words end",
    )
    parser.add_argument(
        "--seconds", type=float, default=10.0, help="with --mic: record this long at most (10)"
    )
    parser.add_argument("--list-mics", action="store_true", help="print the input devices")
    parser.add_argument(
        "--asr", choices=ENGINES, default="auto", help="engine (auto: vosk if a model is found)"
    )
    parser.add_argument("--grammar", choices=GRAMMARS, default="commands")
    parser.add_argument("--seed", type=int, help="weight the grammar towards this scene's objects")
    parser.add_argument("--objects", type=int, help="objects in the --seed scene (8)")
    parser.add_argument(
        "--vosk-model", type=Path, metavar="DIR", help="an unpacked vosk model (else $VOSK_MODEL)"
    )
    parser.add_argument(
        "--reply",
        action="store_true",
        help="the robot has asked a question: what is not heard as a pick or place command is "
        "decoded again as an answer, a correction or a control word",
    )
    parser.add_argument("--json", action="store_true", help="print the transcript as JSON")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.list_mics:
        inputs = list_inputs()
        if not inputs:
            raise SpeechError("there is no input device (no microphone, and no audio server).")
        print("\n".join(d.line() for d in inputs))
        return 0
    if args.objects is not None and args.seed is None:
        raise SpeechError("--objects goes with --seed: it is the object count of that scene.")
    cfg = TranscribeConfig(
        wav=args.wav,
        asr=args.asr,
        grammar=args.grammar,
        seed=args.seed,
        objects=8 if args.objects is None else args.objects,
        vosk_model=args.vosk_model,
        reply=args.reply,
        mic=args.mic,
        seconds=args.seconds,
    )
    result = transcribe(cfg)
    print(json.dumps(result.to_json()) if args.json else result.text)
    return 0
