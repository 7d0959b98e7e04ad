"""The grounding predictor: embed a scene once with `load`, then answer many `query` calls.

    grounder = Grounder()                       # the shipped weights
    grounder.load(load_frame("scene/"))         # proposals, features, captions (once)
    result = grounder.query("the red cup left of the bowl")
    result.target.box if result.target else "nothing fits"
    grounder.ask(result.target.index).text     # "Do you mean the red cup left of the bowl?"

`query` runs the paper's pipeline (§III): stage-1 caption loss of the query for every region,
relevancy clustering of the top k (also per caption phrase of the query), stage 2 over every
target/context pair of the relevant regions plus the whole image, combined by noisy-or (or max)
per target. What the answer holds is `grounding.result`, whether anything fits
`grounding.fit`, the ranking's maths `grounding.ranking`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import torch

from grounding.boxes import box_iou
from grounding.build import Models, build_models
from grounding.clustering import ClusterConfig, Clustering, cluster_relevant
from grounding.config import check_combine
from grounding.errors import GroundingError
from grounding.fit import Answer, FitScore, NothingFits, Support
from grounding.frame import Frame
from grounding.language_model import as_token_list, pack_sequences
from grounding.meteor import meteor, wordnet_reader
from grounding.negation import Negation, bears, parse_negation, score_down
from grounding.perception import (
    PerceptionConfig,
    Proposal,
    ProposalStats,
    balance,
    proposals_from_boxes,
    propose_with_stats,
)
from grounding.perspective import by_distance, distances, parse_perspective
from grounding.questions import Question, describe
from grounding.ranking import combine_pairs, predicted_tokens, rank_shares
from grounding.resting import RestingScore, parse_resting, resting
from grounding.result import Candidate, Fit, GroundingResult
from grounding.sets import members
from grounding.spatial import candidate_codes, image_code
from grounding.spelling import Reading, Speller, scene_judge, scene_speller
from grounding.text import (
    COMPOUND_MODIFIERS,
    NOUN_WORDS,
    Vocab,
    check_query,
    content_words,
    tokenize,
    unknown_things,
    words_of,
)

# Words that join a colour to its noun: "the green colored bottle" names a green bottle.
PHRASE_GLUE = ("colored", "coloured", "color", "colour")
# Heads that make a caption phrase a noun phrase of its own: "the bowl next to the red one".
GENERIC_HEADS = frozenset(("one", "ones", "thing", "things", "object", "objects", "item", "items"))
# Caption words that are relative when said after a noun ("the cup that is bigger").
SIZE_CAPTIONS = ("small", "large")


@dataclass(frozen=True)
class GrounderConfig:
    """How queries are answered; the defaults are the embedded demo's."""

    combine: str = "noisy-or"
    # Chosen for the shipped weights on the val split by `refground eval --calibrate`.
    cluster: ClusterConfig = field(default_factory=lambda: ClusterConfig(meteor_weight=0.5))
    nothing_fits: NothingFits = field(default_factory=NothingFits)
    fit_score: FitScore = field(default_factory=FitScore)
    resting_score: RestingScore = field(default_factory=RestingScore)  # "the cup in the bowl"
    # A rejected box removes the proposal it overlaps with IoU above this (RefCOCO's 0.5).
    exclude_iou: float = 0.5
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    # How much stage 1's fit of a relevant candidate as the target (`Analysis.target_losses`,
    # nats) counts beside stage 2's rank key (`Grounder.rank`); 0 = stage 2 alone, as the paper.
    # Stage 2 tells colours apart weakly (with every near miss among the candidates it picks
    # the right one of "the pink ball" 74 % of the time), stage 1 well (99 %). On 1,043 val
    # expressions of the seed-1000 set and 1,500 held-out val probes (GT boxes, no nulls):
    # 0 -> 85.5 / -, the former best-phrase term at 0.25 -> 87.4 / 82.8 (at 0.5), this term
    # at 0.5 -> 92.7 / 86.3, 0.75 -> 93.3 / 87.3, 1 -> 93.2 / 87.1 % (before colour
    # predicates joined their noun); all 2,212 val expressions with the final rules: 94.6 %.
    stage1_weight: float = 0.75

    def __post_init__(self) -> None:
        check_combine(self.combine)
        if not 0.0 <= self.stage1_weight < math.inf:
            raise GroundingError(f"stage1_weight must be >= 0, got {self.stage1_weight}.")
        if not 0.0 < self.exclude_iou < 1.0:
            raise GroundingError(f"exclude_iou must be in (0, 1), got {self.exclude_iou}.")


