"""The microphone path's floors, through a virtual microphone on a real audio stack (a private
PulseAudio daemon, `dialog.speech.virtual_mic`): the commands of `bench --suite speech` played
into it and recorded, against decoding the same samples directly.

    python -m app.bench.mic                  # prints the report and the floors
    refground bench --suite mic

For each device setting (the sink and the stream at 44.1 kHz stereo, then 48 kHz mono) every
command's WAV (espeak-ng's, as `bench --suite speech` decodes it) is played and the recording
stopped the moment the sound has been played (a "Speak" released right after the words); the
word error rate of those recordings must be within WER_POINTS of decoding the WAVs themselves.
Beside it, each recording cut where the WAV's samples lie in it (by cross-correlation) is
decoded too: what the capture changes, apart from where the recording's cut before the words
falls (the grammar decoder hears other words for a cut a few milliseconds off).
A stop loses nothing when the recording holds the whole of the words (found in it by
cross-correlation); DRAINED_TRIES of them must. Then the words alone (espeak-ng's trailing
silence cut) are played into a recording that the endpointer must end within END_S of the
sound ending, for every command.
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import jiwer
import numpy as np

from app.bench.speech import RATES, SEEDS, VOICES, scene_commands
from dialog.speech import Microphone, SpeechConfig, make_recognizer, synthesize
from dialog.speech.audio import trim_silence
from dialog.speech.virtual_mic import VirtualMic, holds_all_of, spoken_words, where_is

SETTINGS = ((44_100, 2), (48_000, 1))
WER_POINTS, DRAINED_TRIES, END_S = 1.0, 20, 0.8


@dataclass
class SettingReport:
    """One device setting: what was spoken, heard from the samples, heard through the mic;
    whether each stop held all the words; how long after each sound the endpointer ended."""

    rate: int
    channels: int
    spoken: list[str] = field(default_factory=list)
    direct: list[str] = field(default_factory=list)
    via_mic: list[str] = field(default_factory=list)
    at_wav: list[str] = field(default_factory=list)  # the recording cut where the WAV lies
    whole: list[bool] = field(default_factory=list)
    end_delays: list[float] = field(default_factory=list)

    def wer(self, heard: list[str]) -> float:
        return float(jiwer.wer(self.spoken, heard))


def bench_mic(
    seeds: Sequence[int] = SEEDS, objects: int = 8, per_scene: int = 6, seed: int = 0
) -> list[SettingReport]:
    """The commands of `bench_speech` (same seeds, rng, voices and rates), through the
    virtual microphone at each of SETTINGS."""
    from app.bridge.frames import render_seed

    rng = random.Random(seed)
    rec = make_recognizer(SpeechConfig(asr="pocketsphinx"))
    jobs = []
    for scene_seed in seeds:
        record = render_seed(scene_seed, objects)[1]["objects"]
        scene = [(o["category"], o["color"]) for o in record]
        for text in scene_commands(record, per_scene, rng):
            voice, rate = rng.choice(VOICES), rng.choice(RATES)
            jobs.append(
                (scene, text, synthesize(text, voice, rate), spoken_words(text, voice, rate))
            )
    reports = []
    for rate, channels in SETTINGS:
        report = SettingReport(rate, channels)
        with VirtualMic(rate, channels) as vm:
            mic = Microphone(rate=rate, channels=channels)
            mic.open()
            mic.wait_live()
            for scene, text, wav, words in jobs:
                rec.set_scene(scene)
                mic.start()
                vm.play(wav)
                whole = mic.stop(trim=False)  # released the moment the sound was played
                recording = trim_silence(whole)  # what Microphone.stop() gives
                report.spoken.append(text)
                report.direct.append(rec.transcribe(wav).text)
                report.via_mic.append(rec.transcribe(recording).text)
                report.at_wav.append(rec.transcribe(where_wav_lies(whole, wav)).text)
                report.whole.append(holds_all_of(recording, words))
                mic.start()  # the words alone again, clicked: the endpointer ends it
                vm.play(words)
                played = time.monotonic()
                mic.wait(5.0)
                report.end_delays.append(time.monotonic() - played)
                mic.stop(drain=False)
            mic.close()
        reports.append(report)
    return reports


def where_wav_lies(recording: np.ndarray, wav: np.ndarray) -> np.ndarray:
    """The stretch of `recording` where the samples of `wav` lie (its sound found by
    cross-correlation, then as many samples before and after it as the WAV has; zeros where the
    recording has none)."""
    loud = np.flatnonzero(np.abs(wav) > 64)
    first, last = (int(loud[0]), int(loud[-1]) + 1) if len(loud) else (0, len(wav))
    at = where_is(recording, wav[first:last])[0] - first
    part = recording[max(0, at) : at + len(wav)]
    return np.concatenate([np.zeros(max(0, -at), np.int16), part])


def format_report(reports: list[SettingReport]) -> str:
    ok = {True: "ok", False: "FAILS"}
    lines = []
    for r in reports:
        direct, mic = 100 * r.wer(r.direct), 100 * r.wer(r.via_mic)
        whole = sum(r.whole)
        delays = sorted(r.end_delays)
        lines += [
            f"{r.rate} Hz, {r.channels} channel(s): {len(r.spoken)} commands; word error rate "
            f"{mic:.1f} % through the microphone, {direct:.1f} % from the WAVs "
            f"(floor: within {WER_POINTS:.0f} point): {ok[mic - direct <= WER_POINTS]}",
            f"  the recording cut where the WAV's samples lie in it: {100 * r.wer(r.at_wav):.1f} %"
            " (what the capture itself changes; the rest is where the cut before the words falls)",
            f"  stopped right after the words: {whole}/{len(r.whole)} hold all of them "
            f"(floor {DRAINED_TRIES}/{DRAINED_TRIES}): "
            f"{ok[whole == len(r.whole) and len(r.whole) >= DRAINED_TRIES]}",
            f"  end of the words noticed after the sound: median {statistics.median(delays):.2f}"
            f" s, max {delays[-1]:.2f} s (floor <= {END_S} s): {ok[delays[-1] <= END_S]}",
        ]
        for s, d, m in zip(r.spoken, r.direct, r.via_mic, strict=True):
            if d != m:
                lines.append(f"    {s!r}: WAV {d!r}, microphone {m!r}")
    lines.append(f"load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=len(SEEDS))
    parser.add_argument("--per-scene", type=int, default=6)
    args = parser.parse_args(argv)
    print(format_report(bench_mic(range(args.scenes), per_scene=args.per_scene)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
