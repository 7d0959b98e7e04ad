"""The command grammar both recognisers decode against: the command forms, yes/no answers,
corrections and the object words, as JSGF (pocketsphinx) or as a phrase list (vosk).

    python -c "from dialog.speech.grammar import build_grammar; print(build_grammar().jsgf())"

The slots' words are checked against the grounding checkpoint's vocabulary (`model_vocabulary`),
so the grammar follows the model: its colour-family words ("reddish") join the colours, and the
words it leaves out (function words of the training phrasings, plurals) are listed in
`CommandGrammar.unplaced`. Slot words the model does not know (say "brown") stay in: the
grounder's `fit` answers them ("I don't see a brown box"). Only "the" is spoken as the article
and a correction without "no" takes the "one" forms ("the other one"): with "that"/"a" and bare
"the <noun>" corrections, espeak-ng's "the" and short answers were misheard far more often.

Beyond one object per command (issue 31) it has sets ("put all the red blocks in the bowl",
"pick up both cups", "every ball", the category names' plurals), names people teach ("this is my
mug", "call this one anna's cup", "the red cup is mine", "that is not my mug", later "pick up my
mug"), "put it back" ("undo that") and questions about the table ("what do you see", "how many
cups are there", "where is the green ball", "what are you holding", "is there a red cup").
"""

from __future__ import annotations

import random
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from functools import cache, lru_cache
from typing import Union

from dialog.speech.errors import SpeechError
from grounding import CATEGORY_NAMES

# --- the command forms (issue 10) and the words of each slot ------------------------------------

# "{x}" is the object to pick, "{y}" the target to place onto or into.
PICK_FORMS: tuple[str, ...] = (
    "pick up {x}", "grab {x}", "take {x}", "pick {x} up", "can you pick up {x}", "get me {x}",
    "please hand me {x}",
)  # fmt: skip
PLACE_FORMS: tuple[str, ...] = (
    "put it in {y}", "put it on {y}", "put it inside {y}", "place it on {y}", "drop it in {y}",
    "put that in {y}",
)  # fmt: skip
COMBINED_FORMS: tuple[str, ...] = ("pick up {x} and put it in {y}", "grab {x} and put it on {y}")
YES: tuple[str, ...] = ("yes", "yeah", "yep", "correct", "that one", "right", "exactly")
NO: tuple[str, ...] = ("no", "nope", "wrong", "not that one")
# The answers as the grammar has them: the issue's, and a few more ways to say them.
YES_FORMS: tuple[str, ...] = (*YES, "yes please", "that's it")
NO_FORMS: tuple[str, ...] = (*NO, "no not that one")
CONTROL: tuple[str, ...] = ("cancel", "stop", "start over")
CORRECTIONS: tuple[str, ...] = ("no the one on the left", "the other one", "the bigger one")
# Issue 31: "{xs}" a plural description ("red blocks"), "{x}" a singular one without its article.
SET_FORMS: tuple[str, ...] = (
    "put all the {xs} in {y}", "put both {xs} on {y}", "move every {x} into {y}",
    "put all the {xs} on {y} one by one", "pick up all the {xs}", "put each {x} in {y}",
    "grab all of the {xs}", "put the three {xs} in {y}",
)  # fmt: skip
SET_CORRECTIONS: tuple[str, ...] = (
    "not the small one", "not the blue one", "only the ones on the left", "only the red ones",
    "no not the big one",
)  # fmt: skip
NAME_FORMS: tuple[str, ...] = (
    "this is my mug", "that one is anna's cup", "call this one anna's cup", "call this my mug",
    "this is mine", "the red cup is mine", "the red cup is anna's",
    "the red cup is called tom's cup", "that is not my mug", "the red cup is not mine",
    "that's my bowl", "it is your plate",
    "pick up my mug", "put anna's cup on the plate", "put it in my bowl", "where is my mug",
)  # fmt: skip
PUT_BACK: tuple[str, ...] = (
    "put it back", "undo that", "put it back where it was", "no put it back where it was",
    "put the cup back", "undo",
)  # fmt: skip
QUESTIONS: tuple[str, ...] = (
    "what do you see", "how many cups are there", "how many red blocks do you see",
    "where is the green ball", "where's my mug", "show me the green ball", "what are you holding",
    "is there a red cup", "are there any balls", "what can you see",
)  # fmt: skip
# Whose a taught name is: "my mug", "your cup", and a few common first names ("anna's cup").
OWNERS = ("my", "your")
OWNED = ("mine", "yours")
FIRST_NAMES = ("anna", "tom", "sam", "ben", "emma", "maria", "john", "lisa", "david", "sarah")
NUMBERS = ("two", "three", "four", "five", "six")