class Stage1(NamedTuple):
    """Stage 1 of one query: its token ids, the indices of the proposals not excluded
    (active), and per proposal (N,) its caption loss (inf where excluded) and METEOR of its
    caption against the query (0 where excluded)."""

    tokens: list[int]
    active: np.ndarray
    losses: np.ndarray
    meteors: np.ndarray


@dataclass
class SceneState:
    """What `load` computes once per scene. boxes (N, 4) XYXY pixels; f (N, D) region features;
    geom (N, G) their geometry rows; f_image (D,) the whole-image feature; captions (N,);
    next_words (N, T, V) stage 1's word log-probs after each start of each caption
    (Captioner.next_word_logprobs); load_ms: {"proposals", "features", "captions", "total"}
    milliseconds; capped: the sentence perception gave when its work reached a cap
    (ProposalStats.capped: the proposals are those found within it), else None; eye: (3,) the
    camera's place, world metres (the person stands behind it)."""

    proposals: list[Proposal]
    boxes: np.ndarray
    f: torch.Tensor
    geom: torch.Tensor
    f_image: torch.Tensor
    captions: list[str]
    next_words: torch.Tensor
    load_ms: dict[str, float]
    capped: str | None = None
    eye: np.ndarray | None = None


@dataclass(frozen=True)
class Analysis:
    """Everything one query computed, for ranking, plots and evaluation. Indices refer to the
    scene's proposals. active: the proposals not excluded; losses / meteors: (N,) per proposal
    (inf / 0 where excluded); clustering over the active ones (indices mapped back to the
    scene); relevant: the kept proposals; pair_logprobs: (R, R + 1) stage-2 mean log p of
    target i with context j among `relevant`, column R the whole image, -inf diagonal;
    token_logprobs: (T,) log p of each word (then EOS) under the best of those pairs;
    generic: every word is known but none is a caption word ("the third object from the
    left"), so stage 1 has nothing to judge; support: what the scene says of each word the
    query names (for `fit`); target_losses (R,) per relevant proposal, stage 1's loss of it
    as what the query names first: the mean of the whole query's caption loss (paper Eq. 2)
    and that of its first described phrase (`Grounder.described_phrases`: "red cup" of "the
    red cup left of the bowl" and of "the cup that is red"; 0 without phrases). The whole
    query alone weighs the landmark's words as much as the target's; the first phrase alone
    misses what a landmark-free query says after it."""

    tokens: list[int]
    active: np.ndarray
    losses: np.ndarray
    meteors: np.ndarray
    clustering: Clustering | None
    relevant: np.ndarray
    pair_logprobs: np.ndarray
    token_logprobs: np.ndarray
    generic: bool = False
    support: Support = field(default_factory=lambda: Support(()))
    target_losses: np.ndarray = field(default_factory=lambda: np.zeros(0))


