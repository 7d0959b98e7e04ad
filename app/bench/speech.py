"""Speech recognition floors on speech made by espeak-ng: word error rate of commands about
seeded scenes' objects, yes/no answers, and decoding time of a 3-second utterance.

    python -m app.bench.speech                 # prints the report and the floors
    python -m app.bench.speech --first-seed 6  # scenes 6-11
    refground bench --suite speech

The commands are the command forms of `dialog.speech.grammar` filled with descriptions of each
scene's objects (their scene.json category, colour, size and image position); each is spoken
by one of several espeak-ng voices at 140-190 words a minute, converted to 16 kHz by sox, and
decoded against the command grammar weighted towards that scene, its words that sound alike
judged on the scene (`dialog.speech.scene_words`). WER is measured against the words spoken.
A yes/no answer counts as recognised when it is heard as an answer of the same kind ("yeah"
as "yes"). Decoding time is the median over the commands 2.5-3.5 s long of the
decoder's CPU time (thread time: what decoding itself takes, whatever else the shared cores
run), with its wall time and the load beside it.
"""

from __future__ import annotations

import argparse
import math
import os
import random
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass

import jiwer

from dialog.speech import (
    COMBINED_FORMS,
    NO,
    NO_FORMS,
    NOUNS,
    PICK_FORMS,
    PLACE_FORMS,
    YES,
    YES_FORMS,
    Recognizer,
    SpeechConfig,
    make_recognizer,
    synthesize,
)

WER_FLOOR, YES_NO_FLOOR, DECODE_S_FLOOR = 0.10, 0.98, 0.5
# Issue 33: other accents' floor, on the same commands spoken by each of ACCENTS.
ACCENT_WER_FLOOR = 0.12
# espeak-ng voices, US and British (the engine's model is US English): en-us, two of its male and
# two of its female variants, and received pronunciation. Other accents fared worse (word error
# rate on 24 commands: en 11 %, en-us-nyc 12 %, en-gb-x-rp+f2 14 %, en-us+m2 21 %).
VOICES = ("en-us", "en-us+m1", "en-us+m3", "en-us+f2", "en-us+f3", "en-gb-x-rp")
RATES = (140, 150, 160, 170, 180, 190)
# espeak-ng's voices of other accents (issue 33): its default British English "en", New York
# City, Scottish and Caribbean English. Each says every command of the US/British row, at the
# same rate, and every yes/no answer (espeak-ng voices, not people).
ACCENTS = ("en", "en-us-nyc", "en-gb-scotland", "en-029")
SIZE_WORDS = {"small": ("small", "little"), "medium": ("medium",), "large": ("large", "big")}
CONTAINERS = ("bowl", "plate", "box", "cup", "mug")
SEEDS = (0, 1, 2, 3, 4, 5)


def _centre_x(obj: dict) -> float:
    return 0.5 * (obj["box"][0] + obj["box"][2])


def _noun(obj: dict, rng: random.Random) -> str:
    names = NOUNS[obj["category"]]
    return names[0] if rng.random() < 0.7 else rng.choice(names)


def _plain(obj: dict, rng: random.Random) -> str:
    """ "the red cup", "the small red cup" or "the cup"."""
    words = ["the"]
    if rng.random() < 0.3:
        words.append(rng.choice(SIZE_WORDS[obj["size"]]))
    if rng.random() < 0.85:
        words.append(obj["color"])
    return " ".join([*words, _noun(obj, rng)])


def spoken_name(obj: dict, objects: Sequence[dict], rng: random.Random) -> str:
    """A spoken description of scene.json object `obj` among `objects`: its words, and where
    it is in the image (left/right from the user's side, CONTRACT.md)."""
    others = [o for o in objects if o["id"] != obj["id"]]
    same = sorted(
        (o for o in objects if o["category"] == obj["category"]), key=_centre_x
    )  # fmt: skip
    side = "left" if _centre_x(obj) < 320 else "right"
    kind = rng.choice(("plain", "plain", "side", "relation", "extreme", "ordinal", "one", "you"))
    if kind == "side":
        return f"{_plain(obj, rng)} on the {side}"
    if kind == "relation" and others:
        other = rng.choice(others)
        if rng.random() < 0.2 and len(others) > 1:
            third = rng.choice([o for o in others if o is not other])
            return f"{_plain(obj, rng)} between {_plain(other, rng)} and {_plain(third, rng)}"
        rel = "left of" if _centre_x(obj) < _centre_x(other) else "right of"
        rel = rng.choice((rel, f"to the {rel}", "next to", "near", "behind", "in front of"))
        return f"{_plain(obj, rng)} {rel} {_plain(other, rng)}"
    if kind == "extreme" and len(same) > 1:
        word = "leftmost" if same[0] is obj else "rightmost" if same[-1] is obj else "middle"
        return f"the {word} {_noun(obj, rng)}"
    if kind == "ordinal" and 1 < len(same) <= 5:
        i = same.index(obj)
        ordinal, edge = (i, "left") if i < len(same) / 2 else (len(same) - 1 - i, "right")
        word = ("first", "second", "third", "fourth", "fifth")[ordinal]
        return f"the {word} {_noun(obj, rng)} from the {edge}"
    if kind == "one":
        return f"the {obj['color']} one"
    if kind == "you":
        return f"{_plain(obj, rng)} on your {side}"
    return _plain(obj, rng)


