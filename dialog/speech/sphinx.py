"""pocketsphinx, the embedded engine: its wheel's US English model, decoding against the JSGF
command grammar, or its own language model for `free` dictation.

    rec = PocketSphinxRecognizer("commands", scene=(("cup", "red"), ("bowl", "blue")))
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable, Mapping, Sequence
from itertools import islice
from typing import Any

import numpy as np

from dialog.speech.accents import ACCENT_RULES, Rule, variants
from dialog.speech.audio import even_silence, has_speech, to_pcm16
from dialog.speech.errors import SpeechError
from dialog.speech.grammar import CommandGrammar, build_grammar, is_command, reply_grammar
from dialog.speech.recognizer import Transcript

SEARCH, REPLIES = "commands", "replies"
# Exact digital silence (synthetic speech, gated microphones) throws pocketsphinx's noise
# estimate off: on espeak-ng speech it recognised 18 of 33 yes/no answers against the answers
# alone, 27 with this much Gaussian noise added (std in int16 steps, about -70 dBFS).
DITHER = 10.0
# When the best path ends outside the grammar (the search lost every path to the final state:
# "Final result does not match the grammar"), the first of the n-best hypotheses that the
# grammar accepts is taken (at most N_BEST_DISTINCT different ones among the first N_BEST: the
# n-best list repeats a word string once per pronunciation and timing), else nothing was heard.
N_BEST, N_BEST_DISTINCT = 100, 10
# With a question pending, a command heard of at most this many words ("undo that") is checked
# against the grammar of replies (`_decode_reply`).
SHORT_COMMAND = 2
# Reduced pronunciations cmudict-en-us lacks: "correct" with a schwa ("k@rEkt", as espeak-ng and
# casual speech say it) was heard as nothing or "can you get" in 7 of 18 espeak-ng utterances
# with cmudict's K ER EH K T alone, in 3 of 18 with this one added.
EXTRA_PRONUNCIATIONS = {"correct(2)": "K AH R EH K T"}
# A grammar search takes the grammar search's own best path, not a second pass over its word
# lattice: that pass doubled the CPU time of a 3 s utterance for no accuracy. With it / without
# it, one run beside the other (`refground bench --suite speech`, 36 commands, 132 answers):
# scenes 0-5 WER 2.2 / 2.9 %, scenes 6-11 4.1 / 3.7 %, four other accents 22.4 / 22.4 % (yes/no
# 87.5 / 88.6 %); median CPU per 3 s utterance 0.55 / 0.29 s (scenes 0-5).
GRAMMAR_SETTINGS = {"bestpath": False}
# Every utterance is decoded from audio.LEAD_S before its words' first 30 ms frame to
# audio.KEEP_SILENCE_S after them (`even_silence`: the silence cut or lengthened), a WAV file's
# as a microphone recording's: pocketsphinx's result depends on that silence ("pick up the red
# cup" was heard as "... red carton" with 0.9 s before the words), and espeak-ng's WAVs begin
# 10-58 ms before the words where a recording begins 0.3 s or more before them, so the same
# words reach it with the same silence wherever they came from.


class PocketSphinxRecognizer:
    """One pocketsphinx Decoder, reused for every utterance (building it takes ~0.3 s); safe to
    call from several threads (the app transcribes while the scene changes)."""

    engine = "pocketsphinx"

    def __init__(
        self,
        grammar: str = "commands",
        scene: Sequence[tuple[str, str]] = (),
        options: Mapping[str, Any] | None = None,
        accents: Mapping[str, tuple[Rule, ...]] = ACCENT_RULES,
    ) -> None:
        """`options`: extra pocketsphinx Decoder settings (its config_params: "wip", ...);
        `accents`: the rules that give the grammar's words more pronunciations
        (`dialog.speech.accents`; empty: the dictionary's own)."""
        try:
            from pocketsphinx import Decoder
        except ImportError as exc:  # an optional dependency in spirit: say how to get it
            raise SpeechError(
                f"pocketsphinx is not installed ({exc}); pip install pocketsphinx."
            ) from exc
        self.grammar = grammar
        # The wheel's default hmm, dict and lm (pocketsphinx.get_model_path()); `lm=None` keeps
        # the n-gram model out when a grammar is searched instead.
        settings: dict[str, Any] = {"loglevel": "FATAL", **(options or {})}
        if grammar != "free":
            settings = {**GRAMMAR_SETTINGS, **settings, "lm": None}
        try:
            self._decoder = Decoder(**settings)
        except (ValueError, RuntimeError) as exc:
            raise SpeechError(f"pocketsphinx refused its settings {settings} ({exc}).") from exc
        self._lock = threading.Lock()
        for word, phones in EXTRA_PRONUNCIATIONS.items():
            self._decoder.add_word(word, phones, False)
        self.accents = dict(accents)
        self._accented: set[str] = set()
        self.command_grammar: CommandGrammar | None = None
        self.reply_grammar: CommandGrammar | None = None
        if grammar == "commands":
            self.set_scene(scene)

    def can_say(self, word: str) -> bool:
        """Whether the dictionary has `word`, adding a compound ("leftmost" = "left" + "most")
        from its two parts' pronunciations when it lacks it (probes.md: leftmost, rightmost
        are missing from cmudict-en-us)."""
        d = self._decoder
        if d.lookup_word(word) is not None:
            return True
        for i in range(2, len(word) - 1):
            head, tail = d.lookup_word(word[:i]), d.lookup_word(word[i:])
            if head and tail:
                d.add_word(word, f"{head} {tail}", False)
                return True
        return False

    def pronunciations(self, word: str) -> list[str]:
        """Every pronunciation the dictionary has for `word` ("word", "word(2)", ...)."""
        d, out = self._decoder, list[str]()
        while (phones := d.lookup_word(word if not out else f"{word}({len(out) + 1})")) is not None:
            out.append(str(phones))
        return out

    def _add_accents(self, words: Iterable[str]) -> None:
        """The accents' pronunciations of `words` (those not given them yet) added as
        "word(n)" to the dictionary."""
        for word in sorted(set(words) - self._accented):
            self._accented.add(word)
            have = self.pronunciations(word)
            new = {v for phones in have for v in variants(phones.split(), self.accents)}
            for i, phones in enumerate(sorted(new - {tuple(h.split()) for h in have})):
                self._decoder.add_word(f"{word}({len(have) + i + 1})", " ".join(phones), False)

    def set_scene(self, scene: Sequence[tuple[str, str]]) -> None:
        """Decode against the command grammar weighted towards these (category, colour) objects
        (a no-op for `free` dictation)."""
        if self.grammar != "commands":
            return
        with self._lock:
            grammar = build_grammar(scene=scene, can_say=self.can_say)
            replies = reply_grammar(grammar)
            self._add_accents(grammar.words())
            try:
                self._decoder.add_jsgf_string(SEARCH, grammar.jsgf())
                if replies is not None:
                    self._decoder.add_jsgf_string(REPLIES, replies.jsgf())
                self._decoder.activate_search(SEARCH)
            except (ValueError, RuntimeError) as exc:
                raise SpeechError(f"pocketsphinx refused the command grammar ({exc}).") from exc
            self.command_grammar, self.reply_grammar = grammar, replies

    def _in_grammar(self, text: str, grammar: CommandGrammar) -> str:
        """The first n-best hypothesis that the grammar accepts, else the longest accepted start
        of `text` (the search lost the grammar's end, mostly in the last word), else nothing."""
        seen: set[str] = set()
        for hyp in islice(self._decoder.nbest(), N_BEST):
            if hyp is None or hyp.hypstr in seen:
                continue
            if grammar.accepts(hyp.hypstr):
                return str(hyp.hypstr)
            seen.add(hyp.hypstr)
            if len(seen) >= N_BEST_DISTINCT:
                break
        words = text.split()
        for n in range(len(words) - 1, 0, -1):
            if grammar.accepts(" ".join(words[:n])):
                return " ".join(words[:n])
        return ""

    def _decode(self, pcm: np.ndarray, search: str, grammar: CommandGrammar | None) -> str:
        d = self._decoder
        if grammar is not None:
            d.activate_search(search)
        d.start_utt()
        d.process_raw(pcm.tobytes(), full_utt=True)
        d.end_utt()
        hyp = d.hyp()
        text = str(hyp.hypstr) if hyp else ""
        if grammar is not None and not grammar.accepts(text):
            text = self._in_grammar(text, grammar)
        return text

    def _decode_command(self, pcm: np.ndarray) -> str:
        return self._decode(pcm, SEARCH, self.command_grammar)

    def _decode_reply(self, pcm: np.ndarray) -> str:
        """With a question pending: what the command grammar hears if it is a command of more
        than SHORT_COMMAND words, else what the grammar of replies hears (if anything). The
        speech bench's 132 yes / no answers in espeak-ng's voices of other accents (en,
        en-us-nyc, en-gb-scotland, en-029) were heard as the right kind 88.6 % of the time by
        the command grammar alone, 90.9 % this way (the command grammar heard nothing in the
        "en" voice's "exactly"); with the accents' pronunciations (`dialog.speech.accents`),
        100 % in each of the four voices. A short command is where an answer is misheard: the
        en-us-nyc voice's "exactly" was heard as "undo that" (in the bench's 22 answers and in 22
        others drawn alike, the replies' grammar hearing "exactly" each time), and what a
        pending question expects is an answer; a longer command names what it is about."""
        text = self._decode_command(pcm)
        grammar = self.command_grammar
        if grammar is None or self.reply_grammar is None:
            return text
        if is_command(grammar, text) and len(text.split()) > SHORT_COMMAND:
            return text
        return self._decode(pcm, REPLIES, self.reply_grammar) or text

    def transcribe(self, audio: np.ndarray, reply: bool = False) -> Transcript:
        """Decode one whole utterance: (N,) int16 or float32 [-1, 1] samples at 16 kHz, its
        silence before the words cut, after them made KEEP_SILENCE_S (a file's and a
        recording's alike).
        `reply`: a question is pending, so an answer, a correction or "cancel" is likely
        (`_decode_reply`); a new command is still heard."""
        pcm = to_pcm16(audio)
        start = time.perf_counter()
        words = even_silence(pcm)
        noise = np.random.default_rng(len(words)).normal(0.0, DITHER, words.shape)
        dithered = np.clip(words + noise, -32768, 32767).astype(np.int16)
        with self._lock:
            decode = self._decode_reply if reply else self._decode_command
            text = decode(dithered) if has_speech(pcm) else ""
        return Transcript(
            text=text,
            engine=self.engine,
            grammar=self.grammar,
            audio_s=round(len(pcm) / 16000, 3),
            decode_ms=round(1000 * (time.perf_counter() - start), 1),
        )
