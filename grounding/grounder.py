"""The grounding predictor: embed a scene once with `load`, then answer many `query` calls.

    grounder = Grounder()                       # the shipped weights
    grounder.load(load_frame("scene/"))         # proposals, features, captions (once)
    result = grounder.query("the red cup left of the bowl")
    result.target.box if result.target else "nothing fits"

`query` runs the paper's pipeline (§III): stage-1 caption loss of the query for every region,
relevancy clustering of the top k (also per caption phrase of the query), stage 2 over every
target/context pair of the relevant regions plus the whole image, combined by noisy-or (or max)
per target.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import astuple, dataclass, field
from typing import Any

import numpy as np
import torch

from grounding.boxes import box_iou
from grounding.build import Models, build_models
from grounding.clustering import ClusterConfig, Clustering, cluster_relevant
from grounding.errors import GroundingError
from grounding.frame import Frame
from grounding.language_model import as_token_list, pack_sequences
from grounding.meteor import meteor, wordnet_reader
from grounding.perception import PerceptionConfig, Proposal, proposals_from_boxes, propose
from grounding.spatial import COMBINES, candidate_codes, image_code
from grounding.text import Vocab, tokenize

MAX_QUERY_WORDS = 200


@dataclass(frozen=True)
class NothingFits:
    """Floors on the raw scores of a query below which it names nothing in the scene: the
    relevant cluster's best stage-1 loss (mean NLL per token, nats), its best stage-2 pair
    (mean log p per token, nats) and that pair's least likely word (log p, nats), and stage
    1's support of the query's worst-described phrase (Captioner.phrase_support, nats) and
    of its least said word (Captioner.word_support, nats). Calibrated on the train and val
    splits of the evaluation set by `grounding.evaluate.calibrate` (`refground eval
    --calibrate`); the defaults are the shipped weights' values."""

    max_loss: float = 13.2772
    min_pair_logprob: float = -2.4582
    min_token_logprob: float = -10.9139
    min_phrase_logprob: float = -5.6648
    min_word_logprob: float = -8.0949

    def __post_init__(self) -> None:
        if any(math.isnan(v) for v in astuple(self)):
            raise GroundingError("NothingFits floors must be numbers (inf disables one).")

    @classmethod
    def open(cls) -> NothingFits:
        """Floors that null nothing (what calibration starts from)."""
        return cls(math.inf, -math.inf, -math.inf, -math.inf, -math.inf)

    def fits(self, *scores: float) -> bool:
        """True when the query's scores (`Analysis.fit_scores`: best loss, pair, token,
        phrase and word log p) clear every floor."""
        best_loss, *logprobs = scores
        floors = astuple(self)
        return best_loss <= floors[0] and all(
            v >= floor for v, floor in zip(logprobs, floors[1:], strict=True)
        )


@dataclass(frozen=True)
class GrounderConfig:
    """How queries are answered; the defaults are the embedded demo's."""

    combine: str = "noisy-or"
    # Chosen for the shipped weights on the val split by `refground eval --calibrate`.
    cluster: ClusterConfig = field(default_factory=lambda: ClusterConfig(near_loss=1.0))
    nothing_fits: NothingFits = field(default_factory=NothingFits)
    # A rejected box removes the proposal it overlaps with IoU above this (RefCOCO's 0.5).
    exclude_iou: float = 0.5
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)

    def __post_init__(self) -> None:
        check_combine(self.combine)
        if not 0.0 < self.exclude_iou < 1.0:
            raise GroundingError(f"exclude_iou must be in (0, 1), got {self.exclude_iou}.")


def check_combine(combine: str) -> str:
    """`combine` itself when it is one of COMBINES, else GroundingError."""
    if combine not in COMBINES:
        raise GroundingError(f"combine must be one of {', '.join(COMBINES)}, got {combine!r}.")
    return combine


