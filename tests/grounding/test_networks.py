"""The networks' building blocks: tokens, box codes, crops, shapes, and the weights round trip."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from grounding.boxes import box_code, relative_code, union_box
from grounding.build import DEFAULT_WEIGHTS, ModelConfig, build_models, make_models
from grounding.crops import GEOM_DIM, region_inputs
from grounding.errors import GroundingError
from grounding.language_model import ConditionedLM, pack_sequences
from grounding.losses import SpatialLoss
from grounding.meteor import wordnet_reader
from grounding.spatial import CODE_DIM, COUNTS, candidate_codes
from grounding.text import Vocab, tokenize
from grounding.trainsets import Expression, pair_batch, pair_matrix

TEXTS = ["the small red cup left of the blue bowl", "the second cup from the right", "green box"]


def _vocab() -> Vocab:
    return Vocab.build(TEXTS, lookup=lambda word: [])


def test_tokenize_lowercases_and_spells_out_numeric_ordinals() -> None:
    assert tokenize("The 2nd Cup, left-most; 3 cups") == [
        "the", "second", "cup", "left", "most", "3", "cups",
    ]  # fmt: skip


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("Can you find the mug for me?", ["could", "you", "find", "the", "mug", "for", "me"]),
        ("please can i have the red can", ["please", "could", "i", "have", "the", "red", "can"]),
        ("the glass you can see", ["the", "glass", "you", "could", "see"]),
        ("the can you see", ["the", "can", "you", "see"]),
        ("soda can i mean", ["soda", "can", "i", "mean"]),
        ("the red block, can you help?", ["the", "red", "block", "could", "you", "help"]),
        ("the red blocks can you help", ["the", "red", "blocks", "could", "you", "help"]),
        ("the tin can you see", ["the", "tin", "can", "you", "see"]),
        ("a black color can you see", ["a", "black", "color", "can", "you", "see"]),
        ("a little to the left", ["a", "slightly", "to", "the", "left"]),
        ("the little red cup", ["the", "little", "red", "cup"]),
        ("the big mug would be really great, thanks", ["the", "big", "mug", "thanks"]),
        ("that'd be so kind: the bowl", ["that", "the", "bowl"]),
        (
            "the cup that would be left of it",
            ["the", "cup", "that", "would", "be", "left", "of", "it"],
        ),
    ],
)
def test_a_word_with_another_common_use_is_read_as_it_is_meant(text: str, words: list[str]) -> None:
    # The modal "can" is not the thing, a "little" of distance is no size, nor is a "great"
    # of thanks.
    assert tokenize(text) == words


def test_vocab_encodes_decodes_and_round_trips_through_a_dict() -> None:
    vocab = _vocab()
    ids = vocab.encode("the red cup")
    assert vocab.decode([*ids, Vocab.EOS, *ids]) == "the red cup"
    assert vocab.encode("the purple cup")[1] == Vocab.UNK
    again = Vocab.from_dict(vocab.to_dict())
    assert again.words == vocab.words and again.encode("second bowl") == vocab.encode("second bowl")


def test_vocab_maps_an_unknown_word_to_the_first_stand_in_it_knows() -> None:
    vocab = Vocab.build(TEXTS, lookup=lambda word: ["scarlet", "red"] if word == "crimson" else [])
    assert vocab.encode("crimson cup") == vocab.encode("red cup")


@pytest.mark.slow
def test_vocab_maps_unknown_words_only_to_words_of_the_same_meaning() -> None:
    assert wordnet_reader() is not None, "WordNet missing: `make install` installs wordnet-base"
    vocab = Vocab.build(["the small red cup", "the glass", "blue bowl", "black mug"])
    assert vocab.encode("the crimson cups") == vocab.encode("the red cup")
    assert vocab.encode("tiny cups") == vocab.encode("small cup")
    # Never through a hypernym (a tumbler is a kind of glass) or a "similar to" ("colored" is
    # WordNet-similar to "black"): an unknown word with no same-meaning stand-in is UNK.
    the = vocab.word_id("the")
    assert vocab.encode("the tumbler") == [the, Vocab.UNK]
    assert vocab.encode("the colored mug") == [the, Vocab.UNK, vocab.word_id("mug")]
    assert vocab.encode("the shoe") == [the, Vocab.UNK]


def test_box_codes_normalise_by_the_image_and_by_the_union() -> None:
    boxes = np.array([[0, 0, 64, 48], [320, 240, 640, 480]], np.float32)
    code = box_code(boxes, 640, 480)
    assert torch.allclose(code[1], torch.tensor([0.5, 0.5, 1.0, 1.0, 0.25]))
    union = union_box(boxes)
    assert union.tolist() == [0.0, 0.0, 640.0, 480.0]
    rel = relative_code(boxes[1:], np.array([320, 240, 640, 480]))
    assert torch.allclose(rel, torch.tensor([[0.0, 0.0, 1.0, 1.0, 1.0]]))
    with pytest.raises(GroundingError, match="x2 > x1"):
        box_code(np.array([[10, 0, 5, 5]]), 640, 480)


def test_region_inputs_give_crops_and_the_metric_size_of_an_object(synthetic) -> None:
    block = synthetic.Block(0.35, 0.0, (0.08, 0.12, 0.10), (200, 40, 40))
    frame, masks = synthetic.render([block])
    ys, xs = np.nonzero(masks[0])
    box = np.array([[xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]], np.float32)
    crops, geom = region_inputs(frame.rgb, frame.depth, frame.K, box, size=32)
    assert crops.shape == (1, 4, 32, 32) and crops.dtype == torch.float32
    assert geom.shape == (1, GEOM_DIM)
    red, green = float(crops[0, 0, 16, 16]), float(crops[0, 1, 16, 16])
    assert red > green + 0.5  # the red block fills the middle of its crop
    width_m, depth_m = float(geom[0, 5]), float(geom[0, 7])
    assert 0.09 < width_m < 0.16  # the block's 0.12 m side faces the camera
    assert 0.6 < depth_m < 1.2


def test_candidate_codes_count_the_candidates_left_and_right_of_each() -> None:
    geom = torch.zeros(3, GEOM_DIM)
    for i, x in enumerate((0.5, 0.1, 0.3)):  # middle, left, centre-left
        geom[i, :5] = torch.tensor([x, 0.4, x + 0.1, 0.5, 0.01])
        geom[i, 5:] = torch.tensor([0.05, 0.05, 1.0, x - 0.3, 0.0])
    codes = candidate_codes(geom)
    assert codes.shape == (3, CODE_DIM)
    left = codes[:, COUNTS] / 0.25
    assert left.tolist() == [2.0, 0.0, 1.0]
    assert torch.allclose(codes[1, 5:10], torch.tensor([0.0, 0.0, 0.2, 1.0, 0.2]), atol=1e-6)


def test_training_scores_the_pairs_as_the_grounder_does() -> None:
    vocab = _vocab()
    spatial = make_models(ModelConfig(feat_dim=16, spatial_hidden=16), vocab).spatial.eval()
    torch.manual_seed(1)
    geom = torch.zeros(5, GEOM_DIM)  # four objects, then the image's row
    for i, x in enumerate((0.5, 0.1, 0.3, 0.7, 0.0)):
        geom[i, :5] = torch.tensor([x, 0.4, x + 0.1 if i < 4 else 1.0, 0.5, 0.01])
        geom[i, 5:] = torch.tensor([0.05, 0.05, 1.0, x - 0.3, 0.0])
    feats, tokens = torch.randn(5, 16), vocab.encode("the red cup left of the blue bowl")
    samples = [
        Expression(2, 4, tokens, [2, 0], [1], [], "relation"),
        Expression(0, 4, tokens, [0, 1, 2, 3], [], [], "ordinal"),
    ]
    cands = [[2, 0, 1], [0, 1, 2, 3]]
    batch = pair_batch(samples, cands, geom)
    with torch.no_grad():
        lp = spatial.sequence_logprob(
            feats[batch.t_rows], batch.b_t, feats[batch.c_rows], batch.b_c,
            batch.inputs, batch.targets,
        )  # fmt: skip
        m = pair_matrix(batch, lp)
    for s, rows in enumerate(cands):
        k = len(rows)
        codes = candidate_codes(geom[rows])
        want = spatial.pair_logprobs(feats[rows], codes, feats[4], tokens)
        got = m[s, :k][:, [*range(k), m.shape[1]]]
        assert torch.allclose(got, want, atol=1e-5)


def test_both_landmarks_of_between_are_known_contexts_of_the_loss() -> None:
    # "the cup between the bowl and the box": the true target with the second landmark must
    # beat its look-alike with it too, not only with the first (there the pair of the
    # look-alike and the second landmark was left to the MIL bag, and got no gradient).
    vocab = _vocab()
    spatial = make_models(ModelConfig(feat_dim=16, spatial_hidden=16), vocab).spatial
    torch.manual_seed(2)
    geom = torch.zeros(5, GEOM_DIM)  # the target, two landmarks, a look-alike, the image
    for i, x in enumerate((0.4, 0.2, 0.6, 0.8, 0.0)):
        geom[i, :5] = torch.tensor([x, 0.4, x + 0.1 if i < 4 else 1.0, 0.5, 0.01])
        geom[i, 5:] = torch.tensor([0.05, 0.05, 1.0, x - 0.3, 0.0])
    tokens = vocab.encode("the red cup left of the blue bowl")
    sample = Expression(0, 4, tokens, [0, 3], [1, 2], [], "between")
    rows = [0, 3, 1, 2]
    batch = pair_batch([sample], [rows], geom)
    assert (batch.context.tolist(), batch.context2.tolist()) == ([2], [3])
    # Only the known-context term: no inverted pairs, negatives or sharp hinge.
    loss_fn = SpatialLoss(spatial, 5.0, 0.0, 0.0, 1.0, "all", "noisy-or", 0.0)
    batch.b_c.requires_grad_(True)
    loss_fn(torch.randn(5, 16), batch).backward()
    assert batch.b_c.grad is not None
    pairs = [tuple(s) for s in batch.slot.tolist()]
    grads = batch.b_c.grad.abs().sum(1).tolist()
    touched = {p for p, g in zip(pairs, grads, strict=True) if g > 0}
    assert {(0, 2), (1, 2), (0, 3), (1, 3)} <= touched  # each candidate with each landmark
    assert (1, 4) not in touched  # the look-alike with the image: no term reads it


def test_a_batch_is_the_same_with_the_candidate_codes_cached() -> None:
    geom = torch.zeros(5, GEOM_DIM)
    for i, x in enumerate((0.5, 0.1, 0.3, 0.7, 0.0)):
        geom[i, :5] = torch.tensor([x, 0.4, x + 0.1 if i < 4 else 1.0, 0.5, 0.01])
        geom[i, 5:] = torch.tensor([0.05, 0.05, 1.0, x - 0.3, 0.0])
    tokens = _vocab().encode("the second cup from the right")
    samples = [Expression(0, 4, tokens, [0, 1, 2], [], [], "ordinal")] * 2
    cands = [[0, 1, 2], [2, 1, 0]]  # one set in two orders: their codes differ
    cache: dict[tuple[int, ...], torch.Tensor] = {}
    plain = pair_batch(samples, cands, geom)
    for _ in range(2):  # the second time every set's codes come from the cache
        cached = pair_batch(samples, cands, geom, cache=cache)
        for name, value in vars(plain).items():
            other = getattr(cached, name)
            assert torch.equal(value, other) if isinstance(value, torch.Tensor) else value == other
    assert sorted(cache) == [(0, 1, 2), (2, 1, 0)]
    assert not torch.equal(cache[(0, 1, 2)], cache[(2, 1, 0)])


def test_packed_sequences_score_as_the_padded_lstm_with_the_same_gradients() -> None:
    # Training's path (sequence_sums: only real tokens, the rows still running at each step)
    # against nn.LSTM over the padded batch, in float64 so that rounding hides nothing.
    torch.manual_seed(0)
    lm = ConditionedLM(40, 12, word_dim=6, static_dim=5, hidden=7).double().eval()
    token_lists = [[int(w) for w in torch.randint(4, 40, (n,))] for n in (3, 0, 7, 1, 7, 2)]
    inputs, targets = pack_sequences(token_lists)
    cond = torch.randn(len(token_lists), 12, dtype=torch.float64, requires_grad=True)
    weights = torch.randn(len(token_lists), dtype=torch.float64)
    params = [cond, *lm.parameters()]
    packed = lm.sequence_sums(cond, inputs, targets)
    padded = lm.token_logprobs(cond, inputs, targets).sum(dim=1)
    assert torch.allclose(packed, padded, rtol=0, atol=1e-12)
    got = torch.autograd.grad((weights * packed).sum(), params)
    want = torch.autograd.grad((weights * padded).sum(), params)
    for g, w in zip(got, want, strict=True):
        assert torch.allclose(g, w, rtol=0, atol=1e-12)
    assert torch.allclose(
        lm.sequence_logprob(cond, inputs, targets),
        padded / torch.tensor([len(t) + 1 for t in token_lists]),
        rtol=0,
        atol=1e-12,
    )


def test_pack_sequences_lays_out_bos_words_eos_and_padding() -> None:
    inputs, targets = pack_sequences([[7, 8], [], [9]])
    pad, bos, eos = Vocab.PAD, Vocab.BOS, Vocab.EOS
    assert inputs.tolist() == [[bos, 7, 8], [bos, pad, pad], [bos, 9, pad]]
    assert targets.tolist() == [[7, 8, eos], [eos, pad, pad], [9, eos, pad]]


def test_candidate_codes_refuse_a_box_whose_corners_are_swapped() -> None:
    geom = torch.zeros(2, GEOM_DIM)
    geom[0, :4] = torch.tensor([0.1, 0.1, 0.2, 0.2])
    geom[1, :4] = torch.tensor([0.5, 0.1, 0.4, 0.2])
    with pytest.raises(GroundingError, match="x2 > x1"):
        candidate_codes(geom)


def test_networks_give_the_documented_shapes() -> None:
    vocab = _vocab()
    models = make_models(ModelConfig(crop_size=32, feat_dim=16, word_dim=8, caption_hidden=16,
                                     spatial_hidden=16), vocab)  # fmt: skip
    for net in (models.encoder, models.captioner, models.spatial):
        net.eval()
    rgb = np.full((120, 160, 3), 128, np.uint8)
    depth = np.full((120, 160), 1.0, np.float32)
    K = np.array([[130.0, 0, 80], [0, 130.0, 60], [0, 0, 1]])
    boxes = np.array([[10, 10, 40, 50], [60, 20, 90, 60], [100, 30, 150, 90]], np.float32)
    f, geom, f_image = models.encode_regions(rgb, depth, K, boxes)
    assert f.shape == (3, 16) and geom.shape == (3, GEOM_DIM) and f_image.shape == (16,)
    tokens = vocab.encode("the red cup left of the bowl")
    assert models.captioner.nll(f, tokens).shape == (3,)
    captions = models.captioner.generate(f)
    assert len(captions) == 3 and all(len(c) <= models.config.max_caption_len for c in captions)
    codes = candidate_codes(geom)
    lp = models.spatial.logprob(f, codes, f[[1, 2, 0]], codes[[1, 2, 0]], torch.tensor(tokens))
    assert lp.shape == (3,) and bool((lp < 0).all())
    pairs = models.spatial.pair_logprobs(f, codes, f_image, tokens)
    assert pairs.shape == (3, 4)
    assert torch.isinf(pairs.diagonal()).all() and torch.isfinite(pairs[:, 3]).all()
    assert torch.allclose(pairs[0, 1], lp[0])


def test_captioner_scores_a_query_by_its_caption_words_only() -> None:
    vocab = Vocab.build([*TEXTS, "the grey cup"], lookup=lambda word: [])
    models = make_models(ModelConfig(feat_dim=16, caption_hidden=16, spatial_hidden=16), vocab)
    descriptions = [vocab.encode("small red cup"), vocab.encode("blue bowl")]
    models.captioner.learn_words(
        descriptions, vocab, lambda w: ["gray", "red"] if w == "grey" else []
    )
    query = vocab.encode("the grey cup left of the blue bowl")
    assert models.captioner.caption_tokens(query) == vocab.encode("red cup blue bowl")
    models.captioner.eval()
    f = torch.randn(2, 16)
    assert torch.equal(
        models.captioner.nll(f, query), models.captioner.nll(f, vocab.encode("red cup blue bowl"))
    )
    # The query is scored as the start of a description: its words, not the EOS after them.
    inputs, targets = pack_sequences([vocab.encode("red cup")])
    lp = models.captioner.token_logprobs(f, inputs.expand(2, -1), targets.expand(2, -1))
    expected = -lp[:, :2].mean(dim=1)
    assert torch.allclose(models.captioner.nll(f, vocab.encode("the red cup")), expected)
    assert not torch.allclose(models.captioner.nll(f, vocab.encode("red cup")), -lp.mean(dim=1))
    # Without caption words there is only EOS to score.
    assert torch.isfinite(models.captioner.nll(f, vocab.encode("the left one"))).all()
    allowed = set(vocab.encode("small red cup blue bowl"))
    assert all(set(c) <= allowed for c in models.captioner.generate(f))
    # The caption words come in the phrases that the other words separate.
    assert models.captioner.phrases(query) == [vocab.encode("red cup"), vocab.encode("blue bowl")]
    assert models.captioner.phrases(vocab.encode("the left one")) == []


def test_captioner_learns_which_words_name_one_attribute_value() -> None:
    said = ["red cube", "blue cube", "red block", "blue block", "small ball", "small red ball"]
    said.append("ball")
    vocab = Vocab.build(said)
    captioner = make_models(ModelConfig(), vocab).captioner
    # category, colour, size of each region
    labels = torch.tensor(
        [[0, 0, 0], [0, 1, 1], [0, 0, 1], [0, 1, 0], [1, 1, 0], [1, 0, 0], [1, 1, 1]]
    )
    captioner.learn_kin([[vocab.encode(t)] for t in said], labels)
    kin = {w: int(captioner.word_kin[vocab.word_id(w)]) for w in vocab.words[4:]}
    assert kin["cube"] == kin["block"] != kin["ball"]
    # "red" names a colour; "small" is said only of small balls: it could name either, so it
    # is kin of nothing else.
    assert kin["red"] not in (kin["cube"], kin["ball"])
    assert kin["small"] == vocab.word_id("small")


def test_build_models_round_trips_the_weights_file(tmp_path) -> None:
    vocab = _vocab()
    models = make_models(ModelConfig(feat_dim=16, caption_hidden=16, spatial_hidden=16), vocab)
    models.captioner.eval()
    path = tmp_path / "w.pt"
    models.save(path)
    loaded = build_models(path)
    assert loaded.config == models.config and loaded.vocab.words == vocab.words
    assert not loaded.encoder.training and not loaded.spatial.training
    f = torch.randn(2, 16)
    tokens = vocab.encode("green box")
    assert torch.equal(loaded.captioner.nll(f, tokens), models.captioner.nll(f, tokens))


def test_build_models_names_a_missing_or_foreign_weights_file(tmp_path) -> None:
    with pytest.raises(GroundingError, match="make weights"):
        build_models(tmp_path / "none.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(GroundingError, match="not a refground weights file"):
        build_models(tmp_path / "junk.pt")


def test_shipped_weights_load_and_stay_small() -> None:
    assert DEFAULT_WEIGHTS.stat().st_size <= 20e6
    models = build_models()
    assert len(models.vocab) > 20 and not models.captioner.training