# Names for each object category (the simulator's categories first, then what people say).
NOUNS: dict[str, tuple[str, ...]] = CATEGORY_NAMES
GENERIC_NOUNS = ("one", "thing", "object", "item")
COLOURS = (
    "red", "green", "blue", "yellow", "orange", "purple", "pink", "white", "black", "gray",
    "brown",
)  # fmt: skip
SIZES = ("small", "little", "tiny", "medium", "large", "big")
# Before the noun: extremes, ordinals and the comparatives of corrections ("the bigger one").
PRE_NOUN = (
    "leftmost", "rightmost", "middle", "closest", "nearest", "farthest", "furthest", "frontmost",
    "biggest", "largest", "smallest", "tiniest", "first", "second", "third", "fourth", "fifth",
    "other", "bigger", "smaller", "larger",
)  # fmt: skip


def plural(noun: str) -> str:
    """The plural of a category name, its last word with s or es ("glass" -> "glasses",
    "coffee mug" -> "coffee mugs")."""
    head, _, last = noun.rpartition(" ")
    end = "es" if last.endswith(("s", "x", "z", "sh", "ch")) else "s"
    return f"{head} {last}{end}".strip()


# Spellings that sound the same: the recogniser can only ever say one of them.
HOMOPHONES = {"grey": "gray", "centre": "center", "greyish": "grayish"}
SPECIAL_TOKENS = frozenset({"<pad>", "<bos>", "<eos>", "<unk>"})

# --- a small grammar algebra: literal phrases, sequences, weighted alternatives, options, refs ---

Node = Union[str, "Seq", "Alt", "Opt", "Ref"]


@dataclass(frozen=True)
class Seq:
    items: tuple[Node, ...]


@dataclass(frozen=True)
class Alt:
    """Alternatives with relative weights (JSGF `/w/`; normalised per alternation)."""

    options: tuple[tuple[Node, float], ...]


@dataclass(frozen=True)
class Opt:
    item: Node


@dataclass(frozen=True)
class Ref:
    name: str


def seq(*items: Node) -> Seq:
    return Seq(tuple(items))


def alt(*options: Node, weights: Callable[[Node], float] | None = None) -> Alt:
    return Alt(tuple((o, weights(o) if weights else 1.0) for o in options))


def _words_of(node: Node, rules: dict[str, Node]) -> Iterable[str]:
    if isinstance(node, str):
        yield from node.split()
    elif isinstance(node, Seq):
        for item in node.items:
            yield from _words_of(item, rules)
    elif isinstance(node, Alt):
        for option, _ in node.options:
            yield from _words_of(option, rules)
    elif isinstance(node, Opt):
        yield from _words_of(node.item, rules)
    else:
        yield from _words_of(rules[node.name], rules)