@dataclass(frozen=True)
class Candidate:
    """One proposal as the answer lists it. box: XYXY pixels; centroid: world metres or None;
    score: for relevant candidates the noisy-or (or max) of the target's pair posteriors,
    the probability that it is the one meant (`combine_pairs`); the stage-1 per-word
    probability exp(-loss) for the others (0 for excluded ones); caption: stage 1's words."""

    box: tuple[float, float, float, float]
    centroid: tuple[float, float, float] | None
    score: float
    caption: str
    relevant: bool

    def to_json(self) -> dict[str, Any]:
        return {
            "box": [round(float(v), 2) for v in self.box],
            "centroid": None
            if self.centroid is None
            else [round(float(v), 4) for v in self.centroid],
            "score": float(self.score),
            "caption": self.caption,
            "relevant": bool(self.relevant),
        }


@dataclass(frozen=True)
class GroundingResult:
    """The answer to one query: every proposal ranked best first; target = candidates[0], or
    None when nothing in the scene fits. timing_ms: {"load", "query"} milliseconds."""

    query: str
    target: Candidate | None
    candidates: list[Candidate]
    timing_ms: dict[str, float]

    def to_json(self) -> dict[str, Any]:
        """The `refground ground --json` object of CONTRACT.md."""
        target = None
        if self.target is not None:
            target = self.target.to_json()
            del target["relevant"]
        return {
            "query": self.query,
            "target": target,
            "candidates": [c.to_json() for c in self.candidates],
            "timing_ms": {k: round(float(v), 2) for k, v in self.timing_ms.items()},
        }


@dataclass
class SceneState:
    """What `load` computes once per scene. boxes (N, 4) XYXY pixels; f (N, D) region features;
    geom (N, G) their geometry rows; f_image (D,) the whole-image feature; captions (N,);
    next_words (N, T, V) stage 1's word log-probs after each start of each caption
    (Captioner.next_word_logprobs); load_ms: {"proposals", "features", "captions", "total"}
    milliseconds."""

    proposals: list[Proposal]
    boxes: np.ndarray
    f: torch.Tensor
    geom: torch.Tensor
    f_image: torch.Tensor
    captions: list[str]
    next_words: torch.Tensor
    load_ms: dict[str, float]


@dataclass(frozen=True)
class Analysis:
    """Everything one query computed, for ranking, plots and evaluation. Indices refer to the
    scene's proposals. active: the proposals not excluded; losses / meteors: (N,) per proposal
    (inf / 0 where excluded); clustering over the active ones (indices mapped back to the
    scene); relevant: the kept proposals; pair_logprobs: (R, R + 1) stage-2 mean log p of
    target i with context j among `relevant`, column R the whole image, -inf diagonal;
    token_logprobs: (T,) log p of each word (then EOS) under the best of those pairs;
    generic: every word is known but none is a caption word ("the third object from the
    left"), so stage 1 has nothing to judge and its loss floor does not apply;
    phrase_logprob / word_logprob: Captioner.phrase_support of the query's phrases and
    Captioner.word_support of its caption words over the active ones."""

    tokens: list[int]
    active: np.ndarray
    losses: np.ndarray
    meteors: np.ndarray
    clustering: Clustering | None
    relevant: np.ndarray
    pair_logprobs: np.ndarray
    token_logprobs: np.ndarray
    generic: bool = False
    phrase_logprob: float = 0.0
    word_logprob: float = 0.0

    def fit_scores(self) -> tuple[float, float, float, float, float]:
        """(best stage-1 loss, best pair mean log p, that pair's least likely word's log p)
        of the relevant cluster, the phrase and the word support: what `NothingFits` judges;
        (inf, -inf, -inf, -inf, -inf) without a cluster; the loss is 0 for a generic query."""
        if len(self.relevant) == 0:
            return math.inf, -math.inf, -math.inf, -math.inf, -math.inf
        return (
            0.0 if self.generic else float(self.losses[self.relevant].min()),
            float(self.pair_logprobs.max()),
            float(self.token_logprobs.min()),
            self.phrase_logprob,
            self.word_logprob,
        )


# A pair's posterior is kept below 1 so that log(1 - p) stays finite in noisy-or.
_P_MAX = 1.0 - 1e-12


