"""Training data for both networks, prepared once per run from a RefDataset.

Every region's crop is computed once with `crops.region_inputs` and kept in memory (float16),
so epochs only index tensors. Stage-1 samples are (region, its descriptions); stage-2 samples
are (target, expression) with the candidate set that relevancy clustering would pass on at
test time: the objects that look like what the expression says of the target (its category,
colour, size), plus the landmark objects, plus at times a near miss (an object sharing a colour
or category the expression names).
"""

from __future__ import annotations

import random
from dataclasses import dataclass

import numpy as np
import torch
from PIL import Image
from torch import Tensor
from tqdm import tqdm

from grounding.crops import image_box, region_inputs
from grounding.data import Record, RefDataset
from grounding.errors import GroundingError
from grounding.language_model import pack_sequences
from grounding.spatial import CODE_DIM, candidate_codes, image_code
from grounding.text import Vocab

# Nominal intrinsics for RGB-only images without a camera (metric sizes are 0 there anyway):
# about a Kinect's 525 px focal length at 640 px width (sim/layout.py).
_NOMINAL_FOCAL_PER_WIDTH = 525.0 / 640.0


@dataclass
class RegionTable:
    """Network inputs of every annotation and of every whole image, one row each.

    crops (M, 4, S, S) float16; geom (M, GEOM_DIM) float32; row: annotation id -> row;
    image_row: image id -> row of its whole-image crop; image_anns: image id -> annotation ids.
    """

    crops: Tensor
    geom: Tensor
    row: dict[int, int]
    image_row: dict[int, int]
    image_anns: dict[int, list[int]]


