"""The grounding package's settings and the choices a command names, free of torch: a command
checks them before torch loads (seconds), so that bad input is answered at once (issue 33).
The networks' sizes (ModelConfig) and what `make weights` trains (TrainConfig) live here too."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from grounding.errors import GroundingError

DEFAULT_WEIGHTS = Path(__file__).parent / "weights" / "refground.pt"
CROP_SIZE = 48
# How stage 2's pair scores combine per target (paper Eq. 3-4).
COMBINES = ("noisy-or", "max")
# The splits `refground eval` reports on ("all": every split but train).
EVAL_SPLITS = ("val", "testA", "testB", "test", "all")


def check_combine(combine: str) -> str:
    """`combine` itself when it is one of COMBINES, else GroundingError."""
    if combine not in COMBINES:
        raise GroundingError(f"combine must be one of {', '.join(COMBINES)}, got {combine!r}.")
    return combine


def dataset_root(path: Path) -> Path:
    """`path` as a data-set folder, with a clear error when it is not one."""
    if not path.is_dir():
        raise GroundingError(
            f"data set folder {path} does not exist; make one with "
            "`refground data generate --scenes N --out DIR`."
        )
    return path


@dataclass(frozen=True)
class ModelConfig:
    """Network sizes (the shipped weights' values are the defaults)."""

    crop_size: int = CROP_SIZE
    feat_dim: int = 128
    word_dim: int = 64
    caption_hidden: int = 256
    spatial_hidden: int = 128
    max_caption_len: int = 8

    def __post_init__(self) -> None:
        for f in fields(self):
            if int(getattr(self, f.name)) < 1:
                raise GroundingError(
                    f"ModelConfig.{f.name} must be >= 1, got {getattr(self, f.name)}."
                )
        if self.crop_size % 16:
            raise GroundingError(f"crop_size must be a multiple of 16, got {self.crop_size}.")


CHECKPOINT = "checkpoint.pt"
WEIGHTS = "refground.pt"
METRICS = "metrics.json"


@dataclass(frozen=True)
class TrainConfig:
    """What `make weights` trains (the defaults), where from and to, and the loss settings.

    Stage 1: attribute_weight adds linear heads naming each region's category, colour and
    size (training only, losses.CaptionLoss); crop_jitter shifts crops by up to that many
    pixels, as segmented boxes sit off the annotated ones. With both, appearance-only val
    expressions reached 99.8 % by stage 1 alone (99.65 % without) and the two-stage pipeline
    87.5 % on the val split of the seed-1000 evaluation set (86.6 % without; both measured
    before relevancy clustering ran per phrase).

    The stage-2 settings were chosen on the validation split of a 2,000-scene set (stage 2
    accuracy among the look-alikes, noisy-or): margin is the hinge margin on the
    *sentence-mean* log-probability. UMD uses 0.1 per token with lambda 1 (reference/
    grounding.md §1a), but the mean over a ~7-word sentence dilutes the one or two words that
    tell a pair apart: 0.5 -> 1.0 with negative_weight 1 -> 3 lifted ordinals from 92 to 97 %.
    negative_context "all" (each negative target as a bag of its contexts, as at test time)
    beat UMD's image-only negatives (94.7 against 93.3 %); the noisy-or bag matches the test-
    time combination (97.0 against 95.3 % with the max bag); context_weight adds the pair
    the expression speaks of (its landmark, else the image) as a known positive, which
    lifted relations from 95 to 97 %. sharp_weight asks the true target with the landmark an
    expression speaks of to beat it with any other context (losses.SpatialLoss): on the val
    split of the seed-1000 set the two-stage pipeline went from 96.4 to 96.8 % (noisy-or),
    and noisy-or overtook max (96.7 %). extra_prob adds one or two near misses (objects sharing
    a colour or category the expression names) to a candidate set, as relevancy clustering
    lets such strays through: 0.5 against 0.2 (with random strays) lifted the whole pipeline
    on val from 93.5 to 94.9 %; with the wider wording of generator version 2, 0.8 against
    0.5 lifted it from 93.3 to 94.0 % (2,212 val expressions of the seed-1000 set, GT boxes;
    between 88.3 -> 91.6, two relations 86.2 -> 87.9). max_candidates 14 (every object of our
    scenes) keeps "the third object from the left" in training, where a cap of 8 left it out.
    threads: 1, as two threads ran ten times slower on a shared machine and results depend on
    the thread count; `make weights` runs two processes under torchrun instead. caption_batch
    and spatial_batch are a step's whole batch, which N processes share (1/N each), so a run
    takes the same steps on any number of them (though not the same numbers: a different
    stream of random draws). depth_dropout shows that share of the images without depth
    (RGB-only frames, issue 13). With generator version 2, seed 2, 5 stage-2 epochs and
    depth_dropout 0.35 (that round's weights, then trained on to 8) against seed 1 with 0.2,
    trained side by side:
    the calibrated pipeline on 2,212 val expressions 94.5 against 94.9 %, but 97.1 against 88.7
    % of 275 absent val expressions nulled (each with <= 1 % of right answers nulled).
    word_dropout / filler_prob leave one word out of / put a filler into that share of stage 2's
    expressions (unseen words degrade gracefully). Retraining with word_dropout 0 did not help
    the pipeline (80.9 % on 487 val expressions against 83.7 % on 833 for the shipped weights,
    stage 2 alone). spatial_epochs 8 against 5 (the same run continued, at the same
    constant rate): stage 2 among the look-alikes on val 95.9 -> 97.0 %, ordinals 86.4 -> 93.4;
    the loss was still falling at 5 (3.20; 2.89 at 8). 10 against 8 (the 8-epoch run of
    `make weights` resumed): the calibrated pipeline on the seed-1000 test split 95.1 against
    95.0 % (GT boxes), on held-out wording 93.4 against 93.2 (between 87.9 against 87.0,
    ordinals 91.4 against 89.0), from RGB alone 91.6 against 90.8; val 95.2 both. Those were
    trained by nn.LSTM on length-bucketed batches; the weights shipped now by the packed
    recurrence on random batches (_batches), the same recipe, in 59 min 10 s of `make weights`
    where the code before took 63-82: generated test 95.3 % (GT), held-out 93.4 (between 85.5
    against 87.9, comparatives 95.9 against 90.5), calibrated val 95.6 against 95.2. The known-
    context term then read both landmarks of "between A and B" and of two relations, not the
    first alone (the same step cost; seed 2, the same data): held-out between 87.4 against 85.5
    (GT; 86.5 against 84.1 segmented), two relations 89.9 against 88.6, ordinals 89.3 against
    91.4, generated test 95.1 against 95.3, calibrated val 95.6 both.
    """

    data: Path = Path("data/refground")
    dataset: str = "refcoco"  # with split_by: which refs of a REFER data root (grounding/data.py)
    split_by: str = "unc"
    out: Path = Path("runs/train")
    seed: int = 0
    caption_epochs: int = 8
    spatial_epochs: int = 10
    caption_batch: int = 64
    spatial_batch: int = 64
    caption_lr: float = 2e-3
    spatial_lr: float = 1e-3
    # The learning rate's factor per epoch. 1.0: constant, as the shipped weights were trained
    # (until issue 33 the schedule was built but never stepped, so the 0.8 set here then, and
    # every figure above said to come from a decaying rate, was a constant rate).
    lr_decay: float = 1.0
    # Stage 2's own factor per epoch; None: lr_decay. Tried for `make weights` (7 stage-2 epochs,
    # not 10): 0.8 a stage-2 epoch gave 96.2 % stage-2 val against 96.8 at a constant rate (and
    # 97.7 for the shipped 10), so `make weights` keeps the constant rate.
    spatial_lr_decay: float | None = None
    attribute_weight: float = 0.5
    crop_jitter: int = 2
    margin: float = 1.0
    inverted_weight: float = 1.0
    negative_weight: float = 3.0
    negative_context: str = "all"
    bag: str = "noisy-or"
    context_weight: float = 1.0
    sharp_weight: float = 1.0
    extra_prob: float = 0.8
    max_candidates: int = 14
    clip: float = 10.0  # reference/grounding.md §1a: UMD's solver clips gradients at 10
    min_word_count: int = 2
    depth_dropout: float = 0.35
    word_dropout: float = 0.15
    filler_prob: float = 0.15
    threads: int = 1
    resume: bool = False
    progress: bool = True
    model: ModelConfig = field(default_factory=ModelConfig)

    @property
    def stage2_decay(self) -> float:
        return self.lr_decay if self.spatial_lr_decay is None else self.spatial_lr_decay

    def __post_init__(self) -> None:
        for name in ("caption_epochs", "spatial_epochs"):
            if getattr(self, name) < 0:
                raise GroundingError(f"{name} must be >= 0, got {getattr(self, name)}.")
        for name in ("caption_batch", "spatial_batch", "threads", "max_candidates"):
            if getattr(self, name) < 1:
                raise GroundingError(f"{name} must be >= 1, got {getattr(self, name)}.")
        if self.negative_context not in ("all", "image"):
            raise GroundingError(
                f"negative_context must be 'all' or 'image', got {self.negative_context!r}."
            )
        if self.bag not in COMBINES:
            raise GroundingError(f"bag must be one of {', '.join(COMBINES)}, got {self.bag!r}.")
        for name in ("lr_decay", "spatial_lr_decay"):
            value = getattr(self, name)
            if value is not None and not 0.0 < value <= 1.0:
                raise GroundingError(f"{name} must be in (0, 1], got {value}.")
        if self.attribute_weight < 0 or self.crop_jitter < 0:
            raise GroundingError("attribute_weight and crop_jitter must be >= 0.")
        if self.sharp_weight < 0:
            raise GroundingError(f"sharp_weight must be >= 0, got {self.sharp_weight}.")
        for name in ("extra_prob", "depth_dropout", "word_dropout", "filler_prob"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise GroundingError(f"{name} must be in [0, 1], got {getattr(self, name)}.")

    def spatial_loss(self) -> dict[str, Any]:
        """The SpatialLoss settings."""
        keys = (
            "margin",
            "inverted_weight",
            "negative_weight",
            "context_weight",
            "negative_context",
            "bag",
            "sharp_weight",
        )
        return {k: getattr(self, k) for k in keys}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: paths as strings, the model config as a dict."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out.update(data=str(self.data), out=str(self.out), model=asdict(self.model))
        return out