def pair_posterior(pair_logprobs: np.ndarray, length: int) -> np.ndarray:
    """(R, C) p(R_t, R_c | S, I) of every target/context pair (paper Eq. 3-4) from their
    stage-2 mean log p per token (R, C) of an expression of `length` predicted tokens (its
    words and EOS): Bayes with a uniform prior over the pairs, p(S | R_t, R_c, I) normalised
    over them (-inf pairs get 0)."""
    lp = np.asarray(pair_logprobs, dtype=np.float64).reshape(len(pair_logprobs), -1)
    seq = max(int(length), 1) * lp  # log p(S | pair): the mean is per token
    finite = np.isfinite(seq)
    if not finite.any():
        return np.zeros_like(seq)
    post = np.where(finite, np.exp(seq - seq[finite].max()), 0.0)
    return post / post.sum()


def combine_pairs(
    pair_logprobs: np.ndarray, length: int, combine: str = "noisy-or"
) -> tuple[np.ndarray, np.ndarray]:
    """Per-target (rank keys, probabilities), both (R,), from (R, C) pair mean log-probs of
    an expression of `length` predicted tokens, through the pairs' posterior (`pair_posterior`).

    noisy-or: `1 - prod_c(1 - p(R_t, R_c | S, I))` over the target's contexts (paper Eq. 4),
    ranked by `-sum log(1 - p)` so that near-certain targets do not tie at 1.0 in floating
    point; max: `max_c p(R_t, R_c | S, I)` (Eq. 3), ranked by the best pair's mean log p.
    Higher key = better. UMD RefExp combines geometric-mean word probabilities instead
    (reference/grounding.md §1d): a sentence whose landmark words fit a context badly keeps
    a middling mean, so a wrong target with many half-likely contexts won noisy-or; the
    posterior weighs whole sentences and lifted noisy-or from 95.25 to 95.88 % on val.
    """
    check_combine(combine)
    lp = np.asarray(pair_logprobs, dtype=np.float64).reshape(len(pair_logprobs), -1)
    post = pair_posterior(lp, length)
    if combine == "max":
        key = lp.max(axis=1) if lp.shape[1] else np.full(len(lp), -np.inf)
        return key, post.max(axis=1) if lp.shape[1] else np.zeros(len(lp))
    key = -np.log1p(-np.clip(post, 0.0, _P_MAX)).sum(axis=1)
    return key, -np.expm1(-key)


def predicted_tokens(tokens: Sequence[int]) -> int:
    """How many tokens stage 2 predicts for a query: its known words and EOS."""
    return len(as_token_list(tokens)) + 1


def check_query(text: str) -> str:
    """The query stripped; GroundingError when it is empty, wordless or over 200 words."""
    if not isinstance(text, str) or not text.strip():
        raise GroundingError("the query is empty; say what to look for, e.g. 'the red cup'.")
    words = len(text.split())
    if words > MAX_QUERY_WORDS:
        raise GroundingError(
            f"the query has {words} words; at most {MAX_QUERY_WORDS} are accepted."
        )
    if not tokenize(text):
        raise GroundingError(f"the query {text.strip()!r} has no words (letters or digits).")
    return text.strip()


