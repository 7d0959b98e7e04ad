"""`refground transcribe FILE.wav`: the recognised text of a WAV file, on one line.

    refground transcribe cmd.wav                          # pocketsphinx, command grammar
    refground transcribe cmd.wav --seed 3 --json          # weighted towards scene 3's objects
    refground transcribe cmd.wav --grammar free           # open dictation
    refground transcribe yes.wav --reply                  # the answer to "is this it?"
    refground transcribe cmd.wav --asr vosk --vosk-model ~/models/vosk-model-small-en-us-0.15

Any rate, mono or stereo, PCM or float WAV is converted to 16 kHz mono. A missing or broken
file, or no vosk model where vosk is asked for, is one error line and exit 2.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

from dialog.speech import (
    ENGINES,
    GRAMMARS,
    SpeechConfig,
    SpeechError,
    Transcript,
    load_wav,
    make_recognizer,
)


@dataclass(frozen=True)
class TranscribeConfig:
    """The WAV file, the engine and grammar, the scene (seed and object count) that weights
    the grammar, a vosk model folder, and whether a question is open (`reply`)."""

    wav: Path
    asr: str = "auto"
    grammar: str = "commands"
    seed: int | None = None
    objects: int = 8
    vosk_model: Path | None = None
    reply: bool = False


def scene_objects(seed: int, objects: int) -> tuple[tuple[str, str], ...]:
    """(category, colour) of each object of scene `seed`, from its scene.json record."""
    from app.frames import render_seed

    record = render_seed(seed, objects)[1]
    return tuple((o["category"], o["color"]) for o in record["objects"])


def transcribe(cfg: TranscribeConfig) -> Transcript:
    """Load, convert and decode the file (the audio is read first: a bad file fails fast)."""
    audio = load_wav(cfg.wav)
    scene = scene_objects(cfg.seed, cfg.objects) if cfg.seed is not None else ()
    speech = SpeechConfig(asr=cfg.asr, grammar=cfg.grammar, vosk_model=cfg.vosk_model, scene=scene)
    return make_recognizer(speech).transcribe(audio, reply=cfg.reply)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "transcribe",
        help="print the recognised text of a WAV file",
        description="Decodes a WAV file (converted to 16 kHz mono) against the command grammar "
        "built from the command forms and the grounding vocabulary, or with open dictation.",
    )
    parser.add_argument("wav", type=Path, metavar="FILE.wav", help="the audio file")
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
    )
    result = transcribe(cfg)
    print(json.dumps(result.to_json()) if args.json else result.text)
    return 0