def scene_commands(objects: Sequence[dict], n: int, rng: random.Random) -> list[str]:
    """`n` commands about these scene.json objects: pick, place and combined forms."""
    targets = [o for o in objects if o["category"] in CONTAINERS] or list(objects)
    out = []
    for _ in range(n):
        form = rng.choice((*PICK_FORMS, *PICK_FORMS, *PLACE_FORMS, *COMBINED_FORMS))
        x, y = rng.choice(objects), rng.choice(targets)
        out.append(form.format(x=spoken_name(x, objects, rng), y=spoken_name(y, objects, rng)))
    return out


@dataclass(frozen=True)
class Utterance:
    """What was spoken, by which voice and rate, what was heard, the audio length [s], and the
    decoder's wall and CPU (thread) time [ms]."""

    spoken: str
    heard: str
    voice: str
    rate: int
    audio_s: float
    decode_ms: float
    cpu_ms: float


@dataclass(frozen=True)
class SpeechReport:
    """The decoded commands and answers, the engine, the voices, how many scenes, the load."""

    commands: list[Utterance]
    answers: list[Utterance]
    engine: str
    voices: tuple[str, ...]
    scenes: int
    load: float
    # One report per accent of ACCENTS: the same commands and answers in that voice.
    accents: tuple[SpeechReport, ...] = ()

    @property
    def wer(self) -> float:
        """Word error rate of all commands together (jiwer: edits / words spoken)."""
        return float(jiwer.wer([u.spoken for u in self.commands], [u.heard for u in self.commands]))

    @property
    def yes_no_rate(self) -> float:
        """Answers heard as an answer of the same kind ("yeah" as "yes" counts)."""
        return sum(_answer_kind(u.heard) == _answer_kind(u.spoken) for u in self.answers) / len(
            self.answers
        )

    @property
    def answers_exact(self) -> float:
        return sum(u.heard == u.spoken for u in self.answers) / len(self.answers)

    def three_seconds(self) -> list[Utterance]:
        """The commands 2.5-3.5 s long (the decoding-time floor is about 3-second utterances)."""
        return [u for u in self.commands if 2.5 <= u.audio_s <= 3.5]


def _answer_kind(text: str) -> str | None:
    return "yes" if text in YES_FORMS else "no" if text in NO_FORMS else None


def _decode(rec: Recognizer, text: str, voice: str, rate: int, reply: bool = False) -> Utterance:
    audio = synthesize(text, voice=voice, rate=rate)
    cpu = time.thread_time()
    t = rec.transcribe(audio, reply=reply)
    cpu_ms = 1000 * (time.thread_time() - cpu)
    return Utterance(text, t.text, voice, rate, t.audio_s, t.decode_ms, cpu_ms)


def bench_speech(
    seeds: Sequence[int] = SEEDS,
    objects: int = 8,
    per_scene: int = 6,
    config: SpeechConfig | None = None,
    seed: int = 0,
    voices: Sequence[str] = VOICES,
    answer_rates: int = 2,
    accents: Sequence[str] = ACCENTS,
) -> SpeechReport:
    """Commands about `seeds`' scenes (`per_scene` each), each spoken by a voice and rate drawn
    from `voices` x RATES, and every yes/no answer in every voice at `answer_rates` rates,
    decoded by the configured engine. Then, for each of `accents`, the same commands at the
    same rates in that voice, and every answer at `answer_rates` rates (drawn by a generator
    of their own, so the first row's draws are those of a bench without accents)."""
    from app.bridge.frames import render_seed

    rng = random.Random(seed)
    config = config or SpeechConfig()
    rec = make_recognizer(config)
    commands: list[Utterance] = []
    scenes: list[tuple[list[tuple[str, str]], list[tuple[str, int]]]] = []
    for scene_seed in seeds:
        record = render_seed(scene_seed, objects)[1]["objects"]
        scene = [(o["category"], o["color"]) for o in record]
        rec.set_scene(scene)
        spoken = []
        for text in scene_commands(record, per_scene, rng):
            voice, rate = rng.choice(voices), rng.choice(RATES)
            commands.append(_decode(rec, text, voice, rate))
            spoken.append((text, rate))
        scenes.append((scene, spoken))
    rec.set_scene(())
    answers = [
        _decode(rec, text, voice, rate, reply=True)  # as the app hears them: a question is open
        for text in (*YES, *NO)
        for voice in voices
        for rate in rng.sample(RATES, answer_rates)
    ]
    load = os.getloadavg()[0]
    rows = []
    answer_rng = random.Random(seed + 1)
    for accent in accents:
        said: list[Utterance] = []
        for scene, spoken in scenes:
            rec.set_scene(scene)
            said += [_decode(rec, text, accent, rate) for text, rate in spoken]
        rec.set_scene(())
        heard = [
            _decode(rec, text, accent, rate, reply=True)
            for text in (*YES, *NO)
            for rate in answer_rng.sample(RATES, answer_rates)
        ]
        rows.append(SpeechReport(said, heard, rec.engine, (accent,), len(seeds), load))
    return SpeechReport(commands, answers, rec.engine, tuple(voices), len(seeds), load, tuple(rows))