def read_frame(image: Record) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rgb (H, W, 3) uint8, depth (H, W) float32 metres, K (3, 3)) of a data-set image record;
    images without a depth file get a zero depth channel."""
    try:
        with Image.open(image["path"]) as im:
            rgb = np.asarray(im.convert("RGB"))
        h, w = rgb.shape[:2]
        depth = np.zeros((h, w), np.float32)
        cam = image.get("camera") or {}
        if "depth_path" in image:
            with Image.open(image["depth_path"]) as im:
                raw = np.asarray(im)
            depth = raw.astype(np.float32) * np.float32(cam.get("depth_scale", 0.001))
    except OSError as exc:
        raise GroundingError(f"cannot read image {image['path']} ({exc}).") from exc
    f = _NOMINAL_FOCAL_PER_WIDTH * w
    K = np.array(
        [
            [cam.get("fx", f), 0.0, cam.get("cx", w / 2)],
            [0.0, cam.get("fy", f), cam.get("cy", h / 2)],
            [0.0, 0.0, 1.0],
        ]
    )
    return rgb, depth, K


def build_region_table(
    ds: RefDataset,
    image_ids: list[int],
    crop_size: int,
    progress: bool = False,
    depth_dropout: float = 0.0,
    seed: int = 0,
) -> RegionTable:
    """Crops and geometry of every annotation of `image_ids` plus each whole image; a
    `depth_dropout` share of the images (drawn per image from `seed`) is shown without its
    depth, as an RGB-only photograph is, so that the networks learn to do without."""
    anns_by_image: dict[int, list[int]] = {i: [] for i in image_ids}
    for ann_id in sorted(ds.annotations):
        image_id = ds.annotations[ann_id]["image_id"]
        if image_id in anns_by_image:
            anns_by_image[image_id].append(ann_id)
    crops, geoms = [], []
    row: dict[int, int] = {}
    image_row: dict[int, int] = {}
    count = 0
    for image_id in tqdm(image_ids, desc="crops", unit="image", disable=not progress):
        rgb, depth, K = read_frame(ds.images[image_id])
        if depth_dropout > 0 and random.Random(f"{seed}:depth:{image_id}").random() < depth_dropout:
            depth = np.zeros_like(depth)
        ann_ids = anns_by_image[image_id]
        boxes = np.array([ds.annotations[a]["box"] for a in ann_ids], np.float32).reshape(-1, 4)
        boxes = np.concatenate([boxes, image_box(rgb.shape[1], rgb.shape[0])])
        c, g = region_inputs(rgb, depth, K, boxes, crop_size)
        crops.append(c.half())
        geoms.append(g)
        for i, ann_id in enumerate(ann_ids):
            row[ann_id] = count + i
        image_row[image_id] = count + len(ann_ids)
        count += len(ann_ids) + 1
    if not crops:
        raise GroundingError(f"{ds.root} has no images in the training split.")
    return RegionTable(torch.cat(crops), torch.cat(geoms), row, image_row, anns_by_image)


# The annotation fields the encoder learns to name in stage 1 (losses.CaptionLoss).
ATTRIBUTES = ("category_id", "color", "size")


def attribute_labels(ds: RefDataset, table: RegionTable) -> tuple[Tensor, tuple[int, ...]]:
    """(M, len(ATTRIBUTES)) int64 class index of each table row's attributes (-1 where the
    annotation has none, e.g. colour in RefCOCO, and for whole-image rows), and the number
    of classes of each attribute (values sorted, so the same data gives the same labels)."""
    anns = [ds.annotations[a] for a in sorted(table.row)]
    labels = torch.full((len(table.geom), len(ATTRIBUTES)), -1, dtype=torch.int64)
    sizes = []
    for k, key in enumerate(ATTRIBUTES):
        values = sorted({str(a[key]) for a in anns if a.get(key) is not None})
        index = {v: i for i, v in enumerate(values)}
        for a in anns:
            if a.get(key) is not None:
                labels[table.row[a["id"]], k] = index[str(a[key])]
        sizes.append(max(len(values), 1))
    return labels, tuple(sizes)


def split_image_ids(ds: RefDataset, split: str) -> list[int]:
    """Ids of the images holding refs of `split` ("train", "val", "test"), sorted."""
    if split == "test":
        return sorted({r["image_id"] for r in ds.refs if r["split"].startswith("test")})
    return sorted({r["image_id"] for r in ds.refs if r["split"] == split})


def training_texts(ds: RefDataset, image_ids: set[int]) -> list[str]:
    """The words the vocabulary is built from: descriptions and expressions of these images."""
    texts = [d for r in ds.regions if r["image_id"] in image_ids for d in r["descriptions"]]
    texts += [ds.categories[a["category_id"]] for a in ds.annotations.values()]
    return texts + [
        s["sent"] for r in ds.refs if r["image_id"] in image_ids for s in r["sentences"]
    ]


@dataclass(frozen=True)
class Caption:
    """One region (table row) and the token ids of its descriptions."""

    row: int
    descriptions: list[list[int]]


def caption_samples(
    ds: RefDataset, table: RegionTable, vocab: Vocab, image_ids: set[int]
) -> list[Caption]:
    """Regions of `image_ids` with their visual descriptions (regions.json); for RefCOCO-format
    sets, which have none, the category name and the region's referring expressions."""
    texts: dict[int, list[str]] = {}
    for r in ds.regions:
        if r["ann_id"] in table.row and r["image_id"] in image_ids:
            texts.setdefault(r["ann_id"], []).extend(r["descriptions"])
    if not ds.regions:
        for ann_id in table.row:
            if ds.annotations[ann_id]["image_id"] in image_ids:
                texts[ann_id] = [ds.categories[ds.annotations[ann_id]["category_id"]]]
        for ref in ds.refs:
            if ref["ann_id"] in texts:
                texts[ref["ann_id"]] += [s["sent"] for s in ref["sentences"]]
    out = []
    for ann_id in sorted(texts):
        ids = [[i for i in vocab.encode(t) if i != Vocab.UNK] for t in dict.fromkeys(texts[ann_id])]
        ids = [t for t in ids if t]
        if ids:
            out.append(Caption(table.row[ann_id], ids))
    return out


@dataclass(frozen=True)
class Expression:
    """One expression about a target, with table rows: `group` are the objects that look like
    what it says of the target (target included), `landmarks` those it mentions besides,
    `near_misses` the other objects that share a colour or category it names (what relevancy
    clustering lets through most)."""

    target: int
    image: int
    tokens: list[int]
    group: list[int]
    landmarks: list[int]
    near_misses: list[int]
    kind: str | None


def _looks_like(ds: RefDataset, ann: Record, meaning: dict) -> bool:
    name = ds.categories.get(ann["category_id"])
    wanted = (("category", name), ("color", ann.get("color")), ("size", ann.get("size")))
    return all(meaning.get(key) is None or meaning[key] == value for key, value in wanted)


def _shares_a_word(ds: RefDataset, ann: Record, meanings: list[dict]) -> bool:
    """Whether `ann` has the category or colour one of `meanings` names."""
    values = (("category", ds.categories.get(ann["category_id"])), ("color", ann.get("color")))
    return any(
        m.get(key) is not None and m[key] == value for m in meanings for key, value in values
    )