@dataclass
class CommandGrammar:
    """Named rules (no recursion), `utterance` the top one. `jsgf()` for pocketsphinx,
    `phrases()` for vosk, `accepts(text)` to check a sentence; `unplaced` the vocabulary
    words it leaves out, `unsayable` the words taken out for the engine's dictionary."""

    rules: dict[str, Node]
    top: str = "utterance"
    _uses: dict[int, list[int]] = field(default_factory=dict, repr=False)
    _min_uses: int = field(default=2, repr=False)
    unplaced: tuple[str, ...] = ()
    unsayable: tuple[str, ...] = ()

    def words(self) -> set[str]:
        """Every word the grammar can produce."""
        return set(_words_of(Ref(self.top), self.rules))

    def jsgf(self, name: str = "refground") -> str:
        """The grammar as JSGF V1.0 text (public rule `<utterance>`)."""
        lines = ["#JSGF V1.0;", f"grammar {name};"]
        for rule, node in self.rules.items():
            public = "public " if rule == self.top else ""
            lines.append(f"{public}<{rule}> = {self._jsgf(node, top=True)};")
        return "\n".join(lines) + "\n"

    def _jsgf(self, node: Node, top: bool = False) -> str:
        if isinstance(node, str):
            return node
        if isinstance(node, Seq):
            return " ".join(self._jsgf(item) for item in node.items) or "<NULL>"
        if isinstance(node, Opt):
            return f"[{self._jsgf(node.item, top=True)}]"
        if isinstance(node, Ref):
            return f"<{node.name}>"
        weighted = len({w for _, w in node.options}) > 1
        body = " | ".join(
            (f"/{w:g}/ " if weighted else "") + self._jsgf(option) for option, w in node.options
        )
        return body if top else f"({body})"

    def accepts(self, text: str) -> bool:
        """Whether the grammar produces `text` (lower case, words split on spaces)."""
        tokens = tuple(text.lower().split())
        return len(tokens) in self._ends(Ref(self.top), tokens, 0)

    def _ends(self, node: Node, tokens: tuple[str, ...], pos: int) -> set[int]:
        if isinstance(node, str):
            words = tuple(node.split())
            return {pos + len(words)} if tokens[pos : pos + len(words)] == words else set()
        if isinstance(node, Seq):
            positions = {pos}
            for item in node.items:
                positions = {e for p in positions for e in self._ends(item, tokens, p)}
            return positions
        if isinstance(node, Alt):
            return {e for option, _ in node.options for e in self._ends(option, tokens, pos)}
        if isinstance(node, Opt):
            return {pos} | self._ends(node.item, tokens, pos)
        return self._ends(self.rules[node.name], tokens, pos)

    def phrases(self, min_uses: int = 2, max_phrases: int = 4000) -> list[str]:
        """Sentences for vosk's phrase-list grammar, ending with "[unk]" (vosk estimates a
        bigram model from their counts, src/recognizer.cc `UpdateGrammarFst`): first until every
        alternative was used `min_uses` times, each alternation taking its least used option,
        then as many again drawn by weight (so scene objects count more)."""
        rng = random.Random(0)
        self._uses, self._min_uses = {}, min_uses
        n_alternations = self._n_alternations()
        out: list[str] = []
        while len(out) < max_phrases // 2 and not (
            len(self._uses) == n_alternations and min(map(min, self._uses.values())) >= min_uses
        ):
            out.append(" ".join(self._sample(Ref(self.top), rng)))
        self._min_uses = 0
        out += [" ".join(self._sample(Ref(self.top), rng)) for _ in range(len(out))]
        return [*out, "[unk]"]

    def _n_alternations(self) -> int:
        seen: set[int] = set()

        def walk(node: Node) -> None:
            if isinstance(node, Seq):
                for item in node.items:
                    walk(item)
            elif isinstance(node, Alt):
                seen.add(id(node))
                for option, _ in node.options:
                    walk(option)
            elif isinstance(node, Opt):
                walk(node.item)
            elif isinstance(node, Ref):
                walk(self.rules[node.name])

        walk(Ref(self.top))
        return len(seen)

    def _sample(self, node: Node, rng: random.Random) -> list[str]:
        if isinstance(node, str):
            return node.split()
        if isinstance(node, Seq):
            return [w for item in node.items for w in self._sample(item, rng)]
        if isinstance(node, Opt):
            return self._sample(node.item, rng) if rng.random() < 0.5 else []
        if isinstance(node, Ref):
            return self._sample(self.rules[node.name], rng)
        uses = self._uses.setdefault(id(node), [0] * len(node.options))
        least = min(uses)
        if least < self._min_uses:
            index = uses.index(least)
        else:
            index = rng.choices(range(len(uses)), [w for _, w in node.options])[0]
        uses[index] += 1
        return self._sample(node.options[index][0], rng)


# --- building it ---------------------------------------------------------------------------------

# Times a scene object's noun or colour weighs against the others (3 before issue 33; 10 gives
# US/British WER 2.9 / 4.7 % on scenes 0-5 / 6-11, 3 gave 3.3 / 4.7 %: JSGF weights count little).
SCENE_BOOST = 10.0


@lru_cache(maxsize=1)
def model_vocabulary() -> tuple[str, ...]:
    """The words of the shipped grounding checkpoint (`build_models().vocab.words`)."""
    from grounding import build_models  # torch loads only when a grammar is built

    return tuple(build_models().vocab.words)