class Grounder:
    """Finds the object a referring expression means, in the manner of SamPredictor:
    `load(frame)` once per scene (proposals, features, captions), then `query(text)` often."""

    def __init__(self, models: Models | None = None, cfg: GrounderConfig | None = None) -> None:
        self.models = models if models is not None else build_models()
        self.cfg = cfg or GrounderConfig()
        self._scene: SceneState | None = None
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
        if boxes is None:
            proposals = propose(frame, self.cfg.perception)
        else:
            given = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
            proposals = proposals_from_boxes(frame, given, self.cfg.perception)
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
        self._scene = SceneState(proposals, arr, f, geom, f_image, captions, next_words, ms)

    def stage1(
        self, text: str, exclude: Sequence[Sequence[float]] = ()
    ) -> tuple[list[int], np.ndarray, np.ndarray, np.ndarray]:
        """(token ids, active proposal indices, losses (N,), METEORs (N,)) of one query: the
        stage-1 caption loss and METEOR(caption, query) of every proposal not excluded
        (inf / 0 for the excluded ones)."""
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
        return tokens, active, losses, meteors

    def analyse(
        self,
        text: str,
        exclude: Sequence[Sequence[float]] = (),
        cluster: ClusterConfig | None = None,
    ) -> Analysis:
        """Stage 1, relevancy clustering (`cluster` or the config's) and stage 2 for one
        query (see `Analysis`)."""
        tokens, active, losses, meteors = self.stage1(text, exclude)
        if len(active) == 0:
            empty = np.zeros((0, 1))
            return Analysis(tokens, active, losses, meteors, None, active, empty, np.zeros(0))
        clustering, relevant = self.relevant(
            tokens, active, losses, meteors, cluster or self.cfg.cluster
        )
        pair_lp = self.pair_logprobs(tokens, relevant)
        target, context = np.unravel_index(int(np.argmax(pair_lp)), pair_lp.shape)
        words = self.token_logprobs(tokens, relevant, int(target), int(context))
        captioner = self.models.captioner
        generic = not captioner.caption_tokens(tokens) and Vocab.UNK not in tokens
        f = self.scene.f[active]
        support = captioner.phrase_support(f, captioner.phrases(tokens))
        said = captioner.word_support(
            self.scene.next_words[torch.as_tensor(active)], captioner.caption_tokens(tokens)
        )
        return Analysis(
            tokens, active, losses, meteors, clustering, relevant, pair_lp, words, generic,
            support, said,
        )  # fmt: skip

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

    def fits(self, analysis: Analysis) -> bool:
        """Whether anything in the scene fits: the relevant cluster clears the floors."""
        return self.cfg.nothing_fits.fits(*analysis.fit_scores())

    def query(
        self,
        text: str,
        exclude: Sequence[Sequence[float]] = (),
        combine: str | None = None,
    ) -> GroundingResult:
        """Rank every proposal for `text`; `exclude`: (M, 4) boxes the user already rejected.

        Relevant candidates come first by their stage-2 score, then the others by stage-1
        loss, then the excluded ones. The target is None when the relevant cluster's raw
        scores fall below the calibrated floors (`GrounderConfig.nothing_fits`). Whether
        anything fits is a matter of the query and the scene, so with `exclude` it is judged
        without the exclusions (the floors are calibrated on best answers, and the next best
        scores lower by nature): rejecting the blue cup of "the cup" moves on to the red one.
        """
        start = time.perf_counter()
        combine = check_combine(combine or self.cfg.combine)
        scene = self.scene
        a = self.analyse(text, exclude)
        fits = False
        order: list[int] = []
        scores = np.zeros(len(scene.boxes))
        if len(a.relevant):
            key, prob = combine_pairs(a.pair_logprobs, predicted_tokens(a.tokens), combine)
            scores[a.relevant] = prob
            order = [int(a.relevant[i]) for i in np.argsort(-key, kind="stable")]
            fits = self.fits(self.analyse(text) if len(exclude) else a)
        chosen = set(order)
        others = [int(i) for i in a.active if int(i) not in chosen]
        others.sort(key=lambda i: a.losses[i])
        scores[others] = np.exp(-a.losses[others])
        active = set(a.active.tolist())
        excluded = [i for i in range(len(scene.boxes)) if i not in active]
        candidates = [
            Candidate(
                box=tuple(float(v) for v in scene.boxes[i]),  # type: ignore[arg-type]
                centroid=scene.proposals[i].centroid,
                score=float(scores[i]),
                caption=scene.captions[i],
                relevant=fits and i in chosen,
            )
            for i in [*order, *others, *excluded]
        ]
        ms = 1000.0 * (time.perf_counter() - start)
        return GroundingResult(
            query=text.strip(),
            target=candidates[0] if fits else None,
            candidates=candidates,
            timing_ms={"load": scene.load_ms["total"], "query": ms},
        )