class Grounder:
    """Finds the object a referring expression means, in the manner of SamPredictor:
    `load(frame)` once per scene (proposals, features, captions), then `query(text)` often."""

    def __init__(self, models: Models | None = None, cfg: GrounderConfig | None = None) -> None:
        self.models = models if models is not None else build_models()
        self.cfg = cfg or GrounderConfig()
        self._scene: SceneState | None = None
        self._speller: Speller | None = None
        # METEOR's WordNet loads once per process (seconds): here, not inside the first query.
        wordnet_reader()

    @property
    def scene(self) -> SceneState:
        """The loaded scene; GroundingError before `load`."""
        if self._scene is None:
            raise GroundingError("no scene is loaded: call Grounder.load(frame) before query().")
        return self._scene

    def load(
        self, frame: Frame, boxes: np.ndarray | Sequence[Sequence[float]] | None = None
    ) -> None:
        """Embed a scene: proposals from the RGB-D frame (or the given (M, 4) XYXY pixel boxes,
        e.g. ground truth), their features, the whole-image feature and a caption for each."""
        t0 = time.perf_counter()
        stats = ProposalStats()
        frame, _ = balance(frame, self.cfg.perception)
        if boxes is None:
            proposals, stats = propose_with_stats(frame, self.cfg.perception)
        else:
            given = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
            proposals = proposals_from_boxes(frame, given, self.cfg.perception, stats)
        arr = np.array([p.box for p in proposals], dtype=np.float32).reshape(-1, 4)
        t1 = time.perf_counter()
        with torch.no_grad():
            f, geom, f_image = self.models.encode_regions(frame.rgb, frame.depth, frame.K, arr)
            t2 = time.perf_counter()
            ids = self.models.captioner.generate(f) if len(arr) else []
            next_words = self.models.captioner.next_word_logprobs(f, ids)
        captions = [self.models.vocab.decode(i) for i in ids]
        t3 = time.perf_counter()
        ms = {
            "proposals": 1000.0 * (t1 - t0),
            "features": 1000.0 * (t2 - t1),
            "captions": 1000.0 * (t3 - t2),
            "total": 1000.0 * (t3 - t0),
        }
        self._scene = SceneState(
            proposals,
            arr,
            f,
            geom,
            f_image,
            captions,
            next_words,
            ms,
            stats.capped,
            np.asarray(frame.T_world_from_camera, dtype=np.float64)[:3, 3].copy(),
        )

    def read(self, text: str) -> Reading:
        """`text` as read on the loaded scene: typos read as the words it supports
        (`grounding.spelling`)."""
        if self._speller is None:
            self._speller = scene_speller(self.models, self.cfg.nothing_fits)
        judge = scene_judge(self.models.captioner, self.scene.next_words)
        return self._speller.read(text, judge)

    def excluded(self, negation: Negation, indices: np.ndarray) -> np.ndarray:
        """(R,) for proposals `indices` the probability that each bears what `negation`
        excludes (`grounding.negation.bears`)."""
        idx = torch.as_tensor(np.asarray(indices, dtype=np.int64))
        with torch.no_grad():
            p = bears(self.models.captioner.word_prior, self.models.vocab,
                      self.scene.next_words[idx], negation)  # fmt: skip
        return p.numpy().astype(np.float64)

    def members(self, text: str) -> list[Candidate]:
        """Every candidate the words fit on its own, best first ("the red block" of "all the
        red blocks": `grounding.sets.members`)."""
        return members(self, text)

    def ask(self, index: int) -> Question:
        """The models' question about proposal `index` of the loaded scene ("Do you mean the
        large bowl left of the red bowl?", `grounding.questions.describe`)."""
        return describe(self, index)

    def stage1(self, text: str, exclude: Sequence[Sequence[float]] = ()) -> Stage1:
        """What stage 1 says of one query (see `Stage1`): the stage-1 caption loss and
        METEOR(caption, query) of every proposal not excluded (inf / 0 for the excluded ones)."""
        scene = self.scene
        text = check_query(text)
        tokens = self.models.vocab.encode(text)
        n = len(scene.boxes)
        active = np.arange(n)
        if len(exclude) and n:
            rejected = np.asarray(exclude, dtype=float).reshape(-1, 4)
            overlap = box_iou(scene.boxes, rejected).max(axis=1)
            active = active[overlap <= self.cfg.exclude_iou]
        losses = np.full(n, np.inf)
        meteors = np.zeros(n)
        if len(active):
            with torch.no_grad():
                losses[active] = self.models.captioner.nll(scene.f[active], tokens).numpy()
            meteors[active] = [meteor(scene.captions[i], text) for i in active]
        return Stage1(tokens, active, losses, meteors)

    def analyse(
        self,
        text: str,
        exclude: Sequence[Sequence[float]] = (),
        cluster: ClusterConfig | None = None,
    ) -> Analysis:
        """Stage 1, relevancy clustering (`cluster` or the config's) and stage 2 for one
        query (see `Analysis`)."""
        text = check_query(text)
        tokens, active, losses, meteors = self.stage1(text, exclude)
        phrases = self.described_phrases(tokens)
        support = self.support(text, tokens, active, phrases)
        if len(active) == 0:
            empty = np.zeros((0, 1))
            return Analysis(
                tokens, active, losses, meteors, None, active, empty, np.zeros(0), False, support
            )
        clustering, relevant = self.relevant(
            tokens, active, losses, meteors, cluster or self.cfg.cluster
        )
        pair_lp = self.pair_logprobs(tokens, relevant)
        target, context = np.unravel_index(int(np.argmax(pair_lp)), pair_lp.shape)
        words = self.token_logprobs(tokens, relevant, int(target), int(context))
        captioner = self.models.captioner
        generic = not captioner.caption_tokens(tokens) and Vocab.UNK not in tokens
        return Analysis(
            tokens, active, losses, meteors, clustering, relevant, pair_lp, words, generic,
            support, self.target_losses(phrases, relevant, losses),
        )  # fmt: skip

    def target_losses(
        self, phrases: list[list[int]], relevant: np.ndarray, losses: np.ndarray
    ) -> np.ndarray:
        """(R,) `Analysis.target_losses` of the proposals `relevant`, from the query's
        `described_phrases` and its whole stage-1 losses (N,) `losses`; zeros without
        phrases or a stage-1 term."""
        if not phrases or self.cfg.stage1_weight == 0 or len(relevant) == 0:
            return np.zeros(len(relevant))
        with torch.no_grad():
            first = self.models.captioner.nll(self.scene.f[torch.as_tensor(relevant)], phrases[0])
        return (0.5 * (first.numpy() + losses[relevant])).astype(np.float64)

    def rank(self, analysis: Analysis, combine: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(rank keys, probabilities), both (R,), of the relevant proposals (`rank_pairs`)."""
        return self.rank_pairs(
            analysis.pair_logprobs, analysis.tokens, analysis.target_losses, combine
        )

    def rank_pairs(
        self,
        pair_logprobs: np.ndarray,
        tokens: list[int],
        target_losses: np.ndarray,
        combine: str | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(rank keys, probabilities), both (R,): stage 2's `combine_pairs` of the (R, R + 1)
        pair log-probs, the keys lowered by `stage1_weight` times each one's stage-1 loss as
        the target (`target_losses`), so that a word stage 2 weighs lightly (a colour) still
        counts."""
        key, prob = combine_pairs(
            pair_logprobs, predicted_tokens(tokens), combine or self.cfg.combine
        )
        if len(target_losses) == len(key):
            key = key - self.cfg.stage1_weight * target_losses
        return key, prob

    def support(
        self, text: str, tokens: list[int], active: np.ndarray, phrases: list[list[int]]
    ) -> Support:
        """What the active proposals say of each word `text` names (see `Support`), its
        `described_phrases` judged as wholes."""
        vocab, captioner = self.models.vocab, self.models.captioner
        words = tuple(words_of(text))
        unknown = tuple(unknown_things(text, vocab))
        if not content_words(text, vocab):
            return Support(words, unknown=unknown, empty=True)
        said = tokenize(text)
        caption = [(w, int(captioner.caption_map[i])) for w, i in zip(said, tokens, strict=True)]
        # "coffee" of "coffee mug" is judged with its head noun, not as a word of its own.
        judged = [(w, c) for k, (w, c) in enumerate(caption)
                  if c >= 0 and COMPOUND_MODIFIERS.get(w) not in said[k + 1 : k + 2]]  # fmt: skip
        # The phrases hold caption words in a description's order: report the user's words.
        said_as: dict[int, str] = {}
        for w, c in caption:
            said_as.setdefault(c, w)
        named = tuple(said_as[c] for p in phrases for c in p)
        if len(self.scene.boxes) == 0:
            # Nothing is in view (no proposal at all): what the query names is what is missing.
            # (Proposals all excluded by the person still bear their words: not this case.)
            absent = tuple(dict.fromkeys(named)) or tuple(content_words(text, vocab))
            return Support(words, unknown=unknown, absent=absent)
        if len(active) == 0 or not judged:
            return Support(words, unknown=unknown)
        with torch.no_grad():
            idx = torch.as_tensor(active)
            evidence = captioner.word_evidence(self.scene.next_words[idx], [c for _, c in judged])
            gaps = captioner.phrase_gaps(self.scene.f[idx], phrases)
        return Support(
            words,
            tuple(w for w, _ in judged),
            tuple(float(v) for v in evidence),
            named,
            tuple(float(v) for g in gaps for v in g),
            unknown,
        )

    def described_phrases(self, tokens: list[int]) -> list[list[int]]:
        """The query's caption phrases as descriptions of one thing each, in a description's
        order (size and colour before the noun): Captioner.phrases with PHRASE_GLUE dropped
        ("the green colored bottle" is one), and a phrase with no noun and no size word
        ("orange", "white") that is not a noun phrase of its own ("the bowl next to the red
        one") joined to the noun it describes: the next phrase when one word parts them ("the
        orange-looking ball"), else the one before ("the cup that is white", "the plate of a
        green colour")."""
        vocab, captioner = self.models.vocab, self.models.captioner
        glue = {vocab.word_id(w) for w in PHRASE_GLUE if w in vocab}
        heads = {vocab.word_id(w) for w in GENERIC_HEADS if w in vocab}
        nouns = {vocab.word_id(w) for w in NOUN_WORDS if w in vocab}
        sizes = {vocab.word_id(w) for w in SIZE_CAPTIONS if w in vocab}
        runs: list[list[int]] = []
        after: list[set[int]] = []  # the other words after each run, up to the next
        gap = False
        for i in as_token_list(tokens):
            if i in glue:
                continue
            mapped = int(captioner.caption_map[i])
            if mapped >= 0:
                if not runs or gap:
                    runs.append([])
                    after.append(set())
                runs[-1].append(mapped)
                gap = False
            elif runs:
                after[-1].add(i)
                gap = True
        out: list[list[int]] = []
        pending: list[int] = []  # a colour waiting for the noun right after it
        for k, (run, rest) in enumerate(zip(runs, after, strict=True)):
            run = pending + run
            pending = []
            modifier = not (set(run) & (nouns | sizes)) and not (rest & heads)
            follows = k + 1 < len(runs) and len(rest) == 1 and bool(set(runs[k + 1]) & nouns)
            if modifier and follows:
                pending = run
            elif modifier and out and set(out[-1]) & nouns:
                out[-1] = run + out[-1]
            else:
                out.append(run)
        # Descriptions name size and colour before the noun ("the can painted black").
        return [[w for w in p if w not in nouns] + [w for w in p if w in nouns] for p in out]

    def phrase_scores(
        self, tokens: list[int], active: np.ndarray
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """For each caption phrase of a query of several (Captioner.phrases): the stage-1
        losses and METEORs of the active proposals for that phrase alone; [] for one phrase."""
        phrases = self.models.captioner.phrases(tokens)
        if len(phrases) < 2 or len(active) == 0:
            return []
        scene = self.scene
        out = []
        for phrase in phrases:
            with torch.no_grad():
                losses = self.models.captioner.nll(scene.f[active], phrase).numpy()
            words = self.models.vocab.decode(phrase)
            out.append((losses, np.array([meteor(scene.captions[i], words) for i in active])))
        return out

    def relevant(
        self,
        tokens: list[int],
        active: np.ndarray,
        losses: np.ndarray,
        meteors: np.ndarray,
        cfg: ClusterConfig,
        phrase_scores: list[tuple[np.ndarray, np.ndarray]] | None = None,
    ) -> tuple[Clustering, np.ndarray]:
        """Relevancy clustering of the active proposals on the whole query's stage-1 losses
        and METEORs (the clustering the plot shows), and the proposals passed on to stage 2:
        its relevant cluster and, with `cfg.phrases`, the relevant cluster of each caption
        phrase by its own scores (`phrase_scores`, computed when not given), at most
        `cfg.max_relevant` in all; every active proposal for a query with no caption word."""
        found = cluster_relevant(losses[active], meteors[active], cfg)
        clustering = Clustering(
            top=active[found.top], points=found.points, relevant=active[found.relevant]
        )
        if not self.models.captioner.caption_tokens(tokens):
            # No word of the query is one stage 1 knows ("the third object from the left"):
            # it filters nothing, and every active proposal goes on, best loss first.
            return clustering, active[np.argsort(losses[active], kind="stable")]
        if not cfg.phrases:
            return clustering, clustering.relevant
        if phrase_scores is None:
            phrase_scores = self.phrase_scores(tokens, active)
        kept = [int(i) for i in clustering.relevant]
        for phrase_losses, phrase_meteors in phrase_scores:
            got = cluster_relevant(phrase_losses, phrase_meteors, cfg).relevant
            kept += [int(active[i]) for i in got if int(active[i]) not in kept]
        return clustering, np.array(kept[: cfg.max_relevant], dtype=np.int64)

    def pair_logprobs(self, tokens: list[int], indices: np.ndarray) -> np.ndarray:
        """(R, R + 1) stage-2 mean log p of every target/context pair among proposals `indices`
        (codes normalised over exactly these candidates), column R the whole image."""
        scene = self.scene
        idx = torch.as_tensor(np.asarray(indices, dtype=np.int64))
        with torch.no_grad():
            codes = candidate_codes(scene.geom[idx])
            lp = self.models.spatial.pair_logprobs(scene.f[idx], codes, scene.f_image, tokens)
        return lp.numpy().astype(np.float64)

    def token_logprobs(
        self, tokens: list[int], indices: np.ndarray, target: int, context: int
    ) -> np.ndarray:
        """(T,) stage-2 log p of each word of `tokens` (UNK dropped) and EOS for one pair among
        proposals `indices`: positions `target` and `context` in them (len = the image)."""
        scene = self.scene
        idx = torch.as_tensor(np.asarray(indices, dtype=np.int64))
        spatial = self.models.spatial
        inputs, targets = pack_sequences([as_token_list(tokens)])
        with torch.no_grad():
            codes = candidate_codes(scene.geom[idx])
            if context == len(idx):
                f_c, b_c = scene.f_image[None], image_code()[None]
            else:
                f_c, b_c = scene.f[idx[context]][None], codes[context][None]
            cond = spatial.condition(scene.f[idx[target]][None], codes[target][None], f_c, b_c)
            lp = spatial.lm.token_logprobs(cond, inputs, targets)[0]
        return lp.numpy().astype(np.float64)

    def fit(self, analysis: Analysis, answer: Answer) -> Fit:
        """Whether the query names something in view (every word it names is borne by the
        scene and some proposal is relevant), the calibrated probability that the `answer`
        is right, and the words nothing bears."""
        missing = self.cfg.nothing_fits.unsupported(analysis.support)
        ok = not missing and len(analysis.relevant) > 0
        score = self.cfg.fit_score(analysis.support.features(answer)) if ok else 0.0
        return Fit(ok, score, missing)

    def query(
        self,
        text: str,
        exclude: Sequence[Sequence[float]] = (),
        combine: str | None = None,
    ) -> GroundingResult:
        """Rank every proposal for `text`; `exclude`: (M, 4) boxes the user already rejected.

        Relevant candidates come first by their rank key (stage 2's combined pairs less the
        weighted stage-1 loss; `Candidate.score` their share of it), then the others by
        stage-1 loss, then the excluded ones. The target is None when the relevant cluster's
        raw scores fall below the calibrated floors (`GrounderConfig.nothing_fits`). Whether
        anything fits is a matter of the query and the scene, so with `exclude` it is judged
        without the exclusions (the floors are calibrated on best answers, and the next best
        scores lower by nature): rejecting the blue cup of "the cup" moves on to the red one.
        Typos are read first (`read`: `read_as`; a reading with rivals shares the score), and
        words that exclude ("the cup that is not red") ground what is left, the candidates
        that bear the exclusion after the others (`grounding.negation`); a measure from the
        robot or the person ("the cup nearest you") orders what the rest of the words name by
        the distance from them (`grounding.perspective`).
        """
        start = time.perf_counter()
        text = check_query(text)
        combine = check_combine(combine or self.cfg.combine)
        scene = self.scene
        reading = self.read(text)
        negation = parse_negation(reading.text)
        said = negation.positive if negation is not None else reading.text
        view = parse_perspective(said)
        said = view.positive if view is not None else said
        rest = parse_resting(said)
        said = rest.target if rest is not None else said
        a = self.analyse(said, exclude)
        fit = Fit(False, 0.0, self.cfg.nothing_fits.unsupported(a.support))
        order: list[int] = []
        scores = np.zeros(len(scene.boxes))
        if len(a.relevant):
            key, prob = self.rank(a, combine)
            relevant, sure, left, lost = a.relevant, 1.0, True, 0.0
            answer: Answer | None = None
            if rest is not None:
                relevant, key, answer, missing = resting(self, rest, a, key)
                left = answer is not None
                lost = 0.0 if left else self.cfg.resting_score.lost
            if view is not None:
                key, near = by_distance(key, distances(scene, view, relevant), view.nearest)
                sure *= near
            if negation is not None:
                key, kept, still = score_down(key, self.excluded(negation, relevant))
                sure, left = sure * kept, left and still
            scores[relevant] = rank_shares(key)
            order = [int(relevant[i]) for i in np.argsort(-key, kind="stable")]
            whole = self.analyse(said) if len(exclude) else a
            fit = self.fit(whole, answer or Answer.of(a.target_losses, key, prob))
            if answer is not None and not (whole.support.unknown or whole.support.empty):
                # What lies in or on the landmark is there, however stage 1 captions it.
                fit = Fit(True, self.cfg.resting_score.answered, [])
            for rivals in reading.ambiguous.values():
                sure /= len(rivals)
            unsupported = fit.unsupported if left or rest is None else missing
            fit = Fit(fit.ok and left, fit.score * sure if left else lost, unsupported)
        fits = fit.ok
        chosen = set(order)
        others = [int(i) for i in a.active if int(i) not in chosen]
        others.sort(key=lambda i: a.losses[i])
        active = set(a.active.tolist())
        excluded = [i for i in range(len(scene.boxes)) if i not in active]
        candidates = [
            Candidate(
                box=tuple(float(v) for v in scene.boxes[i]),  # type: ignore[arg-type]
                centroid=scene.proposals[i].centroid,
                score=float(scores[i]),
                caption=scene.captions[i],
                relevant=i in chosen,
                index=i,
                extent=scene.proposals[i].extent,
            )
            for i in [*order, *others, *excluded]
        ]
        ms = 1000.0 * (time.perf_counter() - start)
        return GroundingResult(
            query=text,
            target=candidates[0] if fits else None,
            candidates=candidates,
            timing_ms={"load": scene.load_ms["total"], "query": ms},
            fit=fit,
            read_as=reading.read_as,
            ambiguous=reading.ambiguous,
            capped=scene.capped,
        )