def expression_samples(
    ds: RefDataset, table: RegionTable, vocab: Vocab, splits: tuple[str, ...], max_group: int
) -> list[Expression]:
    """Expressions of refs in `splits` whose target is in the table; a candidate set larger
    than `max_group` (more look-alikes than stage 2 ever compares) is left out."""
    out = []
    for ref in ds.refs:
        if ref["split"] not in splits or ref["ann_id"] not in table.row:
            continue
        target = ds.annotations[ref["ann_id"]]
        ann_ids = table.image_anns[ref["image_id"]]
        for s in ref["sentences"]:
            meaning = s.get("meaning")
            # RefCOCO records no meaning: the look-alikes are the target's category.
            said = meaning or {"category": ds.categories.get(target["category_id"])}
            group = [a for a in ann_ids if _looks_like(ds, ds.annotations[a], said)]
            group = [ref["ann_id"]] + [a for a in group if a != ref["ann_id"]]
            mentioned = _mentioned(ds, ref, meaning, table)
            if len(set(group) | set(mentioned)) > max_group:
                continue
            tokens = [i for i in vocab.encode(s["sent"]) if i != Vocab.UNK]
            rest = [a for a in ann_ids if a not in group and a not in mentioned]
            named = [said, *(said[k] for k in ("landmark", "landmark2") if said.get(k))]
            near = [a for a in rest if _shares_a_word(ds, ds.annotations[a], named)]
            out.append(Expression(
                target=table.row[ref["ann_id"]],
                image=table.image_row[ref["image_id"]],
                tokens=tokens,
                group=[table.row[a] for a in group],
                landmarks=[table.row[a] for a in mentioned],
                near_misses=[table.row[a] for a in near],
                kind=s.get("kind"),
            ))  # fmt: skip
    return out


def _mentioned(ds: RefDataset, ref: Record, meaning: dict | None, table: RegionTable) -> list[int]:
    """The ref's landmarks (annotation ids) this sentence speaks of: those that look like its
    landmark's description (a ref lists the landmarks of all its sentences); all of them when
    the sentence has no recorded meaning (RefCOCO)."""
    landmarks = [a for a in ref["landmark_ann_ids"] if a in table.row]
    if meaning is None:
        return landmarks
    specs = [meaning[k] for k in ("landmark", "landmark2") if meaning.get(k)]
    return [a for a in landmarks if any(_looks_like(ds, ds.annotations[a], m) for m in specs)]


# Words people put anywhere in a description; stage 2 learns that they say nothing.
FILLERS = ("please", "um", "just", "there", "here", "the", "that", "one", "now")


def augment_tokens(
    tokens: list[int], rng: random.Random, fillers: list[int], drop: float, insert: float
) -> list[int]:
    """Word dropout and inserted fillers for stage 2: with probability `drop` one word is left
    out (as an unknown word is at test time, `Vocab.UNK` being skipped), with probability
    `insert` a filler (token ids) goes in at a random place, so that unseen words and
    wording degrade gracefully instead of making a sentence improbable."""
    out = list(tokens)
    if len(out) > 2 and rng.random() < drop:
        del out[rng.randrange(len(out))]
    if fillers and rng.random() < insert:
        out.insert(rng.randrange(len(out) + 1), rng.choice(fillers))
    return out


def candidate_rows(
    sample: Expression, rng: random.Random, extra_prob: float, limit: int
) -> list[int]:
    """The candidate set of one expression, target first: its group and landmarks, plus with
    probability `extra_prob` one or two of its near misses, the strays relevancy clustering
    lets through (an expression that names no colour or category besides its group's, such
    as "the second cup from the left", has none: its relevant set is its group), at most
    `limit` rows."""
    rows = list(dict.fromkeys([sample.target, *sample.group, *sample.landmarks]))
    strays = sample.near_misses
    if strays and rng.random() < extra_prob:
        rows += rng.sample(strays, min(len(strays), rng.choice((1, 2))))
    return rows[:limit]


@dataclass
class PairBatch:
    """Every target/context pair of the candidate sets of S expressions, for one forward pass.

    Pair p is target t_rows[p] with context c_rows[p] (table rows), codes b_t / b_c
    (P, CODE_DIM), word ids inputs / targets (P, T). `slot` (P, 2) places the pair in a
    per-expression matrix (S, Kmax, Kmax + 1): [s, i, j] target i, context j, column Kmax
    the whole image, candidate 0 the true target. `valid` (S, Kmax) marks real candidates,
    `landmark` (S, Kmax) the landmarks; `context` (S,) the column of the context the
    expression speaks of: its first landmark, else the whole image; `context2` (S,) its
    second landmark's ("between A and B", two relations), Kmax (the image) when it has none;
    `kinds` their kinds.
    """

    t_rows: Tensor
    c_rows: Tensor
    b_t: Tensor
    b_c: Tensor
    inputs: Tensor
    targets: Tensor
    sentence: Tensor
    slot: Tensor
    valid: Tensor
    landmark: Tensor
    context: Tensor
    context2: Tensor
    kinds: list[str | None]