def structural_grammar(
    extra_colours: Sequence[str] = (),
    scene: Sequence[tuple[str, str]] = (),
    scene_boost: float = SCENE_BOOST,
) -> CommandGrammar:
    """The grammar itself: commands, answers, corrections and control words. `extra_colours`
    are more colour words (a colour-family word weighs as its colour); `scene` (category,
    colour) pairs weight those nouns and colours `scene_boost` times the others."""
    # pocketsphinx 5.1 applies JSGF weights, but they count for little against its acoustic
    # scores: even a weight of 1e-10 on "no" against 1 on "the bowl" changed none of five
    # espeak-ng "no"s (their word insertion penalty and the grammar's shape count far more).
    categories = {c for c, _ in scene}
    colours = {HOMOPHONES.get(c, c) for _, c in scene}

    def boost(names: set[str], lookup: Callable[[str], str]) -> Callable[[Node], float]:
        return lambda node: scene_boost if lookup(str(node)) in names else 1.0

    category_of = {name: cat for cat, names in NOUNS.items() for name in names}
    category_of |= {plural(name): cat for name, cat in category_of.items()}
    weigh = boost(categories, lambda n: category_of.get(n, "")) if scene else None
    nouns = alt(*(n for names in NOUNS.values() for n in names), *GENERIC_NOUNS, weights=weigh)
    plurals = alt(
        *(plural(n) for names in NOUNS.values() for n in names),
        *(plural(n) for n in GENERIC_NOUNS),
        weights=weigh,
    )
    possessive = alt(*OWNERS, *(f"{n}'s" for n in FIRST_NAMES))
    owned = alt(*OWNED, *(f"{n}'s" for n in FIRST_NAMES), Ref("named"))
    this = alt("this", "that", "this one", "that one", "it")
    onto = alt("in", "on", "inside", "into", "onto", "on top of")
    colour = alt(
        *COLOURS,
        *extra_colours,
        weights=boost(colours, lambda c: _colour_family(c) or c) if scene else None,
    )
    side = alt("left", "right")
    rules: dict[str, Node] = {
        "utterance": alt(
            Ref("command"),
            Ref("answer"),
            Ref("correction"),
            Ref("control"),
            Ref("naming"),
            Ref("put_back"),
            Ref("question"),
        ),
        "command": seq(
            Opt(alt("please", "can you", "could you", "would you", "can you please")),
            alt(
                seq(Ref("pick"), Opt(seq("and", Ref("place_it")))),
                Ref("place"),
            ),
            Opt("please"),
        ),
        "pick": alt(
            seq(
                alt("pick up", "grab", "take", "get", "get me", "hand me", "give me", "bring me"),
                # "pick up my mug", "pick up all the cups", "grab both red blocks"
                alt(Ref("object"), Ref("named"), Ref("set")),
            ),
            seq("pick", Ref("object"), "up"),
        ),  # fmt: skip
        # "... and put it in the bowl", "... and put them on the plate".
        "place_it": seq(
            alt("put", "place", "drop", "set"),
            alt("it", "that", "this", "them"),
            onto,
            Ref("object"),
        ),
        # The held one, a set or a named one, to a place: "put it in anna's bowl", "put them on
        # the plate", "put all the red blocks in the bowl one by one", "put my mug on the
        # plate". One slot for every kind of thing moved, and one for where: each slot that
        # holds a whole description is a copy of it in the decoder's search graph, and the
        # search time grows with the graph (with a slot of its own for sets and names, the
        # speech bench's 3 s commands took 1.6 times as long to decode). No "put the red cup
        # in ..." (the combined "pick up ... and put it in ..." says it; with it, "put that in
        # the small white bowl" was heard as "put the mug in ..."), and no bare "the" before a
        # plural ("put all the cans ..."; "the yellow mug next to" was heard as "the yellow
        # mugs").
        "place": seq(
            alt("put", "place", "drop", "set", "move"),
            alt("it", "that", "this", "them", "those", Ref("set"), Ref("named")),
            onto,
            Ref("target"),
            Opt("one by one"),
        ),
        "target": alt(Ref("object"), Ref("named")),
        "set": alt(
            seq(
                alt("all the", "all of the", "all", "both", "both the"),
                Ref("plural_nominal"),
            ),
            seq(alt("the", "all", "all the"), alt(*NUMBERS), Ref("plural_nominal")),
            seq(alt("every", "each"), Ref("nominal")),
        ),
        "plural_nominal": seq(Opt(alt(*SIZES)), Opt(colour), plurals),
        # Names people teach: "this is my mug", "the red cup is anna's", "that is not mine".
        "named": seq(possessive, nouns),
        "naming": alt(
            seq(this, alt(seq("is", Opt("called")), "is not", "isn't"), owned),
            seq(alt("that's", "it's", "that's not", "it's not"), owned),
            seq("call", this, Ref("named")),
            # "the red cup is mine", "... is anna's", "... is called tom's cup": a colour and a
            # noun, nothing more, and a name after "is" only with "called". Any wider ("the
            # nominal is ..." with an optional colour, or a name right after "is"), the speech
            # bench's word error rate went from 2.9 % to 6.6 %: "pick up the red one" was heard
            # as "the cup isn't mine" and "pick the yellow block up" as nothing.
            seq(
                "the",
                colour,
                nouns,
                alt(
                    seq(
                        alt("is", "is not", "isn't"), alt(*OWNED, *(f"{n}'s" for n in FIRST_NAMES))
                    ),
                    seq("is called", Ref("named")),
                ),
            ),
        ),
        # Undoing the last move: "put it back", "no, put it back where it was", "undo that".
        "put_back": alt(
            seq(
                Opt("no"),
                "put",
                alt("it", "that", "this", seq(Ref("det"), Ref("nominal")), Ref("named")),
                "back",
                Opt("where it was"),
            ),
            seq("undo", Opt(alt("that", "it"))),
        ),
        # Questions about the table; none moves the arm.
        "question": alt(
            seq(alt("what do you see", "what can you see", "what is on the table")),
            seq(
                "how many",
                Ref("plural_nominal"),
                Opt(alt("are there", "do you see", "can you see", "are on the table")),
            ),
            seq(
                alt("where is", "where's", "show me"),
                alt(seq(Ref("det"), Ref("nominal"), Opt(Ref("where"))), Ref("named")),
            ),
            seq(alt("what are you holding", "what do you have")),
            seq(alt("is there", "do you see"), alt("a", "an", "any"), Ref("nominal")),
            seq("are there", Opt("any"), Ref("plural_nominal")),
        ),
        "answer": alt(*YES_FORMS, *NO_FORMS),
        # A whole description after "no" ("no, the red cup"); without it only the "one" forms
        # ("the other one", "the bigger one on the left"): a bare "the <noun>" was what
        # espeak-ng's short answers turned into ("no" -> "the bowl").
        "correction": alt(
            seq(alt("no", "not that one", "no not that one"), Ref("object")),
            seq(Ref("det"), Ref("one_nominal"), Opt(alt(Ref("where"), Ref("relation")))),
            # Narrowing a set: "not the small one", "only the ones on the left".
            seq(
                alt("not", "no not", "only", "no only"),
                Ref("det"),
                alt(Ref("one_nominal"), Ref("plural_nominal")),
                Opt(Ref("where")),
            ),
        ),
        "control": alt(*CONTROL, "never mind"),
        "object": seq(Ref("det"), Ref("nominal"), Opt(alt(Ref("where"), Ref("relation")))),
        # Only "the": "that" (DH AH T, cmudict's reduced form) and "a" took the place of
        # "the" before a stop in a third of espeak-ng's commands.
        "det": alt("the"),
        "nominal": seq(
            Opt(alt(*PRE_NOUN)),
            Opt(alt(*SIZES)),
            Opt(colour),
            nouns,
        ),
        "one_nominal": seq(
            Opt(alt(*PRE_NOUN)),
            Opt(alt(*SIZES)),
            Opt(colour),
            "one",
        ),
        "where": alt(
            seq("on the", Opt("far"), side, Opt(alt("side", "hand side"))),
            seq(alt("on", "to"), alt("your", "my"), side, Opt(alt("side", "hand side"))),
            seq(alt("in the middle", "in the center", "at the back", "at the front")),
            seq(
                alt("closest", "nearest", "close", "closer", "nearer"),
                "to",
                alt("me", "you", "the camera"),
            ),
            seq(
                alt("farthest", "furthest", "farther", "further"),
                alt("from me", "from the camera", seq("to the", side)),
            ),
            seq(Opt("counting"), "from the", side),
        ),
        "relation": seq(
            Opt(alt("that is", "which is")),
            alt(
                seq(Opt(alt("to the", "on the")), side, "of", Ref("landmark")),
                seq(
                    alt(
                        "next to",
                        "beside",
                        "by",
                        "near",
                        "close to",
                        "behind",
                        "in front of",
                        "in back of",
                    ),
                    Ref("landmark"),
                ),
                seq("between", Ref("landmark"), "and", Ref("landmark")),
            ),  # fmt: skip
        ),
        "landmark": seq(Ref("det"), Opt(alt(*SIZES)), Opt(colour), nouns),
    }
    return CommandGrammar(rules)