def format_report(report: SpeechReport, verbose: bool = True) -> str:
    """The misrecognitions (verbose), then the three floors, one line each."""
    lines = []
    if verbose:
        for row in (report, *report.accents):
            for u in row.commands + row.answers:
                if u.heard != u.spoken:
                    lines.append(f"  {u.voice:>14} {u.rate}: {u.spoken!r} -> {u.heard!r}")
    timed = report.three_seconds()
    cpu = statistics.median(u.cpu_ms for u in timed) / 1000 if timed else math.nan
    wall = statistics.median(u.decode_ms for u in timed) / 1000 if timed else math.nan
    ok = {True: "ok", False: "FAILS"}
    lines += [
        f"engine {report.engine}: {len(report.commands)} commands about {report.scenes} scenes, "
        f"{len(report.answers)} yes/no answers; voices {', '.join(report.voices)}; "
        f"rates {RATES[0]}-{RATES[-1]} words/min",
        f"word error rate {100 * report.wer:.1f} % (floor <= {100 * WER_FLOOR:.0f} %): "
        f"{ok[report.wer <= WER_FLOOR]}",
        f"yes/no answers recognised {100 * report.yes_no_rate:.1f} % "
        f"(floor >= {100 * YES_NO_FLOOR:.0f} %): {ok[report.yes_no_rate >= YES_NO_FLOOR]}; "
        f"word for word {100 * report.answers_exact:.1f} %",
        f"decoding a 3 s utterance ({len(timed)} of 2.5-3.5 s): median {cpu:.3f} s CPU, "
        f"{wall:.3f} s wall at load {report.load:.1f} on {os.cpu_count()} cores "
        f"(floor <= {DECODE_S_FLOOR} s CPU): {ok[cpu <= DECODE_S_FLOOR]}",
    ]
    if report.accents:
        lines.append(_accent_lines(report.accents, ok))
    return "\n".join(lines)


def _accent_lines(rows: Sequence[SpeechReport], ok: dict[bool, str]) -> str:
    """One line per accent (word error rate, yes/no answers), then all the accents together."""
    lines = []
    for row in rows:
        lines.append(
            f"accent {row.voices[0]:>14}: word error rate {100 * row.wer:.1f} % "
            f"({len(row.commands)} commands), yes/no answers recognised "
            f"{100 * row.yes_no_rate:.1f} % ({len(row.answers)}; floor >= "
            f"{100 * YES_NO_FLOOR:.0f} %): {ok[row.yes_no_rate >= YES_NO_FLOOR]}"
        )
    said = [u for row in rows for u in row.commands]
    wer = float(jiwer.wer([u.spoken for u in said], [u.heard for u in said]))
    timed = [u for u in said if 2.5 <= u.audio_s <= 3.5]
    cpu = statistics.median(u.cpu_ms for u in timed) / 1000 if timed else math.nan
    lines.append(
        f"accents together: word error rate {100 * wer:.1f} % ({len(said)} commands; floor <= "
        f"{100 * ACCENT_WER_FLOOR:.0f} %): {ok[wer <= ACCENT_WER_FLOOR]}; decoding a 3 s "
        f"utterance ({len(timed)}): median {cpu:.3f} s CPU"
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=len(SEEDS))
    parser.add_argument("--first-seed", type=int, default=0, help="the first scene's seed")
    parser.add_argument("--per-scene", type=int, default=6)
    parser.add_argument("--asr", default="auto")
    args = parser.parse_args(argv)
    seeds = range(args.first_seed, args.first_seed + args.scenes)
    report = bench_speech(seeds, per_scene=args.per_scene, config=SpeechConfig(args.asr))
    print(format_report(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