def _pairs(k: int, landmarks: list[bool], every: bool) -> list[tuple[int, int]]:
    """(target, context) slots among k candidates (context k = the image): every pair, or only
    those the loss reads: the true target (0) with each context, each landmark with the target
    as context (the inverted pair), and each other candidate with the image and with the
    first landmark."""
    if every:
        return [(i, j) for i in range(k) for j in range(k + 1) if i != j]
    first = next((i for i in range(1, k) if landmarks[i]), None)
    inverted = [(i, 0) for i in range(1, k) if landmarks[i]]
    with_landmark = [(i, first) for i in range(1, k) if first is not None and i != first]
    return (
        [(0, j) for j in range(1, k + 1)] + inverted + [(i, k) for i in range(1, k)] + with_landmark
    )


def pair_batch(
    samples: list[Expression],
    candidates: list[list[int]],
    geom: Tensor,
    every: bool = True,
    cache: dict[tuple[int, ...], Tensor] | None = None,
) -> PairBatch:
    """Pairs of each expression's candidates (`_pairs`), the image being one more context.
    `cache` keeps each candidate set's codes (`candidate_codes` took two thirds of the time
    here while it ran in torch) for the sets that come again (about 60 % of them by the third
    epoch): a training run passes one dict to every batch. The batch is the same with or
    without it."""
    kmax = max(len(c) for c in candidates)
    t_rows, c_rows, bt, bc, sent, slots = [], [], [], [], [], []
    valid = torch.zeros(len(samples), kmax, dtype=torch.bool)
    landmark = torch.zeros_like(valid)
    context = torch.full((len(samples),), kmax, dtype=torch.long)
    context2 = torch.full_like(context, kmax)
    img_code = image_code()[None]
    for s, (sample, rows) in enumerate(zip(samples, candidates, strict=True)):
        k = len(rows)
        valid[s, :k] = True
        key = tuple(rows)
        codes = cache.get(key) if cache is not None else None
        if codes is None:
            codes = torch.cat([candidate_codes(geom[rows]), img_code])
            if cache is not None:
                cache[key] = codes
        ctx_rows = [*rows, sample.image]
        is_landmark = [r in sample.landmarks for r in rows]
        landmark[s, :k] = torch.tensor(is_landmark)
        spoken = [i for i in range(1, k) if is_landmark[i]]
        context[s], context2[s] = (spoken + [kmax, kmax])[:2]
        ti, ci = zip(*_pairs(k, is_landmark, every), strict=True)
        t_rows += [rows[i] for i in ti]
        c_rows += [ctx_rows[j] for j in ci]
        bt.append(codes[list(ti)])
        bc.append(codes[list(ci)])
        slots += [(i, kmax if j == k else j) for i, j in zip(ti, ci, strict=True)]
        sent += [s] * len(ti)
    # Each sentence once, then one row per pair (the same as packing every pair's copy).
    inputs, targets = pack_sequences([sample.tokens for sample in samples])
    inputs, targets = inputs[sent], targets[sent]
    return PairBatch(
        t_rows=torch.tensor(t_rows),
        c_rows=torch.tensor(c_rows),
        b_t=torch.cat(bt).reshape(-1, CODE_DIM),
        b_c=torch.cat(bc).reshape(-1, CODE_DIM),
        inputs=inputs,
        targets=targets,
        sentence=torch.tensor(sent),
        slot=torch.tensor(slots),
        valid=valid,
        landmark=landmark,
        context=context,
        context2=context2,
        kinds=[s.kind for s in samples],
    )


def pair_matrix(batch: PairBatch, lp: Tensor) -> Tensor:
    """(S, Kmax, Kmax + 1) per-pair scores `lp` (P,) placed by slot; -inf where no pair."""
    s, kmax = batch.valid.shape
    m = torch.full((s, kmax, kmax + 1), float("-inf"), dtype=lp.dtype)
    return m.index_put((batch.sentence, batch.slot[:, 0], batch.slot[:, 1]), lp)