def _colour_family(word: str) -> str | None:
    """The colour of a colour-family word ("reddish" -> "red", "bluish" -> "blue"), else None."""
    if not word.endswith("ish"):
        return None
    stem = word[:-3]
    for base in (stem, stem[:-1], stem + "e"):
        base = HOMOPHONES.get(base, base)
        if base in COLOURS:
            return base
    return None


def _without(node: Node, unsayable: set[str], rule: Callable[[str], Node | None]) -> Node | None:
    """`node` with every alternative that needs an unsayable word taken out; None when nothing
    is left of it (an option that loses its content becomes nothing, an empty Seq). `rule(name)`
    is the pruned rule of that name."""
    if isinstance(node, str):
        return None if unsayable & set(node.split()) else node
    if isinstance(node, Ref):
        return node if rule(node.name) is not None else None
    if isinstance(node, Opt):
        item = _without(node.item, unsayable, rule)
        return Opt(item) if item is not None else Seq(())
    if isinstance(node, Seq):
        items = [_without(item, unsayable, rule) for item in node.items]
        kept = [item for item in items if item is not None]
        return Seq(tuple(kept)) if len(kept) == len(items) else None
    options = [(_without(option, unsayable, rule), w) for option, w in node.options]
    alive = tuple((option, w) for option, w in options if option is not None)
    return Alt(alive) if alive else None


def build_grammar(
    vocabulary: Iterable[str] | None = None,
    scene: Sequence[tuple[str, str]] = (),
    can_say: Callable[[str], bool] | None = None,
) -> CommandGrammar:
    """The command grammar for a vocabulary (default the shipped checkpoint's), weighted towards
    `scene`'s (category, colour) objects. Colour-family words of the vocabulary ("reddish")
    join the colours; other words that no slot names (function words of the training
    phrasings, plurals) are left out and listed in `unplaced`. Words that `can_say` rejects
    (the engine's dictionary lacks them) are taken out with the phrases that need them and
    listed in `unsayable`."""
    words = model_vocabulary() if vocabulary is None else tuple(vocabulary)
    known = structural_grammar().words()
    new = sorted(
        {HOMOPHONES.get(w, w) for w in words if w not in SPECIAL_TOKENS and w.isalpha()} - known
    )
    say = can_say or (lambda w: True)
    colours = [w for w in new if _colour_family(w)]
    grammar = structural_grammar([w for w in colours if say(w)], scene)
    unsayable = {w for w in grammar.words() if not say(w)}
    if unsayable:
        rules = grammar.rules

        @cache
        def pruned(name: str) -> Node | None:
            return _without(rules[name], unsayable, pruned)

        if pruned(grammar.top) is None:
            raise SpeechError("the recogniser's dictionary lacks every command word.")
        grammar = CommandGrammar({n: r for n in rules if (r := pruned(n)) is not None})
    grammar.unplaced = tuple(w for w in new if w not in colours or not say(w))
    grammar.unsayable = tuple(sorted(unsayable))
    return grammar


# What a person says to "is this it?": an answer, a correction or a control word.
REPLY_RULES = ("answer", "correction", "control")


def reply_grammar(grammar: CommandGrammar) -> CommandGrammar | None:
    """The same rules topped by `reply` (REPLY_RULES, those the engine can say), for decoding
    while a question is pending; None when none is left."""
    kept = [Ref(name) for name in REPLY_RULES if name in grammar.rules]
    if not kept:
        return None
    return CommandGrammar({**grammar.rules, "reply": alt(*kept)}, top="reply")


# What a person says to start something new: a pick or place command (one object or a set), a
# name taught, "put it back", a question about the table.
COMMAND_RULES = ("command", "naming", "put_back", "question")


def is_command(grammar: CommandGrammar, text: str) -> bool:
    """Whether `text` is a command of the grammar (COMMAND_RULES: pick or place, a name, "put it
    back", a question), not an answer, a correction or a control word."""
    return any(
        name in grammar.rules and CommandGrammar(grammar.rules, name).accepts(text)
        for name in COMMAND_RULES
    )
